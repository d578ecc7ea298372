"""Synthetic frames with exact truth for the track-before-detect tests."""

from __future__ import annotations

import cv2
import numpy as np

from datasets.memory import InMemorySequence
from datasets.model import Camera
from plumbing.params import make_params, nest


def coverage(lo: float, size: float, n: int) -> np.ndarray:
    """Fraction of each of ``n`` unit pixels covered by the interval [lo, lo + size]."""
    edges = np.arange(n, dtype=np.float64)
    return np.clip(np.minimum(edges + 1, lo + size) - np.maximum(edges, lo), 0.0, 1.0)


def dim_target(
    *,
    width: int = 160,
    height: int = 120,
    n_frames: int = 40,
    sigma: float = 4.0,
    contrast: float = 10.0,
    size: float = 2.0,
    start: tuple[float, float] = (50.0, 60.0),
    velocity: tuple[float, float] = (0.5, 0.0),
    level: float = 128.0,
    seed: int = 0,
    background: np.ndarray | None = None,
    pan: tuple[float, float] = (0.0, 0.0),
) -> tuple[InMemorySequence, np.ndarray]:
    """A ``size`` px square target of ``contrast`` gray levels in Gaussian noise.

    The target's top-left corner starts at ``start`` and moves by ``velocity``
    px/frame, rendered with its exact pixel coverage. ``background`` (float, H x W,
    larger than the frame by the whole pan) replaces the flat ``level``; ``pan``
    shifts the whole scene, background and target, by that many px/frame (a
    panning camera). Returns the sequence and the target centres ``(n, 2)``.
    """
    rng = np.random.default_rng(seed)
    images, centres = [], []
    for k in range(n_frames):
        x = start[0] + (velocity[0] + pan[0]) * k
        y = start[1] + (velocity[1] + pan[1]) * k
        if background is None:
            gray = np.full((height, width), level, np.float64)
        else:
            shift = np.array([[1.0, 0.0, pan[0] * k], [0.0, 1.0, pan[1] * k]])
            gray = cv2.warpAffine(
                background,
                shift,
                (width, height),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REFLECT,
            ).astype(np.float64)
        gray += contrast * np.outer(coverage(y, size, height), coverage(x, size, width))
        gray += rng.normal(0.0, sigma, gray.shape)
        image = np.clip(np.rint(gray), 0, 255).astype(np.uint8)
        images.append(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR))
        centres.append((x + size / 2, y + size / 2))
    camera = Camera.from_fov(width, height, 50.0, 15.0)
    return InMemorySequence("dim-target", camera, images), np.array(centres)


def tbd_params(cls: type, dotted: dict | None = None, **more: object) -> object:
    """The Params of ``cls`` (a tbd detector or Params class) with overrides by
    dotted name (``{"decision.threshold": 0.5}``), type-checked as a config's are."""
    params_cls = getattr(cls, "Params", cls)
    return make_params(params_cls, nest({**(dotted or {}), **more}), where=f"test {cls.__name__}")
