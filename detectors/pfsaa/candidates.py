"""Candidate objects: compact blobs of the registered frame difference.

Stage 1 of `pf-saa` (see ``README.md`` beside this file). The ownship's motion is
compensated by registering the previous frame onto the current one with the
background homography (`detectors.registration`); what still differs after that is
either an independently moving object, or noise and registration residue. The
difference is thresholded at a multiple of its own robust noise level, fragments
are merged by a dilation, and each connected blob of plausible size becomes a
candidate: its intensity-weighted centroid (the particle filter's measurement) and
the bounding box of its above-threshold pixels (the box a detection reports).

All coordinates follow the project's convention: ``x`` column, ``y`` row, origin at
the top-left corner of the top-left pixel, so pixel ``(i, j)`` covers
``[j, j + 1) x [i, i + 1)`` and has its centre at ``(j + 0.5, i + 0.5)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from detectors.noise import MAD_TO_SIGMA
from detectors.registration import warp_previous
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class CandidateParams:
    """Parameters of candidate extraction.

    Attributes
    ----------
    blur_sigma : float
        Gaussian blur (pixels) of both frames before differencing. 1.0 suppresses
        the sensor noise and the aliasing of the bilinear warp on fine texture,
        without erasing targets of a few pixels. 0 disables it.
    threshold_sigma : float
        A pixel differs when ``|difference|`` exceeds this many robust standard
        deviations of the difference image (1.4826 x its median absolute value,
        which is dominated by the background). 4.0 makes a false pixel from
        Gaussian noise a 6e-5 event, about 20 isolated pixels in a 640x480 frame,
        which `min_pixels` then removes.
    min_threshold : float
        Floor of the threshold, gray levels (0-255). 12 keeps a near-noiseless
        synthetic frame from turning quantisation steps into candidates.
    merge_px : int
        Radius (pixels) of the elliptical dilation that merges the fragments of
        one object (the leading and trailing edges of a moving blob) into one
        component. 4 bridges gaps of up to 8 px.
    min_pixels : int
        Smallest number of above-threshold pixels a component must hold. 3 keeps
        a distant aircraft of 2x2 px moving by a pixel, and drops isolated noise.
    max_area_fraction : float
        Largest box area of a candidate as a fraction of the image. 0.05: an
        aircraft covering more than 5 % of the frame is already past avoiding,
        while a large region is the signature of misregistration.
    max_aspect : float
        Largest ratio of the longer to the shorter side of a candidate's box. 8
        keeps an aircraft moving by its own length per frame (a 10x3-px target
        gives a 20x3-px difference) and rejects the thin residue that a sub-pixel
        misregistration leaves along long straight edges: the horizon, coastlines,
        ridges and roads.
    max_changed_fraction : float
        If more than this fraction of the image differs, the registration has
        failed (or the scene changed wholesale) and the frame gives no
        candidates. 0.1 is far above a frame's worth of targets.
    border_px : int
        Candidates are taken only from pixels at least this far inside the part
        of the current frame that the warped previous frame covers, and inside the
        image: at the edge of the covered region the warp replicates border
        pixels, and near the image edges the blur does. 3 px; with the CMO
        pre-filter half its element length is added.
    max_candidates : int
        At most this many candidates per frame, the strongest first. 20 bounds
        the particle filter's work on a frame full of clutter.
    cmo_length : int
        Length (pixels) of the line elements of the optional close-minus-open
        pre-filter (`detectors.morphology.close_minus_open_lines`) applied to both
        frames before differencing; 0 (default) disables it. The CMO keeps compact
        features such as a distant aircraft and removes large smooth structures,
        whose misregistration otherwise shows up in the difference.
    """

    blur_sigma: float = param(1.0, ge=0)
    threshold_sigma: float = param(4.0, gt=0, search=search(2.0, 8.0))
    min_threshold: float = param(12.0, ge=0, lt=255, search=search(4.0, 30.0))
    merge_px: int = param(4, integer=True, ge=0)
    min_pixels: int = param(3, integer=True, ge=1)
    max_area_fraction: float = param(0.05, gt=0, le=1)
    max_aspect: float = param(8.0, ge=1)
    max_changed_fraction: float = param(0.1, gt=0, le=1)
    border_px: int = param(3, integer=True, ge=0)
    max_candidates: int = param(20, integer=True, ge=1)
    cmo_length: int = param(0, integer=True, ge=0)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "cmo_length",
                    lambda: self.cmo_length == 0 or self.cmo_length >= 3,
                    "0 (off) or >= 3",
                )
            ],
        )


@dataclass(frozen=True)
class Candidates:
    """The candidate objects of one frame (``M`` of them, strongest first).

    Attributes
    ----------
    centres : (M, 2) ndarray of float64
        Intensity-weighted centroid ``(x, y)`` of each blob's changed pixels, px.
    boxes : (M, 4) ndarray of float64
        ``(x0, y0, x1, y1)`` of each blob's changed pixels (pixel edges), px.
    strengths : (M,) ndarray of float64
        Mean absolute difference of the changed pixels, over 255 (0-1).
    grown : (M,) ndarray of bool, optional
        Whether the box is the object's silhouette in the current frame
        (`detectors.pfsaa.extent`) rather than the box of its difference; all
        False when omitted.
    """

    centres: np.ndarray
    boxes: np.ndarray
    strengths: np.ndarray
    grown: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.grown is None:
            object.__setattr__(self, "grown", np.zeros(len(self.strengths), bool))

    def __len__(self) -> int:
        return len(self.strengths)

    @classmethod
    def empty(cls) -> Candidates:
        return cls(np.zeros((0, 2)), np.zeros((0, 4)), np.zeros(0))

    def take(self, index: np.ndarray) -> Candidates:
        """The candidates at ``index`` (an integer or boolean array), in that order."""
        return Candidates(
            self.centres[index], self.boxes[index], self.strengths[index], self.grown[index]
        )


def robust_threshold(diff: np.ndarray, params: CandidateParams) -> float:
    """``max(min_threshold, threshold_sigma * 1.4826 * median(diff))``.

    Parameters
    ----------
    diff : (H, W) ndarray of uint8
        Absolute difference image.

    Returns
    -------
    float
        Threshold in gray levels. The median comes from the 256-bin histogram,
        which is exact for uint8 and much faster than sorting.
    """
    histogram = cv2.calcHist([diff], [0], None, [256], [0, 256]).ravel()
    median = int(np.searchsorted(np.cumsum(histogram), (diff.size + 1) / 2.0))
    return max(params.min_threshold, params.threshold_sigma * MAD_TO_SIGMA * median)


def covered_mask(shape: tuple[int, int], homography: np.ndarray, inset_px: int) -> np.ndarray:
    """uint8 mask (255) of the current-frame pixels that the warped previous frame
    covers, eroded by ``inset_px`` (from the image edges too).

    Parameters
    ----------
    shape : (int, int)
        ``(H, W)``.
    homography : (3, 3) ndarray
        Previous-to-current homography in OpenCV pixel coordinates (pixel centres
        at integers), as `detectors.registration.estimate_homography` returns it.
    inset_px : int
        Erosion in pixels.
    """
    height, width = shape
    corners = np.array([[[0, 0], [width - 1, 0], [width - 1, height - 1], [0, height - 1]]], float)
    mapped = cv2.perspectiveTransform(corners, homography)[0]
    mask = np.zeros((height, width), np.uint8)
    # A homography keeps the image quadrilateral convex unless it maps a corner
    # through infinity; then nothing sensible is covered.
    if np.all(np.isfinite(mapped)):
        cv2.fillConvexPoly(mask, np.round(mapped * 16).astype(np.int32), 255, cv2.LINE_8, 4)
    if inset_px > 0:
        # Eroded from the image edges too: filters with a replicated border (blur,
        # CMO) differ there between frames when the content moves.
        mask = cv2.erode(
            mask,
            np.ones((3, 3), np.uint8),
            iterations=inset_px,
            borderType=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
    return mask


def registered_difference(
    previous: np.ndarray,
    current: np.ndarray,
    homography: np.ndarray,
    border_px: int = 3,
    warped: np.ndarray | None = None,
) -> np.ndarray:
    """``|current - warp(previous)|`` with the uncovered border set to 0.

    Parameters
    ----------
    previous, current : (H, W) ndarray of uint8
        Consecutive (pre-filtered) gray frames.
    homography : (3, 3) ndarray
        Previous-to-current homography in OpenCV pixel coordinates.
    border_px : int
        Inset of the covered region (see `covered_mask`).
    warped : (H, W) ndarray of uint8, optional
        ``warp_previous(previous, homography)`` when the caller already has it.

    Returns
    -------
    (H, W) ndarray of uint8
    """
    if warped is None:
        warped = warp_previous(previous, homography)
    diff = cv2.absdiff(warped, current)
    return cv2.bitwise_and(diff, covered_mask(current.shape, homography, border_px))


def extract_candidates(
    diff: np.ndarray, params: CandidateParams = CandidateParams(), limit: int | None = None
) -> Candidates:
    """Compact blobs of a registered difference image.

    Parameters
    ----------
    diff : (H, W) ndarray of uint8
        ``|current - registered previous|``.
    params : CandidateParams
        Threshold, merging and size limits.
    limit : int, optional
        Keep at most this many (default ``params.max_candidates``).

    Returns
    -------
    Candidates
        Strongest (mean difference) first; ties broken by position, so the order
        is deterministic.
    """
    if diff.ndim != 2 or diff.dtype != np.uint8:
        raise ValueError(
            f"extract_candidates: expected an (H, W) uint8 difference image, got "
            f"{diff.dtype} {diff.shape}"
        )
    height, width = diff.shape
    threshold = robust_threshold(diff, params)
    changed = (diff > threshold).view(np.uint8)
    n_changed = cv2.countNonZero(changed)
    if n_changed == 0 or n_changed > params.max_changed_fraction * diff.size:
        return Candidates.empty()
    merged = changed
    if params.merge_px > 0:
        size = 2 * params.merge_px + 1
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
        merged = cv2.dilate(changed, kernel)
    n_labels, labels = cv2.connectedComponents(merged, connectivity=8, ltype=cv2.CV_32S)
    # Statistics of the changed pixels only, not of the dilation around them.
    points = cv2.findNonZero(changed).reshape(-1, 2)  # (x, y), row-major like np.nonzero
    rows, cols = points[:, 1].astype(np.intp), points[:, 0].astype(np.intp)
    owner = labels[rows, cols]
    weight = diff[rows, cols].astype(np.float64)
    count = np.bincount(owner, minlength=n_labels)
    mass = np.bincount(owner, weights=weight, minlength=n_labels)
    safe_mass = np.maximum(mass, 1e-12)
    cx = np.bincount(owner, weights=weight * (cols + 0.5), minlength=n_labels) / safe_mass
    cy = np.bincount(owner, weights=weight * (rows + 0.5), minlength=n_labels) / safe_mass
    # Box of each blob's changed pixels: min and max over runs of equal owner.
    by_owner = np.argsort(owner, kind="stable")
    owner_sorted = owner[by_owner]
    starts = np.flatnonzero(np.r_[True, owner_sorted[1:] != owner_sorted[:-1]])
    present = owner_sorted[starts]
    boxes = np.zeros((n_labels, 4))
    boxes[present, 0] = np.minimum.reduceat(cols[by_owner], starts)
    boxes[present, 1] = np.minimum.reduceat(rows[by_owner], starts)
    boxes[present, 2] = np.maximum.reduceat(cols[by_owner], starts) + 1
    boxes[present, 3] = np.maximum.reduceat(rows[by_owner], starts) + 1
    sides = np.stack([boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]])
    area = sides[0] * sides[1]
    aspect = sides.max(axis=0) / np.maximum(sides.min(axis=0), 1.0)
    keep = np.flatnonzero(
        (count >= params.min_pixels)
        & (area <= params.max_area_fraction * height * width)
        & (aspect <= params.max_aspect)
    )
    keep = keep[keep > 0]
    if len(keep) == 0:
        return Candidates.empty()
    strengths = mass[keep] / count[keep] / 255.0
    limit = params.max_candidates if limit is None else limit
    order = np.lexsort((cx[keep], cy[keep], -strengths))[:limit]
    keep = keep[order]
    return Candidates(
        centres=np.column_stack([cx[keep], cy[keep]]),
        boxes=boxes[keep],
        strengths=strengths[order],
    )
