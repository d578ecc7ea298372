import numpy as np
import pytest

from datasets.memory import InMemorySequence
from datasets.model import Camera
from detectors.framediff import FrameDifferenceDetector, FrameDifferenceParams
from detectors.testing import run_detector


def _moving_square(n=4, step=6, size=12):
    cam = Camera.from_fov(96, 64, 50.0, 10.0)
    images = []
    for k in range(n):
        img = np.full((64, 96, 3), 120, np.uint8)
        x = 20 + step * k
        img[26 : 26 + size, x : x + size] = 230
        images.append(img)
    return InMemorySequence("square", cam, images)


def test_first_frame_has_no_detections_and_a_moving_square_is_one_blob():
    # merge_px = 4 closes the 6-px gap between the square's trailing and leading strips.
    detector = FrameDifferenceDetector(FrameDifferenceParams(blur_sigma=0.0, merge_px=4))
    out = run_detector(detector, _moving_square())
    assert out[0] == []
    for k in (1, 2, 3):
        (det,) = out[k]
        # The changed pixels span the square's old and new positions (x from
        # 20+6(k-1) to 20+6k+12), dilated by merge_px = 4 on every side.
        assert det.x0 == 20 + 6 * (k - 1) - 4
        assert det.x1 == 20 + 6 * k + 12 + 4
        assert (det.y0, det.y1) == (26 - 4, 26 + 12 + 4)
        assert det.score > 0


def test_still_scene_gives_nothing():
    cam = Camera.from_fov(64, 48, 50.0, 10.0)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    out = run_detector(FrameDifferenceDetector(), InMemorySequence("still", cam, [image] * 5))
    assert out == [[]] * 5


def test_max_detections_keeps_the_highest_scores():
    cam = Camera.from_fov(128, 64, 50.0, 10.0)
    a = np.full((64, 128, 3), 100, np.uint8)
    b = a.copy()
    for i, level in enumerate((140, 200, 250)):  # three blobs of rising contrast
        b[20:30, 10 + 40 * i : 20 + 40 * i] = level
    params = FrameDifferenceParams(blur_sigma=0.0, max_detections=2)
    out = run_detector(FrameDifferenceDetector(params), InMemorySequence("three", cam, [a, b]))
    assert [round(d.x0) for d in out[1]] == [88, 48]
    assert out[1][0].score > out[1][1].score


@pytest.mark.parametrize(
    ("field", "value", "rule"),
    [
        ("threshold", 300.0, "in [0, 255]"),
        ("blur_sigma", -1.0, ">= 0"),
        ("min_area", 0, "an integer >= 1"),
        ("max_detections", 0, "an integer >= 1"),
    ],
)
def test_bad_params_name_field_rule_and_value(field, value, rule):
    with pytest.raises(ValueError) as caught:
        FrameDifferenceParams(**{field: value})
    assert str(caught.value) == f"FrameDifferenceParams.{field}: must be {rule}, got {value!r}"
