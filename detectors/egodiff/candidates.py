"""Stage 2 of `egomotion-diff`: candidates from the registered CMO difference.

Li et al. (IROS 2016) subtract the motion-compensated previous frame from the
current one and take the moving-object candidates from what remains. Small
aircraft are small features, so the difference here is taken between CMO
(close-minus-open) responses (`detectors.morphology`, shared with the other
detectors), which keep features smaller than the structuring element and flatten
the sky, the sea and the slopes:

``D = max(0, CMO(I_t) - dilate(warp(CMO(I_{t-1}))))``

- only the positive part: a feature present now where the background had none.
  The ghost of a moving target (where it was) is negative and vanishes, so one
  target gives one candidate;
- the warped previous response is dilated by ``tolerance_px`` first: bilinear
  warping smears a 1-px feature over two, and sub-pixel registration error would
  otherwise leave every fine background feature as residue;
- the threshold is ``threshold_sigma`` robust standard deviations of the signed
  difference (1.4826 MAD, Huber's robust scale estimate), at least
  ``min_threshold`` gray levels (noise-free renders have a MAD of 0);
- the mask is dilated by ``merge_px`` to join a target's fragments, split into
  8-connected components, and components larger than ``max_area`` (the signature
  of misregistration, or of a near slope off the homography's plane) are
  dropped. When more than ``max_changed_fraction`` of the frame is above the
  threshold, the registration failed and the frame gives no candidates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from detectors.morphology import close_minus_open, close_minus_open_lines, structuring_element
from detectors.noise import robust_sigma
from detectors.registration import warp_previous
from plumbing.params import param, search, validate
from plumbing.pixels import opencv_to_project


@dataclass(frozen=True)
class CandidateParams:
    """Parameters of the candidate stage.

    Attributes
    ----------
    cmo : {"rect", "lines"}
        CMO element: a ``cmo_size`` square, or the minimum of the horizontal and
        vertical ``cmo_size`` lines (Lai et al.; suppresses long straight edges).
        ``"rect"``: an aircraft's wings and fuselage are thin in one direction,
        so a square responds to the whole airframe.
    cmo_size : int
        Element side (px), odd, >= 3. 11: the paper detector's CMO size (its
        section 3.1); features up to about this thickness respond.
    tolerance_px : int
        Radius (px) of the dilation of the warped previous response, >= 0. 1:
        absorbs the half-pixel smear of bilinear warping.
    threshold_sigma : float
        Threshold in robust standard deviations of the signed difference, > 0.
    min_threshold : float
        Smallest threshold, gray levels of CMO response (0-255), > 0.
    noise_stride : int
        The robust scale is estimated on every ``noise_stride``-th pixel of every
        ``noise_stride``-th row (a fixed grid, so deterministic), >= 1.
    border_px : int
        Pixels at the image border that give no candidates (the warp replicates
        the border there), >= 0.
    merge_px : int
        Dilation radius (px) of the thresholded mask, >= 0.
    min_area, max_area : int
        Area limits (px, after dilation) of a candidate component.
    max_changed_fraction : float
        Above this fraction of thresholded pixels the frame gives no candidates,
        in (0, 1].
    max_candidates : int
        At most this many candidates per frame, the strongest first, >= 1.
    local_contrast : float
        Local contrast test (`local_contrast_keep`), >= 0 (0: off). A candidate
        is kept only if its peak ``D`` is at least this many times the
        ``local_percentile``-th percentile of ``D`` in the ring ``local_px``
        wide around its box. The global threshold's
        robust scale is set by the sky, which fills most frames; textured
        ground (buildings, fences, grass) changes between registered frames by
        far more than the sky (video compression, aliasing, motion blur of a
        panning camera), and its change is neither a misregistration nor
        parallax (measured on ``V_AIRPLANE_021``, see ``README.md``). The test
        asks a candidate to stand out from the change around it, whatever the
        global scale. ``D`` (with the dilated reference), not the signed
        difference: a sub-pixel misregistration of fine texture, which the
        dilation absorbs, must not raise the level.
    local_px : int
        Width (px) of that ring, >= 2.
    local_gap : float
        The ring starts this fraction of the box's longer side outside the box,
        >= 0. A near aircraft's box from the silhouette step may miss its
        wingtips, whose ``D`` is as strong as the candidate's own: the default
        1.0 keeps them out of the ring (0.5 lost 6 of 28 hits of a full-size
        seed-1 close-in sequence, ``README.md``).
    local_percentile : float
        Percentile of the ring's absolute difference taken as its local change
        level, in (0, 100].
    """

    cmo: Literal["rect", "lines"] = param("rect", choices=("rect", "lines"))
    cmo_size: int = param(11, integer=True, ge=3)
    tolerance_px: int = param(1, integer=True, ge=0)
    threshold_sigma: float = param(6.0, gt=0)
    min_threshold: float = param(12.0, gt=0)
    noise_stride: int = param(4, integer=True, ge=1)
    border_px: int = param(4, integer=True, ge=0)
    merge_px: int = param(2, integer=True, ge=0)
    min_area: int = param(4, integer=True, ge=1)
    max_area: int = param(4000, integer=True, ge=1)
    max_changed_fraction: float = param(0.05, gt=0, le=1)
    max_candidates: int = param(40, integer=True, ge=1)
    local_contrast: float = param(5.0, ge=0, finite=True, search=search(0.0, 16.0))
    local_px: int = param(32, integer=True, ge=2, search=search(8, 48))
    local_gap: float = param(1.0, ge=0, finite=True, search=search(0.0, 1.5))
    local_percentile: float = param(99.0, gt=0, le=100, search=search(90.0, 100.0))

    def __post_init__(self) -> None:
        validate(
            self,
            [
                ("cmo_size", lambda: self.cmo_size % 2 == 1, "odd and >= 3"),
                ("max_area", lambda: self.max_area >= self.min_area, ">= min_area"),
            ],
        )


@dataclass(frozen=True)
class Candidates:
    """``M`` candidates of one frame.

    Attributes
    ----------
    boxes : (M, 4) ndarray of float64
        ``x0, y0, x1, y1`` in pixel edges (a one-pixel component at column 3 has
        ``x0 = 3, x1 = 4``).
    centres : (M, 2) ndarray of float64
        Centroids ``(x, y)`` of the components (px, in the boxes' convention:
        the centre of pixel column ``i`` is ``i + 0.5``).
    strength : (M,) ndarray of float64
        Peak of ``D`` in the component divided by the threshold (>= 1).
    threshold : float
        The frame's threshold (gray levels of CMO response).
    """

    boxes: np.ndarray
    centres: np.ndarray
    strength: np.ndarray
    threshold: float

    @classmethod
    def empty(cls, threshold: float = 0.0) -> Candidates:
        """No candidates."""
        return cls(np.zeros((0, 4)), np.zeros((0, 2)), np.zeros(0), threshold)

    def __len__(self) -> int:
        return len(self.boxes)

    def subset(self, keep: np.ndarray) -> Candidates:
        """The candidates where ``keep`` (bool mask or indices) selects."""
        return Candidates(self.boxes[keep], self.centres[keep], self.strength[keep], self.threshold)


def cmo_response(gray: np.ndarray, params: CandidateParams) -> np.ndarray:
    """The CMO response of a gray frame with the configured element (uint8)."""
    if params.cmo == "lines":
        return close_minus_open_lines(gray, params.cmo_size)
    return close_minus_open(gray, structuring_element("rect", params.cmo_size))


def dilate_reference(warped: np.ndarray, params: CandidateParams) -> np.ndarray:
    """The warped previous response dilated by ``tolerance_px`` (the reference of ``D``)."""
    if params.tolerance_px == 0:
        return warped
    size = 2 * params.tolerance_px + 1
    return cv2.dilate(warped, np.ones((size, size), np.uint8))


def robust_threshold(signed: np.ndarray, params: CandidateParams) -> float:
    """``max(min_threshold, threshold_sigma * 1.4826 * MAD)`` of ``signed``, on a grid."""
    s = params.noise_stride
    sample = signed[::s, ::s].ravel()
    return max(
        params.min_threshold, params.threshold_sigma * robust_sigma(sample - np.median(sample))
    )


def find_candidates(
    cmo_now: np.ndarray,
    cmo_previous: np.ndarray,
    homography: np.ndarray,
    params: CandidateParams,
) -> tuple[Candidates, np.ndarray]:
    """Candidates of the current frame.

    Parameters
    ----------
    cmo_now, cmo_previous : (H, W) ndarray of uint8
        CMO responses of the current and the previous frame.
    homography : (3, 3) ndarray
        Background homography, previous to current pixels.
    params : CandidateParams

    Returns
    -------
    candidates : Candidates
    warped : (H, W) ndarray of float32
        ``warp(CMO(I_{t-1}))`` before the dilation (the parallax test shifts it).
    """
    warped = warp_previous(cmo_previous, homography)
    reference = dilate_reference(warped, params)
    now = cmo_now.astype(np.float32)
    signed = now - warped.astype(np.float32)
    threshold = robust_threshold(signed, params)
    positive = now - reference.astype(np.float32)
    mask = (positive > threshold).astype(np.uint8)
    b = params.border_px
    if b > 0:
        mask[:b], mask[-b:], mask[:, :b], mask[:, -b:] = 0, 0, 0, 0
    empty = Candidates.empty(threshold)
    if np.count_nonzero(mask) > params.max_changed_fraction * mask.size:
        return empty, warped.astype(np.float32)
    if params.merge_px > 0:
        size = 2 * params.merge_px + 1
        mask = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count <= 1:
        return empty, warped.astype(np.float32)
    areas = stats[:, cv2.CC_STAT_AREA]
    ids = np.arange(1, count)
    ids = ids[(areas[ids] >= params.min_area) & (areas[ids] <= params.max_area)]
    if len(ids) == 0:
        return empty, warped.astype(np.float32)
    # Every component holds a pixel above the threshold (the dilation only grows
    # them); its peak, over the mask's pixels only (a small share of the frame).
    on = np.flatnonzero(mask)
    peaks = np.zeros(count)
    np.maximum.at(peaks, labels.ravel()[on], positive.ravel()[on])
    peak = peaks[ids]
    # Strongest first; the label breaks ties so the order is deterministic.
    order = np.lexsort((ids, -peak))[: params.max_candidates]
    ids, peak = ids[order], peak[order]
    x, y, w, h = (stats[ids, k].astype(np.float64) for k in range(4))
    boxes = np.column_stack([x, y, x + w, y + h])
    # OpenCV's centroids are in pixel indices; the project's pixel centres are at +0.5.
    centres = opencv_to_project(centroids[ids])
    return Candidates(boxes, centres, peak / threshold, threshold), warped.astype(np.float32)


def local_contrast_keep(
    candidates: Candidates, positive: np.ndarray, params: CandidateParams
) -> np.ndarray:
    """Which candidates stand out from the change around them (bool per candidate).

    Parameters
    ----------
    candidates : Candidates
        The frame's candidates (boxes in pixel edges, strength = peak / threshold).
    positive : (H, W) ndarray of float32
        ``CMO_t - dilate(warp(CMO_{t-1}))``; its positive part is ``D``.
    params : CandidateParams
        ``local_contrast``, ``local_px``, ``local_percentile``.

    Returns
    -------
    keep : (M,) ndarray of bool
        ``peak(D) >= local_contrast * percentile(D, ring)``, where the ring
        is the box grown by ``g + local_px`` minus the box grown by ``g``, ``g =
        ceil(local_gap * longer side)`` (every other pixel of every other row,
        which bounds the cost of a large box). All True when the test
        is off (``local_contrast = 0``). A ring of flat sky, or of texture the
        registration explains, has a level of 0: a candidate there always passes.
    """
    m = len(candidates)
    keep = np.ones(m, bool)
    if params.local_contrast == 0 or m == 0:
        return keep
    height, width = positive.shape
    peaks = candidates.strength * candidates.threshold
    for i in range(m):
        x0, y0, x1, y1 = candidates.boxes[i].astype(int)
        gap = int(np.ceil(params.local_gap * max(x1 - x0, y1 - y0)))
        x0, y0, x1, y1 = x0 - gap, y0 - gap, x1 + gap, y1 + gap
        grow = params.local_px
        wx0, wy0 = max(x0 - grow, 0), max(y0 - grow, 0)
        wx1, wy1 = min(x1 + grow, width), min(y1 + grow, height)
        # A stride of 2 from the window's corner; the grown box is masked out
        # (its first strided row and column: the ceiling of the offset / 2).
        window = positive[wy0:wy1:2, wx0:wx1:2]
        ring = np.ones(window.shape, bool)
        ring[
            max(-(-(y0 - wy0) // 2), 0) : max(-(-(y1 - wy0) // 2), 0),
            max(-(-(x0 - wx0) // 2), 0) : max(-(-(x1 - wx0) // 2), 0),
        ] = False
        values = np.maximum(window[ring], 0.0)
        if len(values) == 0:
            continue
        level = np.percentile(values, params.local_percentile)
        keep[i] = peaks[i] >= params.local_contrast * level
    return keep
