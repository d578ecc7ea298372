"""Per-clip characteristics of labelled footage: what a detector is up against.

A detector's score on a real clip says little without the clip's difficulty: how
wide the target is (the paper: "The algorithm can detect obstacles as small as 32
pixels wide"), how fast it moves in the image, whether the camera moves, and
whether the target is seen against the sky or against textured ground. This
module computes those from a clip's labels and frames; ``python -m experiments
clips`` writes them as a table (`experiments/clips_cmd.py`).

The functions take plain arrays (labels in `datasets.labels.LABEL_COLUMNS` form,
gray frames, homographies), so that `metrics` needs no detector: the caller
estimates the background motion (``detectors.registration``) and passes it in.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from scipy.spatial.distance import cdist

from plumbing.params import param, validate

__all__ = [
    "ClipStatsParams",
    "background_texture",
    "box_difference",
    "centre_speeds",
    "homography_displacement",
    "object_extent",
    "residual_speeds",
    "size_summary",
    "textured_share",
]


@dataclass(frozen=True)
class ClipStatsParams:
    """Parameters of the per-clip characteristics.

    Attributes
    ----------
    percentiles : tuple of float
        Percentiles (0-100) of the label's width and height reported.
    min_widths_px : tuple of float
        Widths (px) for the share of labelled frames whose widest target is at
        least that wide (3 / 8 / 16 / 32: 32 is the paper's smallest obstacle).
    ring_px : float
        Width (px) of the ring around the label box where the local background's
        texture is measured (the box itself is left out: it holds the target).
    sky_texture : float
        Mean gradient magnitude (gray levels per px, Sobel divided by its gain of
        8) below which the ring around the box counts as sky, and above which a
        16 x 16 px block of the frame counts as textured (ground, buildings,
        trees): a clear or overcast sky is smooth, under 1 gray level per px in
        the Halmstad clips.
    contrast : float
        Gray levels by which a pixel of the box must differ from the ring's
        median to belong to the object (`object_extent`); at least 3 times the
        ring's median absolute deviation too.
    grid : int
        Points per side of the grid over the frame on which a homography's
        displacement is measured.
    """

    percentiles: tuple[float, ...] = param((10.0, 50.0, 90.0), ge=0, le=100, each=True)
    min_widths_px: tuple[float, ...] = param((3.0, 8.0, 16.0, 32.0), gt=0, each=True)
    ring_px: float = param(16.0, gt=0, finite=True)
    sky_texture: float = param(2.0, gt=0, finite=True)
    contrast: float = param(12.0, gt=0, finite=True)
    grid: int = param(9, integer=True, ge=2)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                ("percentiles", len(self.percentiles) > 0, "non-empty"),
                ("min_widths_px", len(self.min_widths_px) > 0, "non-empty"),
            ],
        )


def _check_labels(labels: pd.DataFrame, where: str) -> None:
    missing = [c for c in ("frame", "x0", "y0", "x1", "y1") if c not in labels.columns]
    if missing:
        raise ValueError(
            f"{where}: labels have no column(s) {missing}; columns: {list(labels.columns)}"
        )


def size_summary(
    labels: pd.DataFrame, params: ClipStatsParams = ClipStatsParams(), where: str = "labels"
) -> dict[str, float]:
    """Width and height percentiles of the label boxes and the shares of wide targets.

    Parameters
    ----------
    labels : DataFrame
        One row per labelled target and frame, with ``frame`` and the box
        ``x0, y0, x1, y1`` (px).
    params : ClipStatsParams
        Percentiles and widths.
    where : str
        Names the labels in error messages.

    Returns
    -------
    dict
        ``labelled_frames``; ``width_pP`` and ``height_pP`` (px) for each
        percentile ``P`` of ``params.percentiles`` over every row; and
        ``share_wide_N`` for each width ``N`` of ``params.min_widths_px``: the
        fraction of labelled frames whose widest target is at least ``N`` px wide.
        NaN without labels.
    """
    _check_labels(labels, where)
    width = (labels["x1"] - labels["x0"]).to_numpy(dtype=float)
    height = (labels["y1"] - labels["y0"]).to_numpy(dtype=float)
    out: dict[str, float] = {"labelled_frames": float(labels["frame"].nunique())}
    for p in params.percentiles:
        name = f"{p:g}"
        out[f"width_p{name}"] = float(np.percentile(width, p)) if len(width) else float("nan")
        out[f"height_p{name}"] = float(np.percentile(height, p)) if len(height) else float("nan")
    widest = pd.Series(width).groupby(labels["frame"].to_numpy()).max().to_numpy()
    for n in params.min_widths_px:
        out[f"share_wide_{n:g}"] = float(np.mean(widest >= n)) if len(widest) else float("nan")
    return out


def centre_speeds(labels: pd.DataFrame, where: str = "labels") -> np.ndarray:
    """Image speeds (px/frame) of the label centres between consecutive frames.

    For every frame ``f + 1`` that has labels and whose frame ``f`` has labels
    too, each target's centre is paired with the nearest centre of frame ``f``
    (labels carry no identity across frames; two birds far apart are paired
    right). Frames after a gap are skipped: a speed over a gap is no per-frame
    speed.

    Returns
    -------
    (M,) ndarray of float
        One speed per paired target, px/frame; empty when no two consecutive
        frames are labelled.
    """
    _check_labels(labels, where)
    if labels.empty:
        return np.zeros(0)
    cx = 0.5 * (labels["x0"] + labels["x1"]).to_numpy(dtype=float)
    cy = 0.5 * (labels["y0"] + labels["y1"]).to_numpy(dtype=float)
    frame = labels["frame"].to_numpy(dtype=np.int64)
    centres = {
        int(f): np.column_stack([cx[idx], cy[idx]])
        for f, idx in pd.Series(np.arange(len(frame))).groupby(frame).groups.items()
    }
    speeds: list[np.ndarray] = []
    # One small distance matrix per frame pair (a handful of targets): not a
    # per-pixel loop.
    for f, now in centres.items():
        before = centres.get(f - 1)
        if before is not None:
            speeds.append(cdist(now, before).min(axis=1))
    return np.concatenate(speeds) if speeds else np.zeros(0)


def residual_speeds(
    before: np.ndarray, now: np.ndarray, homography: np.ndarray | None
) -> np.ndarray:
    """Image speeds (px/frame) of targets against their background.

    Each centre of ``now`` is compared with the nearest centre of ``before``
    carried into the current frame by the background's homography: what is left
    is the target's own motion, which a motion detector sees. A camera that
    follows the target gives a large image speed of the background and a small
    one of the target; this is the difference.

    Parameters
    ----------
    before, now : (M, 2) and (N, 2) ndarray
        Target centres (px) in the previous and the current frame.
    homography : (3, 3) ndarray or None
        Previous to current frame; None (registration failed) gives NaN speeds.

    Returns
    -------
    (N,) ndarray of float
    """
    now = np.asarray(now, dtype=float).reshape(-1, 2)
    before = np.asarray(before, dtype=float).reshape(-1, 2)
    if homography is None or len(before) == 0:
        return np.full(len(now), np.nan)
    moved = cv2.perspectiveTransform(before.reshape(-1, 1, 2), np.asarray(homography, float))
    return cdist(now, moved.reshape(-1, 2)).min(axis=1)


def box_difference(
    current: np.ndarray, warped_previous: np.ndarray, boxes: Iterable[tuple[float, ...]]
) -> float:
    """Largest gray-level change (0-255) inside the label boxes between two frames.

    What a frame-differencing detector sees of the target: ``|current -
    warped_previous|`` (the previous frame registered into the current one, or
    the previous frame itself for a still camera), its maximum over the pixels
    of the boxes. A target that barely moves leaves a change of a few gray levels,
    under the thresholds of the differencing detectors (`frame-diff`: 25;
    `pf-saa`: at least 12). NaN without a box pixel in the frame.

    Parameters
    ----------
    current, warped_previous : (H, W) ndarray of uint8
    boxes : iterable of (x0, y0, x1, y1)
        The current frame's label boxes, px.
    """
    if current.shape != warped_previous.shape or current.ndim != 2:
        raise ValueError(
            f"current and warped_previous must be 2-D images of one shape, got "
            f"{current.shape} and {warped_previous.shape}"
        )
    h, w = current.shape
    best = float("nan")
    for x0, y0, x1, y1 in boxes:
        bx0, by0 = max(0, int(np.floor(x0))), max(0, int(np.floor(y0)))
        bx1, by1 = min(w, int(np.ceil(x1))), min(h, int(np.ceil(y1)))
        if bx1 <= bx0 or by1 <= by0:
            continue
        change = cv2.absdiff(current[by0:by1, bx0:bx1], warped_previous[by0:by1, bx0:bx1])
        best = float(np.nanmax([best, float(change.max())]))
    return best


def homography_displacement(
    homography: np.ndarray | None, width: int, height: int, grid: int = 9
) -> float:
    """Median displacement (px) of a grid of points over the frame under a homography.

    The background motion between two frames: 0 for a still camera, the shift for
    a pan seen as a translation. NaN when ``homography`` is None (the
    registration failed: too little texture, such as a clear sky).

    Parameters
    ----------
    homography : (3, 3) ndarray or None
        Maps pixels of the previous frame to the current one
        (`detectors.registration.estimate_homography`).
    width, height : int
        Frame size, px.
    grid : int
        Points per side of the grid (cell centres).
    """
    if homography is None:
        return float("nan")
    h = np.asarray(homography, dtype=float)
    if h.shape != (3, 3) or not np.all(np.isfinite(h)):
        raise ValueError(f"homography must be a finite 3x3 array, got shape {h.shape}")
    xs = (np.arange(grid) + 0.5) * width / grid
    ys = (np.arange(grid) + 0.5) * height / grid
    gx, gy = np.meshgrid(xs, ys)
    points = np.column_stack([gx.ravel(), gy.ravel(), np.ones(gx.size)])
    moved = points @ h.T
    moved = moved[:, :2] / moved[:, 2:3]
    return float(np.median(np.linalg.norm(moved - points[:, :2], axis=1)))


def _gradient(gray: np.ndarray) -> np.ndarray:
    """Sobel gradient magnitude divided by the kernel's gain of 8 (gray levels/px)."""
    image = gray.astype(np.float32)
    gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    return np.hypot(gx, gy) / 8.0


def textured_share(gray: np.ndarray, threshold: float = 2.0, block: int = 16) -> float:
    """Fraction of the frame's ``block`` x ``block`` px blocks whose mean gradient
    magnitude exceeds ``threshold`` gray levels/px: how much of the frame is
    ground, buildings or trees (clutter a detector can fire on) rather than sky.

    Blocks that the frame's size does not fill are left out.
    """
    if gray.ndim != 2:
        raise ValueError(f"gray must be a 2-D image, got shape {gray.shape}")
    h, w = (gray.shape[0] // block) * block, (gray.shape[1] // block) * block
    if h == 0 or w == 0:
        raise ValueError(f"gray of shape {gray.shape} is smaller than one {block} px block")
    magnitude = _gradient(gray)[:h, :w]
    means = magnitude.reshape(h // block, block, w // block, block).mean(axis=(1, 3))
    return float(np.mean(means > threshold))


def object_extent(
    gray: np.ndarray,
    box: tuple[float, float, float, float],
    ring_px: float = 16.0,
    contrast: float = 12.0,
) -> tuple[float, float]:
    """Width and height (px) of the object inside a label box.

    The Halmstad boxes are loose (a 20 x 25 px box around a helicopter a few px
    wide), so the box says little about what a detector sees. The object is the
    largest 8-connected set of box pixels that differ from the median of the
    ring around the box (the local background) by more than ``contrast`` gray
    levels and by more than 3 times the ring's median absolute deviation; its
    bounding box's width and height are returned, (0, 0) when no pixel differs.

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
    box : (x0, y0, x1, y1)
        Label box, px.
    ring_px : float
        Width of the background ring around the box, px.
    contrast : float
        Smallest difference from the background, gray levels.
    """
    if gray.ndim != 2:
        raise ValueError(f"gray must be a 2-D image, got shape {gray.shape}")
    h, w = gray.shape
    x0, y0, x1, y1 = (float(v) for v in box)
    r = float(ring_px)
    ox0, oy0 = max(0, int(np.floor(x0 - r))), max(0, int(np.floor(y0 - r)))
    ox1, oy1 = min(w, int(np.ceil(x1 + r))), min(h, int(np.ceil(y1 + r)))
    bx0, by0 = max(0, int(np.floor(x0))), max(0, int(np.floor(y0)))
    bx1, by1 = min(w, int(np.ceil(x1))), min(h, int(np.ceil(y1)))
    if bx1 <= bx0 or by1 <= by0:
        return 0.0, 0.0
    outer = gray[oy0:oy1, ox0:ox1].astype(np.float32)
    ring = np.ones(outer.shape, dtype=bool)
    ring[by0 - oy0 : by1 - oy0, bx0 - ox0 : bx1 - ox0] = False
    if not ring.any():
        return 0.0, 0.0
    background = outer[ring]
    level = float(np.median(background))
    spread = float(np.median(np.abs(background - level)))
    inside = gray[by0:by1, bx0:bx1].astype(np.float32)
    differs = (np.abs(inside - level) > max(contrast, 3.0 * spread)).astype(np.uint8)
    n, _, stats, _ = cv2.connectedComponentsWithStats(differs, connectivity=8)
    if n <= 1:
        return 0.0, 0.0
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return float(stats[largest, cv2.CC_STAT_WIDTH]), float(stats[largest, cv2.CC_STAT_HEIGHT])


def background_texture(
    gray: np.ndarray, boxes: Iterable[tuple[float, float, float, float]], ring_px: float = 16.0
) -> float:
    """Mean gradient magnitude (gray levels/px) in a ring around the label boxes.

    The local background the target is seen against: the ring is the boxes grown
    by ``ring_px`` on every side, less the boxes themselves (and less the frame's
    outside). Sobel's 3x3 kernel has a gain of 8 on a unit ramp, so the magnitude
    is divided by 8: a ramp of 1 gray level per px gives 1.

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The frame in gray levels.
    boxes : iterable of (x0, y0, x1, y1)
        The frame's label boxes, px.
    ring_px : float
        Width of the ring, px.

    Returns
    -------
    float
        NaN when the ring has no pixel inside the frame (no boxes).
    """
    if gray.ndim != 2:
        raise ValueError(f"gray must be a 2-D image, got shape {gray.shape}")
    h, w = gray.shape
    boxes = [tuple(float(v) for v in b) for b in boxes]
    if not boxes:
        return float("nan")
    arr = np.asarray(boxes)
    # Work on the crop around the boxes only: the rest of the frame is not needed.
    r = float(ring_px)
    cx0 = int(max(0, np.floor(arr[:, 0].min() - r) - 1))
    cy0 = int(max(0, np.floor(arr[:, 1].min() - r) - 1))
    cx1 = int(min(w, np.ceil(arr[:, 2].max() + r) + 1))
    cy1 = int(min(h, np.ceil(arr[:, 3].max() + r) + 1))
    if cx1 <= cx0 or cy1 <= cy0:
        return float("nan")
    crop = gray[cy0:cy1, cx0:cx1]
    magnitude = _gradient(crop)
    yy, xx = np.mgrid[cy0:cy1, cx0:cx1]
    px, py = xx + 0.5, yy + 0.5  # pixel centres
    grown = np.zeros(crop.shape, dtype=bool)
    inside = np.zeros(crop.shape, dtype=bool)
    for x0, y0, x1, y1 in arr:
        grown |= (px >= x0 - r) & (px < x1 + r) & (py >= y0 - r) & (py < y1 + r)
        inside |= (px >= x0) & (px < x1) & (py >= y0) & (py < y1)
    ring = grown & ~inside
    # The Sobel kernel reaches one pixel out: leave the crop's own border out
    # unless it is the frame's border (replicated there, as at any frame edge).
    ring[0, :] &= cy0 == 0
    ring[-1, :] &= cy1 == h
    ring[:, 0] &= cx0 == 0
    ring[:, -1] &= cx1 == w
    if not ring.any():
        return float("nan")
    # The mean, not the median: compressed sky is flat to the gray level, so the
    # median is 0 both for open sky and for a ring that a roof edge crosses.
    return float(np.mean(magnitude[ring]))
