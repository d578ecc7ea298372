"""Stage 3 of `egomotion-diff`: drop candidates that the local background explains.

A homography is exact only for a rotating camera or for one plane. Near terrain
(a ridge below the ownship, a mountain rising above the far slopes) moves faster
in the image than the plane the homography fitted, so its fine texture survives
the registered difference, frame after frame, at a consistent place: a persistent
candidate that a track confirmation alone would accept. Li et al. prune
candidates "based on their motion patterns compared with the background" (Ye, Li
et al. 2018, the same group's description of the IROS 2016 pipeline).

This test measures the *local* residual motion ``d`` of the background around
each candidate, from two sources of KLT tracks:

- the features the registration has already tracked (`detectors.egodiff.background`),
  with their residuals ``moved - H(points)``; but the registration's corner
  budget goes to the strongest texture of the frame, so a low-contrast near slope
  may hold few of them;
- so, in addition, ``probes`` points on a square ring around the candidate
  (``probe_px`` beyond its box: the candidate itself never enters their KLT
  window), tracked by pyramidal Lucas-Kanade from the *registered* previous frame
  to the current one: what they move is the residual itself. Probes on
  untextured sky (smallest eigenvalue of the KLT structure tensor below
  ``probe_min_eigenvalue``) or failing the forward-backward check are dropped.

``d`` is the median residual of the probes where at least ``min_features`` of
them are kept (the nearest evidence), else of the registration's features in the
ring ``gap_px`` to ``radius_px`` from the box. When the tracks agree on a ``d`` of
at least ``min_shift_px``, the background there is off the homography's plane; the
candidate is then re-tested with the warped previous response shifted by
``d``. Parallax residue moves with its background
and disappears (at most ``explained_fraction`` of its pixels stay above the
threshold); an aircraft moves against its background and stays. In sky, with no
features around, nothing is tested and nothing is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from detectors.egodiff.background import BackgroundMotion
from detectors.egodiff.candidates import Candidates
from plumbing.params import param, validate
from plumbing.pixels import opencv_to_project, project_to_opencv


@dataclass(frozen=True)
class ParallaxParams:
    """Parameters of the residual-flow consistency test.

    Attributes
    ----------
    parallax_test : bool
        Apply the test (the ablation switch).
    gap_px, radius_px : float
        The ring of features around a candidate's box: Chebyshev distance from
        the box in ``(gap_px, radius_px]`` (px). 3 and 48: clear of the target's
        own edges, near enough that the background's depth is the candidate's.
    min_features : int
        Fewest features in the ring for a local motion estimate, >= 1.
    min_shift_px : float
        Smallest local residual (px per frame) that counts as parallax, >= 0;
        below it the dilation of the warped response absorbs the residue.
    max_spread_px : float
        The ring's residuals must agree: their median absolute deviation from
        ``d`` at most this (px), > 0; a ring that straddles two depths gives no
        estimate.
    explained_fraction : float
        The candidate is parallax when at most this fraction of its pixels above
        the threshold stay above it after the shift, in [0, 1).
    probes : int
        KLT probes per candidate, evenly spaced on the square ring (0: the
        registration's features only).
    probe_px : float
        Distance (px) of the probes from the candidate's box, > ``probe_window / 2
        + gap_px`` so that a probe's window never holds the candidate.
    probe_window : int
        KLT window side (px) of the probes, odd, >= 5.
    probe_min_eigenvalue : float
        Smallest eigenvalue of a probe's spatial gradient matrix (OpenCV's
        normalised ``minEigThreshold``) for it to count, > 0: rejects sky.
    probe_fb_px : float
        Largest forward-backward error (px) of a probe, > 0.
    """

    parallax_test: bool = param(True, choices=(True, False))
    gap_px: float = param(3.0, ge=0)
    radius_px: float = param(48.0, gt=0)
    min_features: int = param(3, integer=True, ge=1)
    min_shift_px: float = param(0.5, ge=0)
    max_spread_px: float = param(1.5, gt=0)
    explained_fraction: float = param(0.3, ge=0, lt=1)
    probes: int = param(12, integer=True, ge=0)
    probe_px: float = param(12.0, gt=0)
    probe_window: int = param(15, integer=True, ge=5)
    probe_min_eigenvalue: float = param(1e-4, gt=0)
    probe_fb_px: float = param(0.5, gt=0)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                ("radius_px", lambda: self.radius_px > self.gap_px, "> gap_px"),
                ("probe_window", lambda: self.probe_window % 2 == 1, "odd, >= 5"),
                (
                    "probe_px",
                    lambda: self.probe_px > self.probe_window / 2 + self.gap_px,
                    "> probe_window / 2 + gap_px",
                ),
            ],
        )


def probe_residuals(
    candidates: Candidates,
    warped_gray: np.ndarray,
    current_gray: np.ndarray,
    params: ParallaxParams,
) -> tuple[np.ndarray, np.ndarray]:
    """KLT probes on a ring around every candidate, registered frame to current.

    Returns
    -------
    points : (K, 2) ndarray
        The probes kept (textured, forward-backward consistent), in the current
        frame (px).
    residual : (K, 2) ndarray
        Their motion from the registered previous frame (px per frame).
    """
    empty = np.zeros((0, 2))
    if params.probes == 0 or len(candidates) == 0:
        return empty, empty
    b = candidates.boxes
    # Evenly spaced along the perimeter of the box grown by probe_px.
    x0, y0 = b[:, :1] - params.probe_px, b[:, 1:2] - params.probe_px
    x1, y1 = b[:, 2:3] + params.probe_px, b[:, 3:4] + params.probe_px
    w, h = x1 - x0, y1 - y0
    s = (np.arange(params.probes) + 0.5) / params.probes * 2 * (w + h)  # (M, P)
    top, right, bottom = s < w, (s >= w) & (s < w + h), (s >= w + h) & (s < 2 * w + h)
    px = np.where(top, x0 + s, np.where(right, x1, np.where(bottom, x1 - (s - w - h), x0)))
    py = np.where(
        top, y0, np.where(right, y0 + (s - w), np.where(bottom, y1, y1 - (s - 2 * w - h)))
    )
    height, width = current_gray.shape
    start = project_to_opencv(np.column_stack([px.ravel(), py.ravel()]))
    inside = (
        (start[:, 0] >= 0)
        & (start[:, 0] <= width - 1)
        & (start[:, 1] >= 0)
        & (start[:, 1] <= height - 1)
    )
    start = start[inside].astype(np.float32).reshape(-1, 1, 2)
    if len(start) == 0:
        return empty, empty
    window = (params.probe_window, params.probe_window)
    flags = cv2.OPTFLOW_LK_GET_MIN_EIGENVALS
    fwd, ok_f, eig = cv2.calcOpticalFlowPyrLK(
        warped_gray, current_gray, start, None, winSize=window, maxLevel=1, flags=flags
    )
    back, ok_b, _ = cv2.calcOpticalFlowPyrLK(
        current_gray, warped_gray, fwd, None, winSize=window, maxLevel=1
    )
    fb = np.linalg.norm((back - start).reshape(-1, 2), axis=1)
    good = (
        (ok_f.ravel() == 1)
        & (ok_b.ravel() == 1)
        & (eig.ravel() >= params.probe_min_eigenvalue)
        & (fb <= params.probe_fb_px)
    )
    moved = fwd.reshape(-1, 2)[good].astype(np.float64)
    return opencv_to_project(moved), moved - start.reshape(-1, 2)[good]


def local_residuals(
    candidates: Candidates, motion: BackgroundMotion, params: ParallaxParams
) -> tuple[np.ndarray, np.ndarray]:
    """Local residual background motion around each candidate.

    Returns
    -------
    shift : (M, 2) ndarray
        Median residual ``(dx, dy)`` (px per frame) of the ring's features; 0
        where there is no consistent estimate.
    known : (M,) ndarray of bool
        Where ``shift`` is an estimate.
    """
    m = len(candidates)
    shift, known = np.zeros((m, 2)), np.zeros(m, bool)
    if m == 0 or len(motion.points) < params.min_features:
        return shift, known
    px, py = motion.points[:, 0], motion.points[:, 1]
    b = candidates.boxes
    # Chebyshev distance of every feature (columns) to every box (rows); 0 inside.
    dx = np.maximum(np.maximum(b[:, :1] - px, px - b[:, 2:3]), 0.0)
    dy = np.maximum(np.maximum(b[:, 1:2] - py, py - b[:, 3:4]), 0.0)
    distance = np.maximum(dx, dy)
    ring = (distance > params.gap_px) & (distance <= params.radius_px)
    for i in np.flatnonzero(ring.sum(axis=1) >= params.min_features):
        r = motion.residual[ring[i]]
        d = np.median(r, axis=0)
        spread = np.median(np.linalg.norm(r - d, axis=1))
        if spread <= params.max_spread_px:
            shift[i], known[i] = d, True
    return shift, known


def explained_by_parallax(
    candidates: Candidates,
    motion: BackgroundMotion,
    cmo_now: np.ndarray,
    warped: np.ndarray,
    tolerance_px: int,
    params: ParallaxParams,
    grays: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Which candidates the local background motion explains (bool per candidate).

    Parameters
    ----------
    candidates : Candidates
        The frame's candidates, with the threshold that made them.
    motion : BackgroundMotion
        The registration's tracked features and residuals.
    cmo_now : (H, W) ndarray of uint8
        CMO response of the current frame.
    warped : (H, W) ndarray of float32
        The previous CMO response warped by the homography (not dilated).
    tolerance_px : int
        The candidate stage's dilation radius, applied to the shifted response too.
    params : ParallaxParams
    grays : (warped previous, current) gray frames, optional
        For the KLT probes (`probe_residuals`); without them only the
        registration's features vote.
    """
    m = len(candidates)
    parallax = np.zeros(m, bool)
    if not params.parallax_test or m == 0:
        return parallax
    shift, known = local_residuals(candidates, motion, params)
    if grays is not None and params.probes > 0:
        # The probes are the nearest evidence (the ring just outside the box):
        # where they give an estimate it replaces the registration features', which
        # come from a wider ring that may reach another depth.
        points, residual = probe_residuals(candidates, grays[0], grays[1], params)
        near = replace(params, radius_px=params.probe_px + 1.0)
        probed = BackgroundMotion(motion.homography, points, residual, motion.n_inliers)
        probe_shift, probe_known = local_residuals(candidates, probed, near)
        shift = np.where(probe_known[:, None], probe_shift, shift)
        known = known | probe_known
    height, width = cmo_now.shape
    pad = tolerance_px + 1
    size = 2 * tolerance_px + 1
    kernel = np.ones((size, size), np.uint8)
    for i in np.flatnonzero(known & (np.linalg.norm(shift, axis=1) >= params.min_shift_px)):
        x0, y0, x1, y1 = candidates.boxes[i].astype(int)
        # The window grown by the dilation radius, so the dilation is exact in the box.
        wx0, wy0 = max(x0 - pad, 0), max(y0 - pad, 0)
        wx1, wy1 = min(x1 + pad, width), min(y1 + pad, height)
        now = cmo_now[wy0:wy1, wx0:wx1].astype(np.float32)
        # previous(x - d): the residue moved on with its background by d.
        centre = (0.5 * (wx0 + wx1 - 1) - shift[i, 0], 0.5 * (wy0 + wy1 - 1) - shift[i, 1])
        moved = cv2.getRectSubPix(warped, (wx1 - wx0, wy1 - wy0), centre)
        before_ref = cv2.dilate(warped[wy0:wy1, wx0:wx1], kernel)
        after_ref = cv2.dilate(moved, kernel)
        box = (slice(y0 - wy0, y1 - wy0), slice(x0 - wx0, x1 - wx0))
        before = np.count_nonzero((now - before_ref)[box] > candidates.threshold)
        if before == 0:
            continue
        after = np.count_nonzero((now - after_ref)[box] > candidates.threshold)
        parallax[i] = after <= params.explained_fraction * before
    return parallax
