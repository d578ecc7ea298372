"""Synthetic airborne scenes with exact truth for the pf-saa tests.

A sky (smooth vertical gradient) above a horizontal horizon and a textured ground
below it; the camera pans (sky, horizon and ground shift by ``pan`` px per frame),
and a small dark target flies across at its own image velocity. Optionally a
textured cloud above the horizon that does *not* move with the ground (an
independently moving object), or soft cloud puffs in the sky that move with the
camera plus a small parallax of their own (they lie off the registered plane).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from datasets.memory import InMemorySequence
from datasets.model import Camera


@dataclass(frozen=True)
class Scene:
    width: int = 320
    height: int = 240
    n_frames: int = 20
    horizon_row: float = 100.0
    pan: tuple[float, float] = (3.0, 0.0)  # image motion of the ground, px/frame
    target_start: tuple[float, float] = (80.0, 60.0)
    target_velocity: tuple[float, float] = (4.0, 1.0)  # px/frame, image coordinates
    target_size: tuple[float, float] = (10.0, 6.0)
    target_level: float = 40.0
    target_until: int | None = None  # last frame with the target (None: all)
    cloud: bool = False
    cloud_velocity: tuple[float, float] = (-6.0, 0.0)
    puffs: bool = False
    puff_parallax: tuple[float, float] = (2.0, 0.5)  # px/frame on top of the pan
    noise_sigma: float = 1.5
    seed: int = 0


def _ground_texture(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    tex = rng.normal(110.0, 55.0, (h, w)).astype(np.float32)
    tex = cv2.GaussianBlur(tex, (0, 0), 2.5)
    return cv2.normalize(tex, None, 40, 200, cv2.NORM_MINMAX)


def _paste(img: np.ndarray, alpha: np.ndarray, tex: np.ndarray, ox: int, oy: int) -> np.ndarray:
    h, w = alpha.shape
    y0, x0 = max(oy, 0), max(ox, 0)
    y1, x1 = min(oy + h, img.shape[0]), min(ox + w, img.shape[1])
    if y1 <= y0 or x1 <= x0:
        return img
    a = alpha[y0 - oy : y1 - oy, x0 - ox : x1 - ox]
    t = tex[y0 - oy : y1 - oy, x0 - ox : x1 - ox]
    out = img.copy()
    out[y0:y1, x0:x1] = img[y0:y1, x0:x1] * (1 - a) + t * a
    return out


def _deck(shape: tuple[int, int], pad: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Texture and alpha of a broken cloud deck: gray, textured cells in rows 10-70
    of the first frame. A generator of its own, so that the other scenes' frames
    (their noise) do not depend on whether a scene has puffs."""
    rng = np.random.default_rng([seed, 1])
    texture = 150.0 + 0.5 * (_ground_texture(*shape, rng) - 120.0)
    cells = cv2.GaussianBlur(rng.normal(0.0, 1.0, shape).astype(np.float32), (0, 0), 10.0)
    rows = np.arange(shape[0])[:, None] - pad
    band = ((rows >= 10) & (rows < 70)).astype(np.float32)
    alpha = np.clip((cells / cells.std() + 0.3) * 1.5, 0.0, 1.0) * band
    return texture, cv2.GaussianBlur(alpha, (0, 0), 3.0)


def target_box(scene: Scene, k: int) -> tuple[float, float, float, float]:
    cx = scene.target_start[0] + scene.target_velocity[0] * k
    cy = scene.target_start[1] + scene.target_velocity[1] * k
    w, h = scene.target_size
    return (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)


def render(scene: Scene) -> tuple[Camera, list[np.ndarray]]:
    """The frames (BGR uint8) of ``scene`` and its camera."""
    rng = np.random.default_rng(scene.seed)
    pad = 4 * int(max(abs(scene.pan[0]), abs(scene.pan[1])) * scene.n_frames + 8)
    big = _ground_texture(scene.height + 2 * pad, scene.width + 2 * pad, rng)
    rows = (np.arange(scene.height, dtype=np.float32) + 0.5)[:, None]
    cloud_alpha = np.zeros((32, 120), np.float32)
    cv2.ellipse(cloud_alpha, (60, 16), (56, 13), 0, 0, 360, 1.0, -1)
    cloud_alpha = cv2.GaussianBlur(cloud_alpha, (0, 0), 1.5)
    cloud_tex = 200.0 + 0.5 * (_ground_texture(32, 120, rng) - 120.0)
    if scene.puffs:
        deck_texture, deck_alpha = _deck(big.shape, pad, scene.seed)
    images = []
    for k in range(scene.n_frames):
        # The ground shifts by pan * k: destination q shows texture point q - pan k.
        m = np.array([[1.0, 0.0, pad - scene.pan[0] * k], [0.0, 1.0, pad - scene.pan[1] * k]])
        ground = cv2.warpAffine(
            big,
            m,
            (scene.width, scene.height),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REFLECT,
        )
        # Sky and horizon move with the ground: the camera pans.
        sky_rows = rows - scene.pan[1] * k
        sky = np.broadcast_to(215.0 - 40.0 * sky_rows / scene.height, ground.shape)
        img = np.where(sky_rows < scene.horizon_row, sky, ground).astype(np.float32)
        if scene.puffs:
            # A broken cloud deck (soft-edged, textured) across the sky, moving with
            # the camera plus a parallax of its own: it lies off the registered plane.
            dx = (scene.pan[0] + scene.puff_parallax[0]) * k
            dy = (scene.pan[1] + scene.puff_parallax[1]) * k
            m = np.array([[1.0, 0.0, pad - dx], [0.0, 1.0, pad - dy]])
            size = (scene.width, scene.height)
            flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
            deck = cv2.warpAffine(deck_texture, m, size, flags=flags, borderMode=cv2.BORDER_REFLECT)
            alpha = cv2.warpAffine(deck_alpha, m, size, flags=flags, borderMode=cv2.BORDER_REFLECT)
            img = img * (1 - alpha) + deck * alpha
        if scene.cloud:
            # A textured cloud (so that it offers corners) pasted at integer offsets:
            # it moves rigidly by cloud_velocity, not with the ground.
            ox = round(0.45 * scene.width + scene.cloud_velocity[0] * k)
            oy = round(0.1 * scene.height + scene.cloud_velocity[1] * k)
            img = _paste(img, cloud_alpha, cloud_tex, ox, oy)
        if scene.target_until is None or k <= scene.target_until:
            x0, y0, x1, y1 = target_box(scene, k)
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            ss = 4
            mask = np.zeros((scene.height * ss, scene.width * ss), np.uint8)
            centre = (round(cx * ss - 0.5), round(cy * ss - 0.5))
            axes = (round((x1 - x0) * ss / 2), round((y1 - y0) * ss / 2))
            cv2.ellipse(mask, centre, axes, 0, 0, 360, 255, -1)
            alpha = cv2.resize(mask, (scene.width, scene.height), interpolation=cv2.INTER_AREA)
            alpha = alpha.astype(np.float32) / 255.0
            img = img * (1 - alpha) + scene.target_level * alpha
        img = img + rng.normal(0.0, scene.noise_sigma, img.shape).astype(np.float32)
        gray = np.clip(img, 0, 255).astype(np.uint8)
        images.append(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
    camera = Camera.from_fov(scene.width, scene.height, 50.0, 15.0)
    return camera, images


def sequence(scene: Scene, name: str = "scene") -> InMemorySequence:
    camera, images = render(scene)
    return InMemorySequence(name, camera, images)
