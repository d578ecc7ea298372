import re

import cv2
import numpy as np
import pytest

from detectors.pfsaa.candidates import Candidates
from detectors.pfsaa.extent import (
    ExtentParams,
    grow_candidates,
    silhouette_box,
)


def _sky(shape=(120, 160), horizon=None):
    """A smooth sky (vertical gradient) with, optionally, a hazy ground of 110 below
    row ``horizon``, and sensor noise of 1 gray level."""
    rng = np.random.default_rng(0)
    rows = np.arange(shape[0], dtype=np.float32)[:, None]
    image = np.broadcast_to(200.0 - 0.3 * rows, shape).astype(np.float32)
    if horizon is not None:
        image[horizon:] = 110.0
    return image + rng.normal(0.0, 1.0, shape).astype(np.float32)


def _u8(image):
    return np.clip(image, 0, 255).astype(np.uint8)


def test_a_fragment_grows_into_the_whole_aircraft():
    image = _sky()
    image[50:54, 40:90] = 60.0  # a wing seen head-on
    image[46:62, 62:68] = 60.0  # the fuselage
    # The difference saw only the right wing tip.
    box = silhouette_box(_u8(image), np.array([84.0, 50.0, 90.0, 54.0]))
    np.testing.assert_array_equal(box, [40, 46, 90, 62])


def test_the_silhouette_is_found_across_a_horizon_in_the_window():
    # Rows are the background model: the sky above and the ground below the
    # horizon are both background, the aircraft straddling it is not.
    image = _sky(horizon=60)
    image[55:65, 70:100] = 40.0
    box = silhouette_box(_u8(image), np.array([70.0, 55.0, 76.0, 58.0]))
    np.testing.assert_array_equal(box, [70, 55, 100, 65])


def test_textured_background_or_no_foreground_keeps_the_difference_box():
    rng = np.random.default_rng(1)
    texture = cv2.GaussianBlur(rng.normal(128, 200, (120, 160)).astype(np.float32), (0, 0), 2)
    texture[50:56, 60:70] = 20.0
    assert silhouette_box(_u8(texture), np.array([60.0, 50.0, 64.0, 56.0])) is None
    # Only sky in the box: nothing to grow.
    assert silhouette_box(_u8(_sky()), np.array([60.0, 50.0, 64.0, 56.0])) is None


def test_a_structure_larger_than_every_window_is_not_an_object():
    image = _sky((200, 400))
    image[100:104, 20:380] = 60.0  # a bar far longer than the largest window
    assert silhouette_box(_u8(image), np.array([190.0, 100.0, 196.0, 104.0])) is None
    # With enough doublings it is found, and then limited by its area.
    found = silhouette_box(
        _u8(image), np.array([190.0, 100.0, 196.0, 104.0]), ExtentParams(max_doublings=6)
    )
    np.testing.assert_array_equal(found, [20, 100, 380, 104])
    small = ExtentParams(max_doublings=6, max_extent_fraction=0.01)
    assert silhouette_box(_u8(image), np.array([190.0, 100.0, 196.0, 104.0]), small) is None


def test_an_object_cut_by_the_image_edge_is_still_found():
    image = _sky()
    image[50:56, 0:20] = 60.0
    np.testing.assert_array_equal(
        silhouette_box(_u8(image), np.array([14.0, 50.0, 20.0, 56.0])), [0, 50, 20, 56]
    )


def test_fragments_of_one_object_merge_into_one_candidate_at_its_centre():
    image = _sky()
    image[50:54, 40:90] = 60.0
    image[46:62, 62:68] = 60.0
    candidates = Candidates(
        centres=np.array([[87.0, 52.0], [20.5, 100.5], [43.0, 52.0]]),
        boxes=np.array(
            [[84.0, 50.0, 90.0, 54.0], [20.0, 100.0, 21.0, 101.0], [40.0, 50.0, 46.0, 54.0]]
        ),
        strengths=np.array([0.5, 0.4, 0.3]),
    )
    grown = grow_candidates(_u8(image), candidates)
    assert len(grown) == 2
    # Strength order kept: the wing first, then the unrelated (sky-only) candidate.
    np.testing.assert_array_equal(grown.boxes[0], [40, 46, 90, 62])
    np.testing.assert_allclose(grown.centres[0], [65.0, 54.0])
    assert grown.strengths.tolist() == [0.5, 0.4]
    assert grown.grown.tolist() == [True, False]
    np.testing.assert_array_equal(grown.boxes[1], [20.0, 100.0, 21.0, 101.0])
    np.testing.assert_allclose(grown.centres[1], [20.5, 100.5])


def test_growing_can_be_turned_off_and_empty_input_passes():
    image = _u8(_sky())
    candidates = Candidates(
        np.array([[1.0, 1.0]]), np.array([[0.0, 0.0, 2.0, 2.0]]), np.array([0.1])
    )
    assert grow_candidates(image, candidates, ExtentParams(grow_extent=False)) is candidates
    assert len(grow_candidates(image, Candidates.empty())) == 0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("window_px", 1),
        ("window_scale", -1.0),
        ("max_doublings", -1),
        ("side_px", 0),
        ("max_spread", 0.0),
        ("extent_sigma", 0.0),
        ("min_contrast", 255.0),
        ("hysteresis", 0.0),
        ("max_extent_fraction", 0.0),
    ],
)
def test_params_are_checked(field, value):
    with pytest.raises(
        ValueError, match=rf"ExtentParams\.{field}: must be .*, got {re.escape(repr(value))}$"
    ):
        ExtentParams(**{field: value})
