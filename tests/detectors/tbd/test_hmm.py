import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from detectors.tbd.bank import HmmFilterBank, forget
from detectors.tbd.hmm import hmm_predict, hmm_step, hmm_update, prediction_kernel
from detectors.tbd.transitions import sector_patch, velocity_filters

# A 3x3 patch: stay with probability 0.5, move one pixel right with 0.5.
STAY_OR_RIGHT = np.array([[0, 0, 0], [0, 0.5, 0.5], [0, 0, 0]], np.float32)


def test_hand_worked_two_frames_on_a_one_by_three_image():
    """Every number below is worked by hand (see the comments)."""
    kernel = prediction_kernel(STAY_OR_RIGHT)
    jump = 0.1
    alpha = np.full((1, 3), 1 / 3, np.float32)
    # Frame 1. A alpha: pixel 0 keeps half its 1/3 = 1/6; pixels 1 and 2 keep 1/6
    # and receive 1/6 from the left = 1/3 (half of pixel 2's mass leaves the image).
    # Prediction 0.9 * [1/6, 1/3, 1/3] + 0.1 / 3 = [11/60, 1/3, 1/3].
    predicted = hmm_predict(alpha, kernel, jump)
    assert np.allclose(predicted, [[11 / 60, 1 / 3, 1 / 3]], atol=1e-7)
    # b = [1, 2, 4]: b p = [11/60, 2/3, 4/3], sum 131/60 = 1/N_1.
    alpha, log_inv_n = hmm_update(predicted, np.array([[1, 2, 4]], np.float32))
    assert math.isclose(log_inv_n, math.log(131 / 60), rel_tol=1e-6)
    assert np.allclose(alpha, [[11 / 131, 40 / 131, 80 / 131]], atol=1e-7)
    # Frame 2, b = 1: the sum is the predicted mass, 1 - 0.9 * 0.5 * 80/131 (what
    # leaves the image from pixel 2) = 95/131.
    alpha, log_inv_n2 = hmm_step(alpha, np.ones((1, 3), np.float32), kernel, jump)
    assert math.isclose(log_inv_n2, math.log(95 / 131), rel_tol=1e-6)
    # The test statistic with beta = 0.5: l1 = 0.5 log(131/60), l2 = 0.5 l1 + 0.5 log(95/131).
    l1 = forget(np.zeros(1), np.array([log_inv_n]), 0.5)
    l2 = forget(l1, np.array([log_inv_n2]), 0.5)
    assert math.isclose(l1[0], 0.5 * math.log(131 / 60), rel_tol=1e-6)
    assert math.isclose(l2[0], 0.25 * math.log(131 / 60) + 0.5 * math.log(95 / 131), rel_tol=1e-6)
    assert math.isclose(l2[0], 0.034553, abs_tol=1e-6)


def test_the_bank_reproduces_the_hand_worked_statistic():
    bank = HmmFilterBank((STAY_OR_RIGHT,), jump=0.1, forgetting=0.5, shape=(1, 3))
    bank.step(np.array([[1, 2, 4]], np.float32))
    statistic = bank.step(np.ones((1, 3), np.float32))
    assert math.isclose(
        statistic[0], 0.25 * math.log(131 / 60) + 0.5 * math.log(95 / 131), rel_tol=1e-6
    )


def test_prediction_moves_mass_in_the_patch_direction():
    prob = np.zeros((11, 11), np.float32)
    prob[5, 5] = 1.0
    right = hmm_predict(prob, prediction_kernel(sector_patch(2, 0.0, math.pi / 4, 0.0)), 0.0)
    assert right[:, :5].sum() == 0 and right[5, 7] > 0  # nothing moves left
    down = hmm_predict(prob, prediction_kernel(sector_patch(2, math.pi / 2, math.pi / 4, 0.0)), 0.0)
    assert down[:5, :].sum() == 0 and down[7, 5] > 0


def test_zero_likelihood_everywhere_resets_to_uniform():
    posterior, log_inv_n = hmm_update(
        np.full((2, 2), 0.25, np.float32), np.zeros((2, 2), np.float32)
    )
    assert log_inv_n == float("-inf")
    assert np.allclose(posterior, 0.25)


@settings(max_examples=40, deadline=None)
@given(
    prob=arrays(
        np.float32, (6, 7), elements=st.floats(0.0625, 1.0, width=32, allow_subnormal=False)
    ),
    b=arrays(np.float32, (6, 7), elements=st.floats(0.0625, 50.0, width=32, allow_subnormal=False)),
    jump=st.floats(1e-4, 0.5),
)
def test_posterior_is_a_distribution_and_the_norm_is_the_predictive_likelihood(prob, b, jump):
    prob = prob / prob.sum(dtype=np.float64)
    prob = prob.astype(np.float32)
    kernel = prediction_kernel(sector_patch(2, 1.0, 0.8, 0.1))
    predicted = hmm_predict(prob, kernel, jump)
    # No mass is created; the jump term alone puts jump / N on every pixel.
    assert predicted.sum(dtype=np.float64) <= 1.0 + 1e-5
    assert predicted.min() >= jump / prob.size * (1 - 1e-5)
    posterior, log_inv_n = hmm_step(prob, b, kernel, jump)
    assert posterior.dtype == np.float32
    assert abs(posterior.sum(dtype=np.float64) - 1.0) < 1e-5 and posterior.min() >= 0
    expected = math.log(float(np.sum(predicted.astype(np.float64) * b)))
    assert math.isclose(log_inv_n, expected, rel_tol=1e-5, abs_tol=1e-6)


@settings(max_examples=30, deadline=None)
@given(
    prob=arrays(np.float32, (9, 11), elements=st.floats(0.0, 1.0, width=32, allow_subnormal=False)),
    dx=st.integers(-7, 7),
    dy=st.integers(-7, 7),
    radius=st.integers(0, 3),
)
def test_a_fast_filter_predicts_the_shift_then_the_flat_patch(prob, dx, dy, radius):
    """The separable path (shift, then a box sum) equals the definition: every pixel's
    mass moves by (dx, dy), then by a uniform offset within ``radius``; what leaves
    the image on either move is lost."""
    ((_, patch),) = velocity_filters(1, 1.0, radius)
    jump = 0.01
    got = hmm_predict(prob, prediction_kernel(patch), jump, (dx, dy))
    height, width = prob.shape
    expected = np.full(prob.shape, jump / prob.size)
    for (y, x), value in np.ndenumerate(prob):
        for oy in range(-radius, radius + 1):
            for ox in range(-radius, radius + 1):
                my, mx = y + dy, x + dx
                ty, tx = my + oy, mx + ox
                inside = 0 <= my < height and 0 <= mx < width
                if inside and 0 <= ty < height and 0 <= tx < width:
                    expected[ty, tx] += (1 - jump) * value / patch.size
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-7)


def test_a_shifted_sector_patch_equals_the_patch_applied_to_the_shifted_map():
    prob = np.zeros((15, 15), np.float32)
    prob[7, 7] = 1.0
    kernel = prediction_kernel(sector_patch(2, 0.0, math.pi / 4, 0.1))
    shifted = hmm_predict(prob, kernel, 0.0, (3, -2))
    np.testing.assert_array_equal(shifted, hmm_predict(np.roll(prob, (-2, 3), (0, 1)), kernel, 0.0))
