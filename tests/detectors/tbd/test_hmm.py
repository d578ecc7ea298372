import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from detectors.tbd.bank import HmmFilterBank, forget
from detectors.tbd.hmm import hmm_predict, hmm_step, hmm_update, prediction_kernel
from detectors.tbd.transitions import filter_bank_patches, sector_patch, velocity_filters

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


def _plain_prediction(prob: np.ndarray, kernel: np.ndarray, jump: float) -> np.ndarray:
    """The prediction written straight from its formula, ``(1 - jump) A prob +
    jump / N`` as one filter2D on the unscaled map: what `hmm_predict` computed
    before it avoided subnormal arithmetic, and must still equal bit for bit."""
    return cv2.filter2D(
        prob,
        cv2.CV_32F,
        kernel * np.float32(1.0 - jump),
        delta=jump / prob.size,
        borderType=cv2.BORDER_CONSTANT,
    )


def _plain_update(predicted: np.ndarray, likelihood: np.ndarray) -> tuple[np.ndarray, float]:
    """The update straight from its formula in float32, ``b p / sum(b p)``: what
    `hmm_update` computed before it avoided subnormal outputs."""
    unnormalised = cv2.multiply(predicted, likelihood)
    total = float(np.sum(unnormalised, dtype=np.float64))
    unnormalised *= np.float32(1.0 / total)
    return unnormalised, float(np.log(total))


def _subnormal_posterior(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """A posterior as a high-SNR likelihood leaves it: a few pixels near a target
    hold the mass; the background spans 1e-45 to 1e-25, a third of it subnormal."""
    background = 10.0 ** rng.uniform(-45.0, -25.0, shape)
    prob = background.astype(np.float32)
    row, col = rng.integers(3, shape[0] - 3), rng.integers(3, shape[1] - 3)
    prob[row - 1 : row + 2, col - 1 : col + 2] = rng.uniform(0.05, 0.2, (3, 3))
    return prob


@pytest.mark.parametrize("jump", [1e-5, 6.953e-4, 1e-3, 0.09])
def test_prediction_of_a_subnormal_posterior_is_the_plain_filter2d_bit_for_bit(jump):
    rng = np.random.default_rng(15)
    kernels = [prediction_kernel(p) for p in filter_bank_patches(4, 2, 0.05, 1.2)]
    kernels.append(prediction_kernel(STAY_OR_RIGHT))
    for _ in range(5):
        prob = _subnormal_posterior(rng, (48, 64))
        tiny = np.finfo(np.float32).tiny
        assert np.mean((prob > 0) & (prob < tiny)) > 0.25  # the case under test
        for kernel in kernels:
            expected = _plain_prediction(prob, kernel, jump)
            got = hmm_predict(prob, kernel, jump)
            assert got.dtype == np.float32
            np.testing.assert_array_equal(got.view(np.uint32), expected.view(np.uint32))


@pytest.mark.parametrize(("snr", "subnormal"), [(2.0, False), (3.659, True), (4.0, True)])
def test_a_bright_target_detected_with_subnormal_posteriors_is_the_plain_computation(
    snr, subnormal, monkeypatch
):
    """The whole detector: detections and state maps of `hmm_predict` against the
    plain filter2D, on a bright target; from the SNR of a tune's slow trial (3.659)
    on, the background of the posteriors goes subnormal (at the default 2.0 not)."""
    from detectors.tbd import CmoHmmDetector
    from detectors.tbd import bank as bank_module
    from tests.detectors.tbd.scenes import dim_target, tbd_params

    sequence, _ = dim_target(n_frames=30, contrast=60.0, size=3.0, velocity=(0.7, 0.3))
    params = tbd_params(
        CmoHmmDetector,
        {"measurement.snr": snr, "decision.threshold": 5.0, "decision.warmup": 3},
    )

    def run(step):
        monkeypatch.setattr(bank_module, "hmm_step", step)
        detector = CmoHmmDetector(params)
        detector.reset(sequence.camera)
        detections, maps = [], []
        for frame in sequence.frames():
            detections.append(detector.process(frame))
            maps.append(np.stack(detector.bank.maps))
        return detections, maps

    def plain_step(prob, likelihood, kernel, jump, shift=(0, 0)):
        if kernel.size > 1 and np.all(kernel == kernel.flat[0]):
            predicted = hmm_predict(prob, kernel, jump, shift)  # the box filter path
        else:
            assert shift == (0, 0)
            predicted = _plain_prediction(prob, kernel, jump)
        return _plain_update(predicted, likelihood)

    expected, expected_maps = run(plain_step)
    got, got_maps = run(hmm_step)
    tiny = np.finfo(np.float32).tiny
    assert any(((m > 0) & (m < tiny)).any() for m in expected_maps) == subnormal
    assert sum(map(len, expected)) > 0
    assert got == expected
    for a, b in zip(got_maps, expected_maps, strict=True):
        np.testing.assert_array_equal(a.view(np.uint32), b.view(np.uint32))


@pytest.mark.parametrize("scale", [1e-20, 1e-30, 1e-36])
def test_update_into_subnormals_is_the_plain_float32_update_bit_for_bit(scale):
    rng = np.random.default_rng(16)
    predicted = (10.0 ** rng.uniform(-9.0, -1.0, (48, 64))).astype(np.float32)
    likelihood = (10.0 ** rng.uniform(-30.0, 0.0, (48, 64))).astype(np.float32)
    likelihood[20, 30] = np.float32(1.0 / scale)  # one bright pixel: a large total
    expected, expected_log = _plain_update(predicted, likelihood)
    got, got_log = hmm_update(predicted, likelihood)
    tiny = np.finfo(np.float32).tiny
    assert ((expected > 0) & (expected < tiny)).mean() > 0.1  # the case under test
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got.view(np.uint32), expected.view(np.uint32))
    assert got_log == expected_log
