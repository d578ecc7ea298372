"""Frame-to-frame registration: the image motion of the background as a homography.

Shared by the detectors that compensate the ownship's motion before looking for
independently moving objects (the particle-filter sense-and-avoid detector and the
optional registration of the CMO track-before-detect filters).

Method (standard, e.g. OpenCV's video stabilisation samples): Shi-Tomasi corners
in the previous frame (``goodFeaturesToTrack``), tracked into the current frame by
pyramidal Lucas-Kanade (``calcOpticalFlowPyrLK``) with a forward-backward check,
and a homography fitted by RANSAC (``findHomography``). A homography is exact for a
rotating camera and for a plane (the sea, or distant terrain) seen by a translating
one; it is the usual model for airborne footage where the background is far.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plumbing.params import param, validate


@dataclass(frozen=True)
class RegistrationParams:
    """Parameters of `estimate_homography`.

    Attributes
    ----------
    max_corners : int
        Corners sought in the previous frame.
    quality_level : float
        Shi-Tomasi quality relative to the best corner (OpenCV's ``qualityLevel``).
    min_distance : float
        Minimum distance between corners, pixels.
    block_size : int
        Corner detector window, pixels.
    lk_window : int
        Lucas-Kanade window side, pixels.
    lk_levels : int
        Pyramid levels of Lucas-Kanade (0 = no pyramid).
    fb_max_error : float
        Largest forward-backward tracking error, pixels, of a kept track.
    ransac_threshold : float
        RANSAC reprojection threshold, pixels.
    min_inliers : int
        Fewer RANSAC inliers than this and no homography is returned.
    """

    max_corners: int = param(300, integer=True, ge=1)
    quality_level: float = param(0.01, gt=0, lt=1)
    min_distance: float = param(8.0, ge=0, finite=True)
    block_size: int = param(7, integer=True, ge=1)
    lk_window: int = param(21, integer=True, ge=3)
    lk_levels: int = param(3, integer=True, ge=0)
    fb_max_error: float = param(1.0, gt=0)
    ransac_threshold: float = param(1.5, gt=0, finite=True)
    min_inliers: int = param(12, integer=True, ge=4)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Registration:
    """Result of `estimate_homography`.

    Attributes
    ----------
    homography : (3, 3) ndarray or None
        Maps pixel coordinates of the previous frame to the current frame; None
        when too few features could be tracked.
    n_tracked : int
        Features tracked forward and back consistently.
    n_inliers : int
        RANSAC inliers among them.
    points, moved : (N, 2) ndarray of float32 or None
        The ``N = n_tracked`` consistently tracked features, in the previous and
        the current frame (px); None when none were tracked. A detector can read
        the local background motion from them, for example the residual
        ``moved - H(points)`` that the homography leaves off its plane (parallax).
    inliers : (N,) ndarray of bool or None
        RANSAC inlier mask of those features; None without a RANSAC fit.
    """

    homography: np.ndarray | None
    n_tracked: int
    n_inliers: int
    points: np.ndarray | None = None
    moved: np.ndarray | None = None
    inliers: np.ndarray | None = None


def estimate_homography(
    previous: np.ndarray,
    current: np.ndarray,
    params: RegistrationParams = RegistrationParams(),
    mask: np.ndarray | None = None,
) -> Registration:
    """Homography of the background from ``previous`` to ``current``.

    Parameters
    ----------
    previous, current : (H, W) ndarray of uint8
        Consecutive gray frames.
    params : RegistrationParams
        Feature, tracking and RANSAC parameters.
    mask : (H, W) ndarray of uint8, optional
        Non-zero where corners may be taken in ``previous`` (for example below
        the horizon, where the texture is).

    Returns
    -------
    Registration
    """
    corners = cv2.goodFeaturesToTrack(
        previous,
        params.max_corners,
        params.quality_level,
        params.min_distance,
        mask=mask,
        blockSize=params.block_size,
    )
    if corners is None or len(corners) < params.min_inliers:
        return Registration(None, 0 if corners is None else len(corners), 0)
    window = (params.lk_window, params.lk_window)
    forward, status_f, _ = cv2.calcOpticalFlowPyrLK(
        previous, current, corners, None, winSize=window, maxLevel=params.lk_levels
    )
    backward, status_b, _ = cv2.calcOpticalFlowPyrLK(
        current, previous, forward, None, winSize=window, maxLevel=params.lk_levels
    )
    fb_error = np.linalg.norm((backward - corners).reshape(-1, 2), axis=1)
    good = (status_f.ravel() == 1) & (status_b.ravel() == 1) & (fb_error < params.fb_max_error)
    n_tracked = int(good.sum())
    points = corners[good].reshape(-1, 2)
    moved = forward[good].reshape(-1, 2)
    if n_tracked < params.min_inliers:
        return Registration(None, n_tracked, 0, points, moved)
    homography, inliers = cv2.findHomography(points, moved, cv2.RANSAC, params.ransac_threshold)
    n_inliers = 0 if inliers is None else int(inliers.sum())
    inlier_mask = None if inliers is None else inliers.ravel().astype(bool)
    if homography is None or n_inliers < params.min_inliers:
        return Registration(None, n_tracked, n_inliers, points, moved, inlier_mask)
    return Registration(homography, n_tracked, n_inliers, points, moved, inlier_mask)


def warp_previous(previous: np.ndarray, homography: np.ndarray) -> np.ndarray:
    """``previous`` resampled into the current frame's pixel grid.

    Pixels that have no source (outside the previous frame) take the value of the
    nearest border pixel, so that frame differences are small there rather than
    large.
    """
    height, width = previous.shape[:2]
    return cv2.warpPerspective(
        previous,
        homography,
        (width, height),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
