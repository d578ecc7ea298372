"""The fast variant's optional refinement: the faithful flow where the candidates are.

The half-size flow of `of-foe-dbscan-fast` finds the faithful detector's targets
(same recall) but its background directions are noisier (18 degrees from the
faithful flow's at the 90th percentile, README "The fast variant"), so more
background cells pass the candidate test. Only the candidates and their
neighbourhood decide the clusters: with ``refine.enabled`` the full-resolution
Farnebäck flow of the faithful detector is computed on crops of the CMO pair
around the candidate cells alone, those cells' flow replaced by it, and the
candidate test and DBSCAN done again on it (with the FOE of the half-size flow,
which all cells vote for). Same vectors, FOE and DBSCAN stages as the faithful
detector; the flow of the few percent of the image that can become a detection is
the faithful one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from detectors.ofdbscan.flow import FarnebackParams
from detectors.ofdbscan.vectors import Grid
from plumbing.params import param, validate


@dataclass(frozen=True)
class RefineParams:
    """Full-resolution flow on crops around the half-size flow's candidates.

    Attributes
    ----------
    enabled : bool
        Refine (default False: the fast variant's flow is the half-size one alone).
    margin_cells : int
        Grid cells added on every side of the candidate cells (8-connected groups
        of the dilated candidate mask become one crop each). 4 cells = 32 px at
        the default grid: room for the 15 px window and for the cells a target's
        motion spreads into.
    farneback : FarnebackParams
        The crops' flow (default: the faithful detector's, `FarnebackParams()`).
    """

    enabled: bool = False
    margin_cells: int = param(4, integer=True, ge=0)
    farneback: FarnebackParams = field(default_factory=FarnebackParams)

    def __post_init__(self) -> None:
        validate(self)


def candidate_crops(kept: np.ndarray, grid: Grid, margin_cells: int) -> list[tuple[int, ...]]:
    """Cell rectangles ``(col, row, n_cols, n_rows)`` covering the candidates.

    Parameters
    ----------
    kept : (N, 4) ndarray
        The candidates ``x, y, dx, dy`` (grid cell centres, full-resolution px).
    grid : Grid
    margin_cells : int
        Dilation of the candidate mask, cells.

    Returns
    -------
    list of (int, int, int, int)
        One rectangle per 8-connected group of the dilated mask, clipped to the grid.
    """
    if len(kept) == 0:
        return []
    mask = np.zeros((grid.ny, grid.nx), np.uint8)
    cols = np.clip((kept[:, 0] / grid.cell[0]).astype(int), 0, grid.nx - 1)
    rows = np.clip((kept[:, 1] / grid.cell[1]).astype(int), 0, grid.ny - 1)
    mask[rows, cols] = 1
    if margin_cells > 0:
        side = 2 * margin_cells + 1
        mask = cv2.dilate(mask, np.ones((side, side), np.uint8))
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return [tuple(int(v) for v in stats[j, :4]) for j in range(1, n)]


def refine_cells(
    cells: np.ndarray,
    kept: np.ndarray,
    previous: np.ndarray,
    current: np.ndarray,
    grid: Grid,
    params: RefineParams,
) -> tuple[np.ndarray, int]:
    """The cell flow with the faithful flow on the crops around ``kept``.

    Parameters
    ----------
    cells : (grid.ny * grid.nx, 2) ndarray
        The half-size flow's `vectors.cell_flow` (full-resolution px/frame).
    kept : (N, 4) ndarray
        Its candidates.
    previous, current : (H, W) ndarray of uint8
        The full-resolution CMO pair.
    grid : Grid
    params : RefineParams

    Returns
    -------
    cells : (grid.ny * grid.nx, 2) ndarray of float64
        A copy of ``cells`` with the crops' cells from the full-resolution flow,
        except each crop's outermost ring of cells inside the image (their flow
        has the crop's own border effects; they keep the half-size value).
    area : int
        Pixels the full-resolution flow was computed on.
    """
    if previous.shape != (grid.height, grid.width) or current.shape != previous.shape:
        raise ValueError(
            f"refine_cells: the CMO pair must be the grid's {grid.height}x{grid.width}, "
            f"got {previous.shape} and {current.shape}"
        )
    out = cells.reshape(grid.ny, grid.nx, 2).astype(np.float64, copy=True)
    args = params.farneback.args()
    # Each crop starts from zero flow (no initial flow across crops).
    args = (*args[:-1], args[-1] & ~cv2.OPTFLOW_USE_INITIAL_FLOW)
    area = 0
    for col, row, n_cols, n_rows in candidate_crops(kept, grid, params.margin_cells):
        # Cell edges in pixels (cells are width / nx wide, not always integral).
        x0, x1 = round(col * grid.cell[0]), round((col + n_cols) * grid.cell[0])
        y0, y1 = round(row * grid.cell[1]), round((row + n_rows) * grid.cell[1])
        flow = cv2.calcOpticalFlowFarneback(
            previous[y0:y1, x0:x1], current[y0:y1, x0:x1], None, *args
        )
        area += (x1 - x0) * (y1 - y0)
        crop_cells = cv2.resize(flow, (n_cols, n_rows), interpolation=cv2.INTER_AREA)
        inner = np.zeros((n_rows, n_cols), bool)
        inner[1:-1, 1:-1] = True
        # The image border is no crop border: those cells are as good as any.
        inner[:, 0] |= col == 0
        inner[0, :] |= row == 0
        inner[:, -1] |= col + n_cols == grid.nx
        inner[-1, :] |= row + n_rows == grid.ny
        region = out[row : row + n_rows, col : col + n_cols]
        region[inner] = crop_cells[inner]
    return out.reshape(-1, 2), area
