"""Stage 3 and 4 helpers: motion vectors on a grid, and their deviation from the FOE.

The dense flow is summarised on a regular grid of cells (the mean flow of each
cell, ``INTER_AREA`` resampling): the FOE, the conformance test and DBSCAN then
work on a few thousand vectors instead of every pixel, which keeps everything but
the flow under a few percent of the flow's own cost, and the mean over a cell
averages the per-pixel noise of the flow.

"With the resulting FOE, the algorithm can find the velocity vectors that do not
coincide with the FOE, indicating the area of a possible incoming obstacle"
(Vera-Yanez et al. 2024, section 3.3); "Utilizing the approximated FOE,
non-conforming motion vectors are filtered out" (section 3): a vector conforms when
it points away from the FOE, along the ray from the FOE through its position.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plumbing.params import param, search, validate


@dataclass(frozen=True)
class VectorParams:
    """Parameters of the vector grid and of the conformance test.

    Attributes
    ----------
    grid_step : int
        Side of a grid cell in pixels of the full-resolution image: one vector per
        cell. 8 px gives a 32 px wide obstacle (the paper's smallest) four cells
        across, and 4800 vectors at 640x480.
    min_magnitude : float
        Vectors shorter than this (px/frame) are not moving: they neither vote for
        the FOE nor count as ego-motion. 0.1 px sits above the flow noise of
        Farnebäck on a static noisy scene (about 0.01 px) yet keeps the slow
        background of a distant scene (at 640x480 and 15 fps, 1000 ft over the sea,
        only the lowest sixth of the image moves faster than 0.1 px/frame).
    min_texture : float
        Cells whose mean CMO response (gray levels, 0-255) is below this carry no
        texture (clear sky, flat sea) and give no vector. Default 0: no texture
        test, as in the paper, which takes every vector of the dense field. On
        noise-free frames a flat sky has no flow (its cells fail
        ``min_magnitude``) except around the intruder, into which Farnebäck
        spreads its motion: those cells make its cluster 32 px wide long before
        the aircraft is (seed 1 subset, README: crossing recall 41 % with 1.0,
        81 % with 0). 1.0 (the old default, with sensor noise) drops
        the flat cells.
    max_deviation_deg : float
        A vector whose direction deviates from the radial direction away from the
        FOE by more than this many degrees is non-conforming (an obstacle
        candidate). The paper gives no value; 20 degrees.
    min_candidate_magnitude : float
        Only vectors at least this long (px/frame) can be candidates ("long enough
        to trust" their direction). Default 1.5 px (an ablation on seed
        1: precision 64 % against 46 % at 1.0 px at the same F-score; the
        background's direction noise falls with its length, an intruder crossing
        the view moves several pixels per frame).
    """

    grid_step: int = param(8, integer=True, ge=1)
    min_magnitude: float = param(0.1, ge=0)
    min_texture: float = param(0.0, ge=0)
    max_deviation_deg: float = param(20.0, gt=0, lt=180, search=search(5.0, 45.0))
    min_candidate_magnitude: float = param(1.5, ge=0, search=search(0.5, 4.0))

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "min_candidate_magnitude",
                    lambda: self.min_candidate_magnitude >= self.min_magnitude,
                    f">= min_magnitude = {self.min_magnitude}",
                )
            ],
        )


@dataclass(frozen=True)
class Grid:
    """The sampling grid of one image size.

    Attributes
    ----------
    width, height : int
        Full-resolution image size, pixels.
    nx, ny : int
        Cells across and down.
    x, y : (ny * nx,) ndarray of float64
        Cell centres in full-resolution pixels (corner origin), row-major.
    """

    width: int
    height: int
    nx: int
    ny: int
    x: np.ndarray
    y: np.ndarray

    @property
    def cell(self) -> tuple[float, float]:
        """Cell width and height in pixels."""
        return (self.width / self.nx, self.height / self.ny)


def make_grid(width: int, height: int, step: int) -> Grid:
    """Grid of about ``step`` x ``step`` px cells covering a ``width`` x ``height`` image."""
    nx, ny = max(1, round(width / step)), max(1, round(height / step))
    xs = (np.arange(nx) + 0.5) * (width / nx)
    ys = (np.arange(ny) + 0.5) * (height / ny)
    gx, gy = np.meshgrid(xs, ys)
    return Grid(width, height, nx, ny, gx.ravel(), gy.ravel())


def cell_flow(flow: np.ndarray, grid: Grid) -> np.ndarray:
    """Mean flow of every grid cell, in full-resolution pixels per frame.

    Parameters
    ----------
    flow : (h, w, 2) ndarray of float32
        Dense flow, possibly of a downscaled image (``w / grid.width`` is the scale).
    grid : Grid
        The full-resolution grid.

    Returns
    -------
    (grid.ny * grid.nx, 2) ndarray of float64
        ``dx, dy`` of each cell, row-major like ``grid.x`` and ``grid.y``.
    """
    mean_flow = cv2.resize(flow, (grid.nx, grid.ny), interpolation=cv2.INTER_AREA).reshape(-1, 2)
    out = mean_flow.astype(np.float64)
    out[:, 0] *= grid.width / flow.shape[1]
    out[:, 1] *= grid.height / flow.shape[0]
    return out


def textured_cells(cmo: np.ndarray, grid: Grid, params: VectorParams) -> np.ndarray:
    """Which cells carry texture: mean CMO level at least ``params.min_texture``.

    Returns
    -------
    (grid.ny * grid.nx,) ndarray of bool
    """
    if params.min_texture <= 0:
        return np.ones(grid.nx * grid.ny, dtype=bool)
    texture = cv2.resize(cmo, (grid.nx, grid.ny), interpolation=cv2.INTER_AREA)
    return texture.ravel() >= params.min_texture


def select_vectors(
    cells: np.ndarray, textured: np.ndarray, grid: Grid, min_magnitude: float
) -> np.ndarray:
    """The vectors ``x, y, dx, dy`` of the textured cells at least ``min_magnitude`` long.

    Parameters
    ----------
    cells : (grid.ny * grid.nx, 2) ndarray
        `cell_flow` (or an average of it over frames).
    textured : (grid.ny * grid.nx,) ndarray of bool
        `textured_cells`.
    grid : Grid
        The grid the cells belong to.
    min_magnitude : float
        px/frame.

    Returns
    -------
    (N, 4) ndarray of float64
    """
    dx, dy = cells[:, 0], cells[:, 1]
    keep = textured & (dx * dx + dy * dy >= min_magnitude**2)
    return np.column_stack([grid.x[keep], grid.y[keep], dx[keep], dy[keep]])


def sample_vectors(
    flow: np.ndarray, cmo: np.ndarray, grid: Grid, params: VectorParams
) -> tuple[np.ndarray, int]:
    """Moving, textured vectors of the grid (`cell_flow`, `textured_cells`, `select_vectors`).

    Parameters
    ----------
    flow : (h, w, 2) ndarray of float32
        Dense flow, possibly of a downscaled image (``w / width`` is the scale).
    cmo : (H, W) ndarray of uint8
        Full-resolution CMO image (the texture test).
    grid : Grid
        The full-resolution grid.
    params : VectorParams
        ``min_magnitude`` and ``min_texture``.

    Returns
    -------
    vectors : (N, 4) ndarray of float64
        ``x, y, dx, dy`` in full-resolution pixels and px/frame of the textured
        cells whose mean flow is at least ``min_magnitude`` long.
    n_textured : int
        Number of textured cells (moving or not): the denominator of the
        moving fraction.
    """
    textured = textured_cells(cmo, grid, params)
    vectors = select_vectors(cell_flow(flow, grid), textured, grid, params.min_magnitude)
    return vectors, int(np.count_nonzero(textured))


def expected_directions(points: np.ndarray, foe_h: np.ndarray) -> np.ndarray:
    """Direction of the background flow the FOE predicts at each point.

    Parameters
    ----------
    points : (N, 2) ndarray
        ``x, y`` in pixels.
    foe_h : (3,) ndarray
        The oriented homogeneous FOE ``(X, Y, W)`` in pixels (see
        `detectors.ofdbscan.foe.FocusOfExpansion`).

    Returns
    -------
    (N, 2) ndarray
        ``W * p - (X, Y)``: ``W (p - foe)`` for a finite FOE (away from it when
        ``W > 0``), the constant ``-(X, Y)`` for an FOE at infinity (a pure
        translation of the image). Not normalised.
    """
    return foe_h[2] * points - foe_h[:2]


def deviation_angles(vectors: np.ndarray, foe_h: np.ndarray | None) -> np.ndarray:
    """Angle in radians, in [0, pi], between each vector and its expected direction.

    Parameters
    ----------
    vectors : (N, 4) ndarray
        ``x, y, dx, dy``.
    foe_h : (3,) ndarray or None
        Oriented homogeneous FOE; None when no FOE could be estimated (no
        ego-motion): the expected flow is then zero and every vector deviates
        completely (pi).

    Returns
    -------
    (N,) ndarray of float64
        At a point where the expected direction vanishes (the FOE itself) the
        angle is 0: the direction is undefined there and the point is taken as
        conforming.
    """
    if foe_h is None:
        return np.full(len(vectors), np.pi)
    radial = expected_directions(vectors[:, :2], foe_h)
    dot = radial[:, 0] * vectors[:, 2] + radial[:, 1] * vectors[:, 3]
    cross = radial[:, 0] * vectors[:, 3] - radial[:, 1] * vectors[:, 2]
    return np.arctan2(np.abs(cross), dot)


def residual_flow(vectors: np.ndarray, foe_h: np.ndarray | None) -> np.ndarray:
    """Length (px/frame) of the part of each vector the FOE does not explain.

    The vector minus its component along the expected direction when that
    component is positive (the background's motion), i.e. ``|v| sin(angle)`` for
    deviations up to 90 degrees and ``|v|`` beyond. With no FOE it is ``|v|``.
    """
    length = np.hypot(vectors[:, 2], vectors[:, 3])
    if foe_h is None:
        return length
    angle = deviation_angles(vectors, foe_h)
    return np.where(angle < np.pi / 2, length * np.sin(angle), length)
