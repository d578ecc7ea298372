"""Motion blur along each pixel's true image motion during the exposure.

A pixel integrates the light of the scene point that moves across it while the
shutter is open. The exact image motion of every pixel is known (the same
geometry as `datasets.sim.motion`): for a static world point seen at distance
``d`` along the unit ray ``r`` of the camera at the frame's pose ``a``, its
position at the sub-exposure pose ``b`` is, in camera ``b`` coordinates,

    q = R_b^T R_a r + R_b^T (p_a - p_b) / d         (up to the scale d),

so one inverse-depth image (0 for the sky, at infinity) gives the displacement
of every pixel to any pose in closed form. The intruder moves on its own: its
pixels take the displacement of its reference point instead.

The blurred image is the mean of the frame resampled (``cv2.remap``) at the
positions the scene had at ``n`` sub-exposure instants evenly spread over the
exposure: ``I_blur(x) = mean_i I(x - d_i(x))``, a box filter of length
``speed x exposure`` along the motion (exact for a uniform translation; for
rotation and depth changes the error is second order in the displacement).
Hand-written: OpenCV and scikit-image offer only spatially uniform kernels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from datasets.sim.geometry import project


def camera_rays(k: np.ndarray, width: int, height: int) -> np.ndarray:
    """Unit ray of every pixel centre in camera coordinates: (3, H, W) float32."""
    k_inv = np.linalg.inv(k)
    xs, ys = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    pix = np.stack([xs, ys, np.ones_like(xs)])
    rays = np.tensordot(k_inv, pix, axes=1)
    rays /= np.linalg.norm(rays, axis=0, keepdims=True)
    return rays.astype(np.float32)


def displacement(
    rays: np.ndarray,
    inv_depth: np.ndarray,
    k: np.ndarray,
    r_a: np.ndarray,
    p_a: np.ndarray,
    r_b: np.ndarray,
    p_b: np.ndarray,
) -> np.ndarray:
    """Image displacement of every pixel's static scene point from pose a to b.

    Parameters
    ----------
    rays : (3, H, W) float32
        Unit camera rays (`camera_rays`).
    inv_depth : (H, W) float32
        1 / distance of each pixel's scene point at pose a, 1/m (0: sky).
    k : (3, 3) ndarray
        Camera intrinsics (corner-origin pixels).
    r_a, r_b : (3, 3) ndarray
        World-from-camera rotations of the two poses.
    p_a, p_b : (3,) ndarray
        Camera positions, m.

    Returns
    -------
    (2, H, W) float32
        ``(dx, dy)`` in pixels.
    """
    m = (r_b.T @ r_a).astype(np.float32)
    c = (r_b.T @ (np.asarray(p_a) - np.asarray(p_b))).astype(np.float32)
    q = [
        m[i, 0] * rays[0] + m[i, 1] * rays[1] + m[i, 2] * rays[2] + c[i] * inv_depth
        for i in range(3)
    ]
    z = np.maximum(q[2], np.float32(1e-6))
    # Pixel centre of the ray: x = fx rx / rz + cx; the displacement is the
    # difference of the two projections.
    x_a = rays[0] / rays[2]
    y_a = rays[1] / rays[2]
    dx = np.float32(k[0, 0]) * (q[0] / z - x_a)
    dy = np.float32(k[1, 1]) * (q[1] / z - y_a)
    return np.stack([dx, dy])


def displacement_rows(
    rays: np.ndarray, inv_depth: np.ndarray, k: np.ndarray, m: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """`displacement` with a pose b of its own for every image row (a rolling
    shutter): ``m[i] = R_b^T R_a`` and ``c[i] = R_b^T (p_a - p_b)`` of row ``i``.

    Parameters
    ----------
    rays : (3, H, W) float32
    inv_depth : (H, W) float32
    k : (3, 3) ndarray
    m : (H, 3, 3) ndarray
    c : (H, 3) ndarray

    Returns
    -------
    (2, H, W) float32
    """
    mm = m.astype(np.float32)[..., None]  # (H, 3, 3, 1): broadcasts along the row
    cc = c.astype(np.float32)[..., None]
    q = [
        mm[:, i, 0] * rays[0] + mm[:, i, 1] * rays[1] + mm[:, i, 2] * rays[2] + cc[:, i] * inv_depth
        for i in range(3)
    ]
    z = np.maximum(q[2], np.float32(1e-6))
    dx = np.float32(k[0, 0]) * (q[0] / z - rays[0] / rays[2])
    dy = np.float32(k[1, 1]) * (q[1] / z - rays[1] / rays[2])
    return np.stack([dx, dy])


def row_offsets(readout_s: float, rows: np.ndarray, height: int) -> np.ndarray:
    """Exposure instant of image ``rows`` relative to the frame time, seconds:
    ``((row + 0.5) / height - 0.5) readout_s`` (top row first, centred)."""
    return ((np.asarray(rows, float) + 0.5) / height - 0.5) * readout_s


def intruder_displacement(
    points: tuple[np.ndarray, np.ndarray],
    k: np.ndarray,
    poses: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> np.ndarray | None:
    """Image displacement (2,) of the intruder's reference point, ``points[0]``
    seen from pose a ``(r_wc, position)`` to ``points[1]`` from pose b; None
    when it is behind either camera."""
    (r_a, p_a), (r_b, p_b) = poses
    xy_a, za = project(points[0][None], r_a, p_a, k)
    xy_b, zb = project(points[1][None], r_b, p_b, k)
    if za[0] <= 0 or zb[0] <= 0:
        return None
    return (xy_b[0] - xy_a[0]).astype(np.float32)


def intruder_patch(flow: np.ndarray, box: tuple[float, float, float, float], d: np.ndarray) -> None:
    """Give the pixels around the intruder its displacement ``d`` (2,), in place.

    The patch is the intruder's box grown by the displacement: a gathering blur
    must reach the intruder from the background pixels it smears over.
    """
    grow = math.ceil(float(np.abs(d).max())) + 1
    h, w = flow.shape[1:]
    x0, y0 = max(int(box[0]) - grow, 0), max(int(box[1]) - grow, 0)
    x1, y1 = min(math.ceil(box[2]) + grow, w), min(math.ceil(box[3]) + grow, h)
    if x1 > x0 and y1 > y0:
        flow[0, y0:y1, x0:x1] = d[0]
        flow[1, y0:y1, x0:x1] = d[1]


def motion_blur(image: np.ndarray, flows: Sequence[np.ndarray]) -> np.ndarray:
    """Mean of ``image`` resampled at each sub-exposure displacement.

    Parameters
    ----------
    image : (H, W, C) uint8 or float32
    flows : sequence of (2, H, W) float32
        Displacement of each pixel's scene point at each sub-exposure instant,
        pixels (the instants evenly spread over the exposure).

    Returns
    -------
    (H, W, C) same dtype as ``image``
    """
    if not flows:
        return image
    h, w = image.shape[:2]
    xs = np.arange(w, dtype=np.float32)[None, :]
    ys = np.arange(h, dtype=np.float32)[:, None]
    acc = np.zeros(image.shape, np.float32)
    for d in flows:
        sample = cv2.remap(
            image, xs - d[0], ys - d[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
        )
        acc += sample
    acc *= np.float32(1.0 / len(flows))
    if image.dtype == np.uint8:
        return cv2.convertScaleAbs(acc)
    return acc


def sample_offsets(exposure_s: float, n: int) -> np.ndarray:
    """``n`` instants evenly spread over a centred exposure (midpoints of ``n``
    equal slices), seconds relative to the frame time."""
    return ((np.arange(n) + 0.5) / n - 0.5) * exposure_s
