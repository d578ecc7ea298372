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
