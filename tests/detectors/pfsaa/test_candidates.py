import cv2
import numpy as np
import pytest

from detectors.pfsaa.candidates import (
    CandidateParams,
    covered_mask,
    extract_candidates,
    registered_difference,
    robust_threshold,
)

EXACT = CandidateParams(merge_px=0)


def test_robust_threshold_is_k_sigma_of_the_median_with_a_floor():
    diff = np.zeros((10, 10), np.uint8)
    diff[:6] = 3  # median 3 -> 4 * 1.4826 * 3
    assert robust_threshold(diff, CandidateParams()) == pytest.approx(4 * 1.4826 * 3)
    diff[:] = 1  # 4 * 1.4826 = 5.9 < floor 12
    assert robust_threshold(diff, CandidateParams()) == 12.0


def test_two_blobs_give_exact_centroids_boxes_and_strengths_strongest_first():
    diff = np.zeros((64, 96), np.uint8)
    diff[10:13, 20:23] = 100  # 3x3 block
    diff[40:42, 50:52] = 200  # 2x2 block, stronger
    diff[5, 80] = 255  # an isolated pixel: fewer than min_pixels
    found = extract_candidates(diff, EXACT)
    assert len(found) == 2
    np.testing.assert_allclose(found.centres, [[51.0, 41.0], [21.5, 11.5]])
    np.testing.assert_allclose(found.boxes, [[50, 40, 52, 42], [20, 10, 23, 13]])
    np.testing.assert_allclose(found.strengths, [200 / 255, 100 / 255])


def test_centroid_is_weighted_by_the_difference():
    diff = np.zeros((20, 20), np.uint8)
    diff[5, 5:8] = (50, 50, 200)  # pixel centres 5.5, 6.5, 7.5
    (centre,) = extract_candidates(diff, EXACT).centres
    assert centre[0] == pytest.approx((50 * 5.5 + 50 * 6.5 + 200 * 7.5) / 300)
    assert centre[1] == pytest.approx(5.5)


def test_dilation_merges_fragments_and_the_box_is_of_the_changed_pixels_only():
    diff = np.zeros((40, 60), np.uint8)
    diff[10:14, 10:12] = 90  # trailing edge
    diff[10:14, 18:20] = 90  # leading edge, 6 px further
    assert len(extract_candidates(diff, EXACT)) == 2
    (box,) = extract_candidates(diff, CandidateParams(merge_px=4)).boxes
    np.testing.assert_allclose(box, [10, 10, 20, 14])


def test_size_shape_and_count_limits():
    diff = np.zeros((100, 100), np.uint8)
    diff[50:51, 5:95] = 80  # a 90x1 line: far too elongated
    assert len(extract_candidates(diff, EXACT)) == 0
    diff[:] = 0
    diff[10:40, 10:40] = 80  # 900 px^2 = 9 % of the image
    assert len(extract_candidates(diff, EXACT)) == 0
    assert len(extract_candidates(diff, CandidateParams(merge_px=0, max_area_fraction=0.1))) == 1
    diff[:] = 0
    for i in range(6):
        diff[5 + 15 * i : 8 + 15 * i, 5:8] = 40 + 30 * i
    found = extract_candidates(diff, CandidateParams(merge_px=0, max_candidates=4))
    np.testing.assert_allclose(found.strengths, np.array([190, 160, 130, 100]) / 255)


def test_a_frame_that_changed_wholesale_gives_nothing():
    diff = np.zeros((50, 50), np.uint8)
    diff[:, :30] = 100  # 60 % of the frame changed: the registration failed
    diff[40:43, 40:43] = 200
    assert len(extract_candidates(diff, CandidateParams(max_changed_fraction=0.5))) == 0
    assert len(extract_candidates(np.zeros((50, 50), np.uint8), CandidateParams())) == 0


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="uint8 difference image"):
        extract_candidates(np.zeros((8, 8), np.float32))
    with pytest.raises(ValueError, match=r"CandidateParams\.merge_px: must be .*, got -1$"):
        CandidateParams(merge_px=-1)
    with pytest.raises(
        ValueError, match=r"CandidateParams\.cmo_length: must be 0 \(off\) or >= 3, got 2$"
    ):
        CandidateParams(cmo_length=2)


def test_covered_mask_of_a_shift():
    shift = np.array([[1.0, 0, 10], [0, 1, 0], [0, 0, 1]])  # previous x -> x + 10
    mask = covered_mask((30, 40), shift, inset_px=0)
    assert (mask[:, :10] == 0).all() and (mask[:, 10:] == 255).all()
    assert (covered_mask((30, 40), np.eye(3), 0) == 255).all()
    inset = covered_mask((30, 40), shift, inset_px=3)
    assert (inset[:, :13] == 0).all() and (inset[:, -3:] == 0).all()
    assert (inset[:3] == 0).all() and (inset[-3:] == 0).all()
    assert (inset[3:-3, 13:-3] == 255).all()


def test_registered_difference_cancels_the_background_and_keeps_the_mover():
    rng = np.random.default_rng(1)
    big = cv2.GaussianBlur(rng.normal(128, 50, (140, 180)).astype(np.float32), (0, 0), 2)
    big = np.clip(big, 0, 255).astype(np.uint8)
    previous = big[20:120, 20:160].copy()
    current = big[20:120, 17:157].copy()  # the background moved 3 px right
    current[40:46, 60:66] = 10  # an object appears
    shift = np.array([[1.0, 0, 3], [0, 1, 0], [0, 0, 1]])
    diff = registered_difference(previous, current, shift, border_px=2)
    assert diff[:, :5].max() == 0 and diff[:2].max() == 0  # uncovered strip and inset
    background = diff.copy()
    background[38:48, 58:68] = 0
    assert background.max() <= 1  # pure integer shift: exact up to rounding
    (centre,) = extract_candidates(diff, CandidateParams()).centres
    assert np.hypot(*(centre - (63.0, 43.0))) < 1.0


def disc_frame(
    centre: tuple[float, float],
    diameter: float,
    sky: float = 200.0,
    contrast: float = 60.0,
    shape: tuple[int, int] = (64, 64),
) -> np.ndarray:
    """A dark anti-aliased disc on a uniform sky (8x supersampled, box-filtered),
    blurred like the detector's frames (`CandidateParams.blur_sigma` 1)."""
    ss = 8
    ys, xs = np.mgrid[0 : shape[0] * ss, 0 : shape[1] * ss]
    inside = np.hypot((xs + 0.5) / ss - centre[0], (ys + 0.5) / ss - centre[1]) < diameter / 2
    fine = np.where(inside, sky - contrast, sky).astype(np.float32)
    image = cv2.resize(fine, (shape[1], shape[0]), interpolation=cv2.INTER_AREA)
    return cv2.GaussianBlur(np.round(image).astype(np.uint8), (0, 0), 1.0)


def test_a_growing_head_on_target_leaves_no_candidate_a_crossing_one_does():
    """README, "Reproduction finding": a target on a constant bearing only grows.
    A 12-px disc of contrast 60 growing by 0.2 px (a head-on intruder 4 s from
    the closest approach at 15 fps: w / (ttc fps)) moves its rim by 0.1 px, so the
    registered difference is at most 60 x 0.1 = 6 gray levels, under the 12-level
    floor: no candidate. The same disc crossing by 1 px a frame differs by its
    full contrast at its leading and trailing rims: one candidate, centred
    between the two positions (the two crescents are mirror images)."""
    identity = np.eye(3)
    before = disc_frame((32.0, 32.0), 12.0)
    grown = disc_frame((32.0, 32.0), 12.2)
    diff = registered_difference(before, grown, identity, border_px=3)
    assert diff.max() <= 60 * 0.1
    assert len(extract_candidates(diff, CandidateParams())) == 0
    moved = disc_frame((33.0, 32.0), 12.0)
    diff = registered_difference(before, moved, identity, border_px=3)
    assert diff.max() > CandidateParams().min_threshold
    (centre,) = extract_candidates(diff, CandidateParams()).centres
    np.testing.assert_allclose(centre, (32.5, 32.0), atol=0.25)
