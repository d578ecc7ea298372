import numpy as np
import pytest
import skimage.morphology
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from detectors.morphology import (
    close_minus_open,
    close_minus_open_lines,
    normalise_unit,
    structuring_element,
)


def test_small_features_of_both_polarities_pass_and_flat_regions_vanish():
    img = np.full((20, 20), 100, np.uint8)
    img[5, 5] = 180  # bright 1-px target
    img[12:14, 12:14] = 40  # dark 2x2 target
    out = close_minus_open(img, structuring_element("rect", 5))
    assert out[5, 5] == 80
    assert (out[12:14, 12:14] == 60).all()
    out[5, 5] = 0
    out[12:14, 12:14] = 0
    assert out.max() == 0


def test_features_larger_than_the_element_are_removed():
    img = np.full((30, 30), 100, np.uint8)
    img[5:15, 5:15] = 200  # 10x10 block, element 5x5
    out = close_minus_open(img, structuring_element("rect", 5))
    assert out[10, 10] == 0


def test_line_cmo_suppresses_a_long_edge_that_square_cmo_keeps():
    img = np.full((40, 60), 60, np.uint8)
    img[20, :] = 200  # a 1-px bright horizon line
    img[8, 30] = 200  # a 1-px target in the sky
    square = close_minus_open(img, structuring_element("rect", 5))
    lines = close_minus_open_lines(img, length=5)
    assert square[20, 10:50].min() == 140  # square CMO keeps the line
    assert lines[20, 10:50].max() == 0  # the horizontal element fits inside it
    assert lines[8, 30] == 140  # the compact target passes both elements


def test_normalise_unit_is_a_fixed_scale():
    out = normalise_unit(np.array([[0, 51, 255]], np.uint8))
    assert out.dtype == np.float32
    np.testing.assert_allclose(out, [[0.0, 0.2, 1.0]], rtol=1e-6)


def test_bad_element_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="'disk' is not one of rect, ellipse, cross"):
        structuring_element("disk", 3)
    with pytest.raises(ValueError, match=">= 1 px"):
        structuring_element("rect", (0, 3))


# scikit-image's grayscale morphology is the independent reference: the OpenCV
# filters airprox uses (several times faster on uint8 frames) must agree with it
# exactly, for every element shape and odd size, border pixels included ("nearest"
# is OpenCV's BORDER_REPLICATE).
@settings(max_examples=60, deadline=None)
@given(
    image=arrays(np.uint8, st.tuples(st.integers(1, 24), st.integers(1, 24))),
    shape=st.sampled_from(["rect", "ellipse", "cross"]),
    width=st.sampled_from([1, 3, 5, 7]),
    height=st.sampled_from([1, 3, 5, 7]),
)
def test_cmo_equals_scikit_image_closing_minus_opening(image, shape, width, height):
    kernel = structuring_element(shape, (width, height))
    closed = skimage.morphology.closing(image, kernel, mode="nearest")
    opened = skimage.morphology.opening(image, kernel, mode="nearest")
    np.testing.assert_array_equal(close_minus_open(image, kernel), closed - opened)


@settings(max_examples=40, deadline=None)
@given(image=arrays(np.uint8, st.tuples(st.integers(1, 24), st.integers(1, 24))))
def test_line_cmo_equals_the_minimum_of_scikit_image_line_cmos(image):
    def cmo(footprint):
        closed = skimage.morphology.closing(image, footprint, mode="nearest")
        return closed - skimage.morphology.opening(image, footprint, mode="nearest")

    expected = np.minimum(cmo(np.ones((1, 5), np.uint8)), cmo(np.ones((5, 1), np.uint8)))
    np.testing.assert_array_equal(close_minus_open_lines(image, length=5), expected)
