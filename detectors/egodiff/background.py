"""Stage 1 of `egomotion-diff`: the background's image motion between two frames.

Li et al. (IROS 2016) estimate the background motion from tracked feature points
and a perspective transform fitted by RANSAC; this stage is exactly that, through
the project's shared registration (`detectors.registration`: Shi-Tomasi corners,
pyramidal Lucas-Kanade with a forward-backward check, RANSAC homography). What it
adds is the *residual* of every tracked feature, ``moved - H(points)``: zero on the
homography's plane (the sea, far terrain, or any scene for a rotating camera), and
the parallax of everything off it (near terrain, clouds). The parallax test
(`detectors.egodiff.parallax`) reads the local background motion from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from detectors.registration import RegistrationParams, estimate_homography


@dataclass(frozen=True)
class BackgroundMotion:
    """The background's motion from the previous frame to the current one.

    Attributes
    ----------
    homography : (3, 3) ndarray or None
        Maps previous-frame pixels to current-frame pixels; None when the
        registration failed (too few features or inliers).
    points : (N, 2) ndarray of float64
        The consistently tracked features, at their position in the *current*
        frame (px); ``N = 0`` when none were tracked.
    residual : (N, 2) ndarray of float64
        ``points - H(previous position)`` (px per frame): the motion of each
        feature that the homography does not explain. Zero rows without a
        homography.
    n_inliers : int
        RANSAC inliers of the fit.
    """

    homography: np.ndarray | None
    points: np.ndarray
    residual: np.ndarray
    n_inliers: int


def background_motion(
    previous: np.ndarray, current: np.ndarray, params: RegistrationParams, scale: float = 1.0
) -> BackgroundMotion:
    """Register ``previous`` onto ``current`` and measure each feature's residual.

    Parameters
    ----------
    previous, current : (H, W) ndarray of uint8
        Consecutive gray frames of one size.
    params : RegistrationParams
        Corner, tracking and RANSAC parameters of the shared registration, in
        pixels of the scaled frames.
    scale : float
        The frames are registered at this scale (area-averaged), in (0, 1]; the
        homography, points and residuals are returned in full-frame pixels
        (``H = S^-1 H_s S`` with ``S = diag(scale, scale, 1)``). Corner detection
        and KLT cost in proportion to the pixels: at 0.5 a quarter.

    Returns
    -------
    BackgroundMotion
    """
    if previous.shape != current.shape or current.ndim != 2:
        raise ValueError(
            f"background_motion: expected two gray (H, W) frames of one shape, got "
            f"{previous.shape} and {current.shape}"
        )
    if not 0 < scale <= 1:
        raise ValueError(f"background_motion: scale must be in (0, 1], got {scale!r}")
    if scale != 1.0:
        size = (max(1, round(current.shape[1] * scale)), max(1, round(current.shape[0] * scale)))
        previous = cv2.resize(previous, size, interpolation=cv2.INTER_AREA)
        current = cv2.resize(current, size, interpolation=cv2.INTER_AREA)
    found = estimate_homography(previous, current, params)
    if found.points is None or found.moved is None:
        empty = np.zeros((0, 2))
        return BackgroundMotion(None, empty, empty, found.n_inliers)
    # Pixel centres under INTER_AREA: full-frame x + 0.5 = (scaled x + 0.5) / scale.
    offset = 0.5 / scale - 0.5
    to_full = np.array([[1 / scale, 0, offset], [0, 1 / scale, offset], [0, 0, 1.0]])
    points = cv2.perspectiveTransform(found.points.astype(np.float64)[None], to_full)[0]
    moved = cv2.perspectiveTransform(found.moved.astype(np.float64)[None], to_full)[0]
    if found.homography is None:
        return BackgroundMotion(None, moved, np.zeros_like(moved), found.n_inliers)
    homography = to_full @ found.homography @ np.linalg.inv(to_full)
    predicted = cv2.perspectiveTransform(points[None], homography)[0]
    return BackgroundMotion(homography, moved, moved - predicted, found.n_inliers)
