"""Stage 3 of `egomotion-diff`: drop candidates that the local background explains.

A homography is exact only for a rotating camera or for one plane. Near terrain
(a ridge below the ownship, a mountain rising above the far slopes) moves faster
in the image than the plane the homography fitted, so its fine texture survives
the registered difference, frame after frame, at a consistent place: a persistent
candidate that a track confirmation alone would accept. Li et al. prune
candidates "based on their motion patterns compared with the background" (Ye, Li
et al. 2018, the same group's description of the IROS 2016 pipeline).

This test does that with the tracked features that the registration has already
measured (`detectors.egodiff.background`), at no extra image cost: the features
in a ring around a candidate (``gap_px`` to ``radius_px`` from its box, so the
candidate's own pixels never vote) give the *local* residual motion ``d``, the
median of their residuals ``moved - H(points)``. When at least ``min_features``
of them agree on a ``d`` of at least ``min_shift_px``, the background there is
off the homography's plane; the candidate is then re-tested with the warped
previous response shifted by ``d``. Parallax residue moves with its background
and disappears (at most ``explained_fraction`` of its pixels stay above the
threshold); an aircraft moves against its background and stays. In sky, with no
features around, nothing is tested and nothing is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from detectors.egodiff.background import BackgroundMotion
from detectors.egodiff.candidates import Candidates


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
    """

    parallax_test: bool = True
    gap_px: float = 3.0
    radius_px: float = 48.0
    min_features: int = 3
    min_shift_px: float = 0.5
    max_spread_px: float = 1.5
    explained_fraction: float = 0.3

    def __post_init__(self) -> None:
        checks = [
            ("gap_px", self.gap_px >= 0, ">= 0"),
            ("radius_px", self.radius_px > self.gap_px, "> gap_px"),
            ("min_features", self.min_features >= 1, ">= 1"),
            ("min_shift_px", self.min_shift_px >= 0, ">= 0"),
            ("max_spread_px", self.max_spread_px > 0, "> 0"),
            ("explained_fraction", 0 <= self.explained_fraction < 1, "in [0, 1)"),
        ]
        for name, ok, rule in checks:
            if not ok:
                raise ValueError(
                    f"ParallaxParams: field '{name}' must be {rule}, got {getattr(self, name)!r}"
                )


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
    """
    m = len(candidates)
    parallax = np.zeros(m, bool)
    if not params.parallax_test or m == 0:
        return parallax
    shift, known = local_residuals(candidates, motion, params)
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
