"""The CMO stage."""

import cv2
import numpy as np
import pytest

from detectors.morphology import close_minus_open_lines
from detectors.ofdbscan.cmo import CMOParams, cmo_image


def test_cmo_of_a_bgr_frame_is_that_of_its_gray_image():
    rng = np.random.default_rng(0)
    bgr = rng.integers(0, 256, (40, 50, 3), dtype=np.uint8)
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    np.testing.assert_array_equal(cmo_image(bgr, CMOParams()), cmo_image(gray, CMOParams()))


def test_small_features_pass_and_large_regions_vanish():
    img = np.full((60, 60), 100, np.uint8)
    img[10, 10] = 200  # a small bright feature
    img[30:58, 30:58] = 30  # a large dark region (wider than the element)
    out = cmo_image(img, CMOParams(shape="rect", size=5))
    assert out[10, 10] == 100
    assert out[44, 44] == 0 and out[2, 50] == 0


def test_lines_is_the_qut_variant():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (30, 30), dtype=np.uint8)
    np.testing.assert_array_equal(
        cmo_image(img, CMOParams(shape="lines", size=5)), close_minus_open_lines(img, 5)
    )


def test_bad_input_is_refused():
    with pytest.raises(
        ValueError, match=r"CMOParams\.shape: must be one of 'rect', .*, got 'disk'$"
    ):
        CMOParams(shape="disk")
    with pytest.raises(ValueError, match=r"CMOParams\.size: must be an integer >= 2, got 1$"):
        CMOParams(size=1)
    with pytest.raises(ValueError, match="uint8 array"):
        cmo_image(np.zeros((10, 10), np.float32), CMOParams())
