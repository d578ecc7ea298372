"""CMO track-before-detect with the stationary-feature stage: a fixed bush on
textured ground no longer captures the filter; a target crossing the sky does."""

import cv2
import numpy as np
import pytest

from datasets.model import Camera, Frame
from detectors.tbd.detectors import CmoHmmDetector
from detectors.tbd.params import CmoHmmParams, TbdStationaryParams

SIZE = 160


def scene(n: int = 60) -> list[np.ndarray]:
    """Still camera: smooth sky over textured ground; a dark 4x4 px bush fixed on
    the ground at (100, 120) px (centre), a fainter 3x3 px target at row 41 moving
    1 px per frame to the right from x = 21 px (centre)."""
    rng = np.random.default_rng(3)
    noise = cv2.GaussianBlur(rng.uniform(0, 255, (SIZE, SIZE)).astype(np.float32), (0, 0), 1.5)
    ground = np.clip((noise - noise.mean()) / noise.std() * 12 + 110, 0, 255)
    out = []
    for k in range(n):
        image = np.full((SIZE, SIZE), 170.0)
        image[SIZE // 2 :] = ground[SIZE // 2 :]
        image[118:122, 98:102] = 30
        image[40:43, 20 + k : 23 + k] = 120
        image += rng.normal(0, 1.0, image.shape)
        gray = np.clip(image, 0, 255).astype(np.uint8)
        out.append(np.dstack([gray, gray, gray]))
    return out


def centres(params: CmoHmmParams) -> list[tuple[float, float]]:
    det = CmoHmmDetector(params)
    det.reset(Camera.from_fov(SIZE, SIZE, 60.0, 30.0))
    found = []
    for k, image in enumerate(scene()):
        boxes = det.process(Frame(k, k / 30.0, image))
        found.append(boxes[0].center if boxes else (np.nan, np.nan))
    return found


def test_without_the_stage_the_filter_locks_onto_the_fixed_bush():
    last = np.array(centres(CmoHmmParams(stationary=TbdStationaryParams(enabled=False)))[-15:])
    np.testing.assert_allclose(last, np.tile((100.0, 120.0), (15, 1)), atol=1.5)


def test_with_the_stage_the_filter_follows_the_moving_target():
    # The default: the stage is on.
    assert CmoHmmParams().stationary.enabled
    last = np.array(centres(CmoHmmParams())[-15:])
    truth_x = 21.5 + np.arange(45, 60)  # the target's centre in frames 45-59
    assert np.all(np.abs(last[:, 1] - 41.5) <= 2.0)
    # Reported within a few pixels of the truth (the filter lags by about a frame).
    assert np.all(np.abs(last[:, 0] - truth_x) <= 3.0)


def test_stationary_parameters_are_checked():
    with pytest.raises(
        ValueError, match=r"TbdStationaryParams\.enabled: must be true or false, got 1"
    ):
        TbdStationaryParams(enabled=1)
    with pytest.raises(
        ValueError,
        match=r"TbdStationaryParams\.candidates: must be an integer in \[1, 64\], got 0",
    ):
        TbdStationaryParams(candidates=0)
