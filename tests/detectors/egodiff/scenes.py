"""Synthetic scenes with exact truth for the egomotion-diff tests.

A textured background (blurred noise, like terrain) seen by a camera whose image
motion from one frame to the next is one known homography ``step``: frame ``k``
is the texture warped by ``step^k``. A small dark square target is drawn on top
at a known image position per frame (it moves against the background, or stays
still in the image while the background pans).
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
    n_frames: int = 12
    step: tuple[tuple[float, ...], ...] = (
        (1.004, -0.006, 2.5),
        (0.006, 1.004, -1.0),
        (1e-6, 0.0, 1.0),
    )
    target: bool = True
    target_start: tuple[float, float] = (120.0, 90.0)  # centre, px
    target_velocity: tuple[float, float] = (-2.0, 2.0)  # px per frame, image coordinates
    target_size: int = 5
    target_level: float = 10.0
    seed: int = 0


def texture(h: int, w: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.normal(128.0, 60.0, (h, w)).astype(np.float32), (0, 0), 3.0)
    return cv2.normalize(tex, None, 60, 200, cv2.NORM_MINMAX)


def target_centre(scene: Scene, k: int) -> tuple[float, float]:
    return (
        scene.target_start[0] + scene.target_velocity[0] * k,
        scene.target_start[1] + scene.target_velocity[1] * k,
    )


def images(scene: Scene) -> list[np.ndarray]:
    """The scene's BGR frames."""
    pad = 80
    big = texture(scene.height + 2 * pad, scene.width + 2 * pad, scene.seed)
    shift = np.array([[1.0, 0, -pad], [0, 1.0, -pad], [0, 0, 1.0]])
    step = np.array(scene.step)
    out = []
    m = shift
    for k in range(scene.n_frames):
        frame = cv2.warpPerspective(
            big,
            m,
            (scene.width, scene.height),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REFLECT,
        )
        if scene.target:
            cx, cy = target_centre(scene, k)
            half = scene.target_size / 2
            x0, y0 = round(cx - half), round(cy - half)
            frame[y0 : y0 + scene.target_size, x0 : x0 + scene.target_size] = scene.target_level
        gray = np.clip(np.rint(frame), 0, 255).astype(np.uint8)
        out.append(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
        m = step @ m
    return out


def sequence(scene: Scene) -> InMemorySequence:
    camera = Camera.from_fov(scene.width, scene.height, 50.0, 15.0)
    return InMemorySequence("egodiff-scene", camera, images(scene))


@dataclass(frozen=True)
class TwoDepthScene:
    """Far terrain (strong texture, rows above ``row``) panning ``pan`` px per frame
    and near terrain below it (low-contrast texture with a few dark rocks) panning
    ``pan + parallax``: the homography fits the far plane, and the rocks are
    parallax residue that returns every frame. Optionally a dark target flying
    against the near terrain."""

    width: int = 320
    height: int = 240
    n_frames: int = 12
    row: int = 150
    pan: float = 2.0
    parallax: float = 2.5
    rocks: int = 6
    target: bool = False
    target_start: tuple[float, float] = (200.0, 200.0)
    target_velocity: tuple[float, float] = (-3.0, -1.0)
    seed: int = 5


def two_depth_sequence(scene: TwoDepthScene) -> InMemorySequence:
    w, h = scene.width, scene.height
    far = texture(h + 200, w + 200, scene.seed)
    near = 130 + 0.25 * (texture(h, w + 400, scene.seed + 1) - 130)
    rng = np.random.default_rng(scene.seed)
    xs = rng.integers(130, 360, scene.rocks)
    ys = rng.integers(scene.row + 10, h - 15, scene.rocks)
    for x, y in zip(xs, ys):
        near[y : y + 3, x : x + 3] = 30
    out = []
    for k in range(scene.n_frames):
        shift_far = np.array([[1.0, 0, -100 + scene.pan * k], [0, 1.0, -100]])
        frame = cv2.warpAffine(far, shift_far, (w, h), borderMode=cv2.BORDER_REFLECT)
        shift_near = np.array([[1.0, 0, -100 + (scene.pan + scene.parallax) * k], [0, 1.0, 0]])
        frame[scene.row :] = cv2.warpAffine(
            near, shift_near, (w, h), borderMode=cv2.BORDER_REFLECT
        )[scene.row :]
        if scene.target:
            cx = scene.target_start[0] + scene.target_velocity[0] * k
            cy = scene.target_start[1] + scene.target_velocity[1] * k
            frame[round(cy) - 2 : round(cy) + 3, round(cx) - 2 : round(cx) + 3] = 10
        gray = np.clip(np.rint(frame), 0, 255).astype(np.uint8)
        out.append(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
    camera = Camera.from_fov(w, h, 50.0, 15.0)
    return InMemorySequence("egodiff-two-depth", camera, out)


def aircraft_sequence(n_frames: int = 14, speed: int = 3) -> tuple[InMemorySequence, list[tuple]]:
    """A near aircraft on a noisy sky above a still, blocky ground.

    Fuselage 70 x 24 px (thicker than the 11 px CMO element, so the CMO does not
    respond inside it), wings 8 x 90 px and tail 6 x 50 px (thin: the CMO keeps
    them), gray level 120 on a sky of 180 (noise 2 levels); it moves ``speed``
    px per frame to the right. The ground (rows 160-239, 8 px blocks of random
    levels) has strong corners, so the registration fits the still ground and
    not the aircraft. Returns the sequence and the aircraft's box
    ``(x0, y0, x1, y1)`` (pixel edges) per frame.
    """
    rng = np.random.default_rng(0)
    blocks = np.random.default_rng(1).uniform(40.0, 220.0, (10, 40))
    ground = cv2.resize(blocks, (320, 80), interpolation=cv2.INTER_NEAREST)
    frames, boxes = [], []
    for k in range(n_frames):
        image = 180.0 + rng.normal(0.0, 2.0, (240, 320))
        image[160:] = ground
        x = 100 + speed * k
        image[48:72, x : x + 70] = 120.0  # fuselage
        image[15:105, x + 30 : x + 38] = 120.0  # wings
        image[35:85, x + 2 : x + 8] = 120.0  # tail
        gray = np.clip(np.rint(image), 0, 255).astype(np.uint8)
        frames.append(cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))
        boxes.append((float(x), 15.0, float(x + 70), 105.0))
    return InMemorySequence("aircraft", Camera.from_fov(320, 240, 50.0, 15.0), frames), boxes
