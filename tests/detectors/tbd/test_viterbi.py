import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from detectors.tbd.bank import ViterbiFilterBank
from detectors.tbd.transitions import sector_patch, velocity_filters
from detectors.tbd.viterbi import (
    METHODS,
    grouped_masks,
    log_patch,
    max_product_predict,
    viterbi_step,
    viterbi_update,
)

STAY_OR_RIGHT = np.array([[0, 0, 0], [0, 0.5, 0.5], [0, 0, 0]], np.float32)


def _brute_force(log_delta, log_t):
    """max over d of log_t(d) + log_delta(x - d), pixel by pixel (the definition)."""
    height, width = log_delta.shape
    r = log_t.shape[0] // 2
    out = np.full(log_delta.shape, -np.inf, np.float32)
    for y in range(height):
        for x in range(width):
            for (iy, ix), value in np.ndenumerate(log_t):
                sy, sx = y - (iy - r), x - (ix - r)
                if 0 <= sy < height and 0 <= sx < width:
                    out[y, x] = max(out[y, x], log_delta[sy, sx] + value)
    return out


finite = st.floats(-20.0, 5.0, width=32, allow_subnormal=False)


def _exact32(values):
    # Hypothesis (>= 6.1xx) refuses array elements that change when cast to float32.
    return [float(np.float32(v)) for v in values]


@settings(max_examples=25, deadline=None)
@given(
    log_delta=arrays(np.float32, st.tuples(st.integers(1, 9), st.integers(1, 9)), elements=finite),
    patch=arrays(np.float32, (5, 5), elements=st.sampled_from(_exact32([0.0, 0.05, 0.2, 1.0]))),
)
def test_every_method_equals_the_definition_including_the_borders(log_delta, patch):
    patch[2, 2] = 1.0  # at least one possible move
    log_t = log_patch(patch / patch.sum())
    expected = _brute_force(log_delta, log_t)
    for method in METHODS:
        got = max_product_predict(log_delta, log_t, method)
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, expected, err_msg=method)


@settings(max_examples=25, deadline=None)
@given(
    log_delta=arrays(np.float32, st.tuples(st.integers(1, 9), st.integers(1, 9)), elements=finite),
    patch=arrays(np.float32, (3, 3), elements=st.sampled_from(_exact32([0.0, 0.05, 1.0]))),
    dx=st.integers(-6, 6),
    dy=st.integers(-6, 6),
)
def test_a_shift_before_the_patch_equals_the_definition_for_every_method(log_delta, patch, dx, dy):
    """``max_d (log T(d) + L(x - s - d))``: the brute force on the shifted map, with
    nothing entering from outside the image."""
    patch[1, 1] = 1.0
    log_t = log_patch(patch / patch.sum())
    height, width = log_delta.shape
    shifted = np.full((height, width), -np.inf, np.float32)
    for (y, x), _ in np.ndenumerate(shifted):
        if 0 <= y - dy < height and 0 <= x - dx < width:
            shifted[y, x] = log_delta[y - dy, x - dx]
    expected = _brute_force(shifted, log_t)
    for method in METHODS:
        got = max_product_predict(log_delta, log_t, method, shift=(dx, dy))
        np.testing.assert_array_equal(got, expected, err_msg=method)


def test_a_flat_velocity_patch_is_one_rectangular_dilation():
    ((shift, patch),) = velocity_filters(1, 6.0, 3)
    masks = grouped_masks(log_patch(patch, 1e-3))
    assert shift == (6, 0) and len(masks) == 1 and masks[0][0].all()


def test_grouped_masks_split_a_two_valued_patch_into_two_flat_dilations():
    log_t = log_patch(sector_patch(2, 0.0, math.pi / 4, 0.05))
    masks = grouped_masks(log_t)
    assert len(masks) == 2
    assert sum(int(m.sum()) for m, _ in masks) == 25


def test_hand_worked_two_frames_on_a_one_by_three_image():
    """Max-product on the same tiny case as the HMM test, worked by hand."""
    jump = 0.1
    log_t = log_patch(STAY_OR_RIGHT, jump)  # log(0.45) for stay and for right
    log_floor = math.log(jump / 3)
    # Frame 1 from L0 = 0: every pixel's best predecessor scores log 0.45 (pixel 0
    # only from itself), above the floor log(1/30). Adding log b = log[1, 2, 4]
    # gives log[0.45, 0.9, 1.8]; the max is log 1.8, so L1 = log[1/4, 1/2, 1].
    log_delta, c1 = viterbi_step(
        np.zeros((1, 3), np.float32), np.log(np.array([[1, 2, 4]], np.float32)), log_t, log_floor
    )
    assert math.isclose(c1, math.log(1.8), rel_tol=1e-6)
    assert np.allclose(np.exp(log_delta), [[0.25, 0.5, 1.0]], atol=1e-6)
    # Frame 2, b = 1: pixel 2's best is staying, 0.45 * 1; c2 = log 0.45 and L2 = L1
    # (pixel 1: max(0.45 * 1/2, 0.45 * 1/4); pixel 0: 0.45 * 1/4).
    log_delta, c2 = viterbi_step(log_delta, np.zeros((1, 3), np.float32), log_t, log_floor)
    assert math.isclose(c2, math.log(0.45), rel_tol=1e-6)
    assert np.allclose(np.exp(log_delta), [[0.25, 0.5, 1.0]], atol=1e-6)
    bank = ViterbiFilterBank((STAY_OR_RIGHT,), jump, 0.5, (1, 3))
    bank.step(np.log(np.array([[1, 2, 4]], np.float32)))
    statistic = bank.step(np.zeros((1, 3), np.float32))
    # l2 = 0.5 (0.5 log 1.8) + 0.5 log 0.45
    assert math.isclose(statistic[0], 0.25 * math.log(1.8) + 0.5 * math.log(0.45), rel_tol=1e-6)


def test_the_jump_floor_bounds_every_score_from_below():
    predicted = np.array([[-1000.0, 0.0]], np.float32)
    scores, best = viterbi_update(predicted, np.zeros((1, 2), np.float32), log_floor=-5.0)
    assert best == 0.0 and scores[0, 0] == -5.0


def test_the_summed_increments_are_the_best_path_score():
    """Over frames, sum(log 1/N_k) = log max over paths of prod T * b (DP-TBD)."""
    rng = np.random.default_rng(3)
    patch = np.array([[0, 0, 0], [0.3, 0.4, 0.3], [0, 0, 0]], np.float32)  # left/stay/right
    log_t = log_patch(patch)
    log_b = np.log(rng.uniform(0.5, 3.0, (4, 1, 5))).astype(np.float32)
    log_delta, total = np.zeros((1, 5), np.float32), 0.0
    for frame in log_b:
        log_delta, c = viterbi_step(log_delta, frame, log_t, log_floor=-1e9)
        total += c
    # Exhaustive search over all 5^4 paths on the 1x5 line.
    best = -np.inf
    for path in np.ndindex(5, 5, 5, 5):
        if all(abs(a - b) <= 1 for a, b in itertools.pairwise(path)):
            score = sum(float(log_b[k, 0, path[k]]) for k in range(4))
            score += sum(math.log(patch[1, 1 + b - a]) for a, b in itertools.pairwise(path))
            score += math.log(
                patch[1, 1]
            )  # the first step from the uniform L0 = 0: staying is best
            best = max(best, score)
    assert math.isclose(total, best, rel_tol=1e-5)


def test_bad_patch_and_method_are_refused():
    with pytest.raises(ValueError, match="odd side"):
        max_product_predict(np.zeros((3, 3), np.float32), np.zeros((4, 4), np.float32))
    with pytest.raises(ValueError, match="not one of grouped, shifts, scipy"):
        max_product_predict(np.zeros((3, 3), np.float32), np.zeros((3, 3), np.float32), "fft")
    with pytest.raises(ValueError, match="no finite entry"):
        max_product_predict(np.zeros((3, 3), np.float32), np.full((3, 3), -np.inf, np.float32))
