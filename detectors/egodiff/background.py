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
    previous: np.ndarray, current: np.ndarray, params: RegistrationParams
) -> BackgroundMotion:
    """Register ``previous`` onto ``current`` and measure each feature's residual.

    Parameters
    ----------
    previous, current : (H, W) ndarray of uint8
        Consecutive gray frames of one size.
    params : RegistrationParams
        Corner, tracking and RANSAC parameters of the shared registration.

    Returns
    -------
    BackgroundMotion
    """
    if previous.shape != current.shape or current.ndim != 2:
        raise ValueError(
            f"background_motion: expected two gray (H, W) frames of one shape, got "
            f"{previous.shape} and {current.shape}"
        )
    found = estimate_homography(previous, current, params)
    if found.points is None or found.moved is None:
        empty = np.zeros((0, 2))
        return BackgroundMotion(found.homography, empty, empty, found.n_inliers)
    moved = found.moved.astype(np.float64)
    if found.homography is None:
        return BackgroundMotion(None, moved, np.zeros_like(moved), found.n_inliers)
    predicted = cv2.perspectiveTransform(found.points.astype(np.float64)[None], found.homography)[0]
    return BackgroundMotion(found.homography, moved, moved - predicted, found.n_inliers)
