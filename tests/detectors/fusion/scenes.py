"""Synthetic frames with exact truth for the fusion detector's tests."""

from __future__ import annotations

from collections.abc import Callable

import cv2
import numpy as np

from datasets.memory import InMemorySequence
from datasets.model import Camera

#: Supersampling factor of the disk renderer (sub-pixel radius and position).
_SUPER = 8


def disk_sequence(
    centre: Callable[[float], tuple[float, float]],
    diameter: Callable[[float], float],
    *,
    width: int = 200,
    height: int = 150,
    n_frames: int = 45,
    fps: float = 15.0,
    level: float = 180.0,
    contrast: float = -100.0,
    sigma: float = 2.0,
    seed: int = 0,
) -> InMemorySequence:
    """A disk of ``contrast`` gray levels on a flat sky with Gaussian noise.

    ``centre(t)`` (px) and ``diameter(t)`` (px) give the disk at time ``t`` s
    (frame ``k`` at ``t = k / fps``); it is drawn at 8x resolution and
    area-averaged, so its size is exact to a fraction of a pixel.
    """
    rng = np.random.default_rng(seed)
    images = []
    for k in range(n_frames):
        t = k / fps
        cx, cy = centre(t)
        big = np.zeros((height * _SUPER, width * _SUPER), np.uint8)
        cv2.circle(
            big,
            (round(cx * _SUPER), round(cy * _SUPER)),
            round(diameter(t) / 2 * _SUPER),
            255,
            -1,
        )
        cover = cv2.resize(big, (width, height), interpolation=cv2.INTER_AREA) / 255.0
        gray = level + contrast * cover + rng.normal(0.0, sigma, (height, width))
        image = np.clip(np.rint(gray), 0, 255).astype(np.uint8)
        images.append(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
    return InMemorySequence("disk", Camera.from_fov(width, height, 50.0, fps), images)


def jittered_sequence(
    *,
    textured: bool,
    gyro: bool,
    width: int = 200,
    height: int = 150,
    n_frames: int = 40,
    fps: float = 15.0,
    jitter_rad: float = 0.025,
    texture_levels: float = 15.0,
    texture_blur_px: float = 3.0,
    seed: int = 0,
) -> tuple[InMemorySequence, list[tuple[float, float]]]:
    """A 10 px dark disk drifting 1 px/frame to the right, seen by a camera
    whose attitude jitters: each frame interval a random rotation about the
    camera's up and right axes (yaw and pitch) of ``jitter_rad`` RMS, rad
    (0.025 rad at fx = 214 px: a median jump of about 6 px, the quick
    profile's jitter at 4 px RMS).

    The image of frame ``k`` is the world image warped by the product of the
    rotation homographies (`detectors.ofownship.egomotion.rotation_homography`
    of each interval's rate), so the truth is exact: the disk's centre is
    that product applied to its world position. ``textured``: the world is
    noise smoothed by ``texture_blur_px`` with ``texture_levels`` gray levels
    RMS, about the simulator's sea and terrain (feature registration finds the
    homography; at 40 levels and 2 px the chained registration's residue is
    itself above the difference threshold); otherwise a
    flat sky (no corner: only the gyro can tell). ``gyro``: the frames carry
    the ownship's ``angular_rate``.

    Returns
    -------
    sequence, centres
        The sequence and the disk's centre in each frame, px.
    """
    from datasets.model import Ownship
    from detectors.ofownship.egomotion import rotation_homography

    rng = np.random.default_rng(seed)
    camera = Camera.from_fov(width, height, 50.0, fps)
    if textured:
        noise = cv2.GaussianBlur(rng.normal(0.0, 1.0, (height, width)), (0, 0), texture_blur_px)
        world = 150.0 + texture_levels * noise / noise.std()
    else:
        world = np.full((height, width), 170.0)
    images, centres, ownship = [], [], []
    total = np.eye(3)
    for k in range(n_frames):
        rate = np.zeros(3)
        if k:
            # Body axes: y left (pitch), z up (yaw); the camera looks along x.
            rate[1:] = rng.normal(0.0, jitter_rad, 2) * fps
            total = rotation_homography(camera, rate, 1.0 / fps) @ total
        x, y = 60.0 + 1.0 * k, 75.0
        big = np.zeros((height * _SUPER, width * _SUPER), np.uint8)
        cv2.circle(big, (round(x * _SUPER), round(y * _SUPER)), 5 * _SUPER, 255, -1)
        cover = cv2.resize(big, (width, height), interpolation=cv2.INTER_AREA) / 255.0
        scene = world - 90.0 * cover
        seen = cv2.warpPerspective(
            scene.astype(np.float32), total, (width, height), borderMode=cv2.BORDER_REFLECT
        )
        gray = seen + rng.normal(0.0, 2.0, (height, width))
        image = np.clip(np.rint(gray), 0, 255).astype(np.uint8)
        images.append(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
        p = total @ np.array([x, y, 1.0])
        centres.append((float(p[0] / p[2]), float(p[1] / p[2])))
        ownship.append(
            Ownship(k / fps, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), tuple(rate))
        )
    name = f"jitter-{'textured' if textured else 'flat'}"
    sequence = InMemorySequence(name, camera, images, ownship=ownship if gyro else None)
    return sequence, centres
