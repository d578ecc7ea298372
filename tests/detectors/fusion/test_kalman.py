"""The track filter's growth rate and time to contact on measurements with known truth."""

import math

import numpy as np
import pytest

from detectors.fusion import kalman
from detectors.fusion.kalman import DW, KalmanParams

FPS = 15.0


def _run(sizes, params=None, xs=None):
    params = KalmanParams() if params is None else params
    xs = np.zeros_like(sizes) if xs is None else xs
    kf = kalman.new_filter(float(xs[0]), 0.0, float(sizes[0]), params)
    for x, s in zip(xs[1:], sizes[1:]):
        kalman.predict(kf, 1.0 / FPS, params)
        kalman.update(kf, float(x), 0.0, float(s), params)
    return kf


@pytest.mark.parametrize(("update", "exact_rel"), [("inverse", 1e-3), ("size", 2e-3)])
@pytest.mark.parametrize(("contact_s", "span_px"), [(6.0, 24.0), (10.0, 60.0), (15.0, 30.0)])
def test_collision_course_growth_rate_and_time_to_contact(contact_s, span_px, update, exact_rel):
    # A collision course at constant closing speed: s = f b / (v (T - t)) =
    # span / (T - t) px, so at t the growth rate is ds/dt = span / (T - t)^2 and
    # the time to contact T - t. Observed until 2 s before contact, sizes
    # measured with 4 % (at least 0.3 px) noise.
    rng = np.random.default_rng(3)
    t = np.arange(0.0, contact_s - 2.0 + 1e-9, 1.0 / FPS)
    truth = span_px / (contact_s - t)
    measured = truth + rng.normal(0.0, np.maximum(0.3, 0.04 * truth))
    params = KalmanParams(size_update=update)
    exact, noisy = _run(truth, params), _run(measured, params)
    # The inverse size falls linearly on this course: the model is exact (the
    # "size" update only through its linearisation at the prediction).
    assert kalman.growth_rate(exact) == pytest.approx(span_px / 4.0, rel=exact_rel)
    assert kalman.time_to_contact(exact) == pytest.approx(2.0, rel=exact_rel)
    assert kalman.growth_rate(noisy) == pytest.approx(span_px / 4.0, rel=0.15)
    assert kalman.time_to_contact(noisy) == pytest.approx(2.0, rel=0.15)
    assert kalman.looming(noisy) == pytest.approx(0.5, rel=0.15)
    assert kalman.size(noisy) == pytest.approx(truth[-1], rel=0.1)
    # Sure of the growth at 2 sigma.
    assert kalman.significant_looming(noisy, 2.0) > 0.25


def test_constant_size_scores_no_looming():
    rng = np.random.default_rng(5)
    sizes = 12.0 + rng.normal(0, 1.0, 60)
    xs = 3.0 * np.arange(60) + rng.normal(0, 1.0, 60)  # moving, not growing
    kf = _run(sizes, xs=xs)
    assert kalman.significant_looming(kf, 2.0) == 0.0
    assert abs(kalman.looming(kf)) < 0.05


def test_transition_moves_each_pair():
    f = kalman.transition(0.5)
    x = f @ np.array([1.0, 2.0, 4.0, -2.0, 10.0, 2.0])
    np.testing.assert_allclose(x, [3.0, 1.0, 4.0, -2.0, 11.0, 2.0])


def test_inverse_size_noise_scales_with_it():
    p = KalmanParams(inverse_size_acceleration=0.1)
    q = kalman.process_noise(1.0, p, inverse_size=0.5)
    assert q[DW, DW] == pytest.approx(0.05**2)  # var = (0.1 * 0.5)^2, dt = 1
    r = kalman.measurement_noise(20.0, p)
    assert r[2, 2] == pytest.approx((1.6 / 400.0) ** 2)  # 8 % of 20 px over s^2


def test_a_size_that_is_not_positive_is_refused():
    kf = kalman.new_filter(0.0, 0.0, 5.0, KalmanParams())
    with pytest.raises(ValueError, match="size"):
        kalman.update(kf, 0.0, 0.0, 0.0, KalmanParams())


@pytest.mark.parametrize("name", ["position_sigma", "acceleration", "initial_looming_sigma"])
def test_bad_noise_names_the_field(name):
    with pytest.raises(ValueError, match=name):
        KalmanParams(**{name: -1.0})


def test_time_to_contact_of_a_shrinking_target_is_infinite():
    t = np.arange(0, 2.0, 1.0 / FPS)
    kf = _run(20.0 - 3.0 * t)
    assert math.isinf(kalman.time_to_contact(kf))
    assert kalman.significant_looming(kf, 2.0) == 0.0


def _moving_filter():
    kf = kalman.new_filter(100.0, 80.0, 10.0, KalmanParams())
    kf.x[kalman.VX], kf.x[kalman.VY] = 30.0, -12.0
    kf.P[0, 2] = kf.P[2, 0] = 0.5  # a position-velocity correlation to carry
    return kf


def test_warp_by_a_translation_moves_the_position_only():
    # A camera jitter of (7, -5) px: every point moves by it, velocities do not
    # change, and nor does any covariance (the Jacobian is the identity).
    kf = _moving_filter()
    before_x, before_p = kf.x.copy(), kf.P.copy()
    kalman.warp(kf, np.array([[1.0, 0.0, 7.0], [0.0, 1.0, -5.0], [0.0, 0.0, 1.0]]))
    np.testing.assert_allclose(kf.x[:2], np.add(before_x[:2], [7.0, -5.0]))
    np.testing.assert_allclose(kf.x[2:], before_x[2:])
    np.testing.assert_allclose(kf.P, before_p)


def test_warp_by_a_rotation_turns_the_velocity_and_the_covariance():
    # A roll of 90 degrees about the point (100, 80) itself: the position stays,
    # the velocity (30, -12) turns to (12, 30), the x and y variances swap.
    c, s = 0.0, 1.0
    h = np.array([[c, -s, 100 + s * 80 - c * 100], [s, c, 80 - s * 100 - c * 80], [0, 0, 1.0]])
    kf = _moving_filter()
    kf.P[0, 0], kf.P[1, 1] = 4.0, 1.0
    size_state = kf.x[4:].copy()
    kalman.warp(kf, h)
    np.testing.assert_allclose(kf.x[:2], [100.0, 80.0], atol=1e-9)
    np.testing.assert_allclose(kf.x[2:4], [12.0, 30.0], atol=1e-9)
    np.testing.assert_allclose(np.diag(kf.P)[:2], [1.0, 4.0], atol=1e-9)
    np.testing.assert_allclose(kf.x[4:], size_state)


def test_warp_jacobian_of_a_perspective_homography_matches_finite_differences():
    h = np.array([[1.02, 0.03, 4.0], [-0.02, 0.99, -3.0], [2e-4, -1e-4, 1.0]])

    def point(x, y):
        p = h @ np.array([x, y, 1.0])
        return p[:2] / p[2]

    x, y, e = 150.0, 90.0, 1e-4
    numeric = np.column_stack(
        [
            (point(x + e, y) - point(x - e, y)) / (2 * e),
            (point(x, y + e) - point(x, y - e)) / (2 * e),
        ]
    )
    np.testing.assert_allclose(kalman.homography_jacobian(h, x, y), numeric, rtol=1e-6)
    kf = kalman.new_filter(x, y, 10.0, KalmanParams())
    kalman.warp(kf, h)
    np.testing.assert_allclose(kf.x[:2], point(x, y))


def test_warp_refuses_a_homography_that_is_not_finite():
    kf = _moving_filter()
    with pytest.raises(ValueError, match=r"finite \(3, 3\)"):
        kalman.warp(kf, np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match="to infinity"):
        kalman.warp(kf, np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0.0]]))


def test_size_innovation_of_a_new_filter_by_hand():
    # A new filter at 8 px has P_ww = R_ww(8 px) = (1 px / 8^2)^2; a measurement
    # of 16 px has the noise max(1, 0.08 * 16) = 1.28 px.
    # "size": innovation 16 - 8 = 8 px, h = -1 / w^2 = -64, so
    # 8^2 / (64^2 (1/64)^2 + 1.28^2) = 64 / 2.6384 = 24.26.
    params = KalmanParams(size_update="size")
    kf = kalman.new_filter(0.0, 0.0, 8.0, params)
    assert kalman.size_innovation(kf, 8.0, params) == 0.0
    assert kalman.size_innovation(kf, 16.0, params) == pytest.approx(64 / 2.6384, rel=1e-12)
    # "inverse": innovation 1/16 - 1/8 = -1/16 in 1/px, R_ww = (1.28 / 16^2)^2,
    # so (1/16)^2 / ((1/64)^2 + (1.28/256)^2) = 14.5.
    params = KalmanParams(size_update="inverse")
    kf = kalman.new_filter(0.0, 0.0, 8.0, params)
    assert kalman.size_innovation(kf, 8.0, params) == 0.0
    expected = (1 / 16) ** 2 / ((1 / 64) ** 2 + (1.28 / 256) ** 2)
    assert kalman.size_innovation(kf, 16.0, params) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(14.5, abs=0.05)


def test_a_position_only_update_leaves_the_size_and_growth_alone():
    params = KalmanParams()
    kf = kalman.new_filter(10.0, 20.0, 8.0, params)
    kalman.predict(kf, 1.0 / FPS, params)
    before = kf.x[[kalman.W, DW]].copy()
    kalman.update(kf, 13.0, 20.0, 16.0, params, use_size=False)
    np.testing.assert_array_equal(kf.x[[kalman.W, DW]], before)
    assert 10.0 < kf.x[kalman.X] < 13.0  # the position did move towards the measurement


def test_restart_size_starts_a_new_size_not_growing():
    params = KalmanParams()
    sizes = 24.0 / (6.0 - np.arange(30) / FPS)  # growing
    kf = _run(sizes, params)
    assert kalman.looming(kf) > 0.1
    position = kf.x[:4].copy()
    kalman.restart_size(kf, 40.0, params)
    assert kalman.size(kf) == pytest.approx(40.0)
    assert kalman.looming(kf) == 0.0 and kalman.significant_looming(kf, 2.0) == 0.0
    np.testing.assert_array_equal(kf.x[:4], position)
    assert np.all(kf.P[:4, 4:] == 0.0)
    assert kf.P[DW, DW] == pytest.approx((params.initial_looming_sigma / 40.0) ** 2)


@pytest.mark.parametrize("value", [0.0, -0.1, 1.5])
def test_bad_size_gate_names_the_field(value):
    with pytest.raises(ValueError, match="size_gate_probability"):
        KalmanParams(size_gate_probability=value)


def test_a_filter_whose_size_ran_off_to_infinity_is_restarted_by_a_size_update():
    params = KalmanParams(size_update="size")
    kf = kalman.new_filter(0.0, 0.0, 8.0, params)
    kf.x[kalman.W] = -0.01  # beyond an infinite size
    assert kalman.size_innovation(kf, 8.0, params) == math.inf
    kalman.update(kf, 0.0, 0.0, 6.0, params)
    assert kalman.size(kf) == pytest.approx(6.0) and kalman.looming(kf) == 0.0


@pytest.mark.parametrize("value", ["sizes", ""])
def test_bad_size_update_names_the_choices(value):
    with pytest.raises(ValueError, match=r"size_update.*size.*inverse"):
        KalmanParams(size_update=value)
