import math
from dataclasses import replace
from unittest import mock

import filterpy.monte_carlo.resampling as filterpy_resampling
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from detectors.pfsaa.particles import (
    FilterParams,
    ParticleSet,
    apply_homography,
    birth,
    effective_sample_size,
    gaussian_likelihood,
    inside,
    label_summary,
    predict,
    prune,
    resample,
    resample_if_needed,
    systematic_resample,
    update,
)

QUIET = FilterParams(acceleration_sigma=0.0, position_sigma=0.0, survival_probability=0.9)

weight_arrays = arrays(
    np.float64,
    st.integers(1, 60),
    elements=st.floats(0.0, 10.0, allow_nan=False, allow_infinity=False),
).filter(lambda w: w.sum() > 1e-6)


def particles(positions, velocities=None, weights=None, labels=None):
    positions = np.asarray(positions, float).reshape(-1, 2)
    n = len(positions)
    return ParticleSet(
        positions,
        np.zeros((n, 2)) if velocities is None else np.asarray(velocities, float).reshape(-1, 2),
        np.ones(n) if weights is None else np.asarray(weights, float),
        np.zeros(n, np.int64) if labels is None else np.asarray(labels, np.int64),
    )


# --- systematic resampling ----------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(weights=weight_arrays, n=st.integers(1, 200), seed=st.integers(0, 2**32 - 1))
def test_systematic_copies_are_floor_or_ceil_of_n_w(weights, n, seed):
    index = systematic_resample(weights, n, np.random.default_rng(seed))
    assert len(index) == n and np.all(np.diff(index) >= 0)
    copies = np.bincount(index, minlength=len(weights))
    expected = n * weights / weights.sum()
    assert np.all(copies >= np.floor(expected - 1e-9))
    assert np.all(copies <= np.ceil(expected + 1e-9))
    assert np.all(copies[weights == 0] == 0)


def test_systematic_resampling_is_unbiased():
    weights = np.array([0.05, 0.3, 0.0, 0.125, 0.5, 0.025])
    n, runs = 7, 4000
    total = np.zeros(len(weights))
    for seed in range(runs):
        total += np.bincount(
            systematic_resample(weights, n, np.random.default_rng(seed)), minlength=len(weights)
        )
    # Each count is floor or ceil of n w, so its standard deviation is at most 0.5 and
    # that of the mean over the runs at most 0.5 / sqrt(runs) = 0.008.
    np.testing.assert_allclose(total / runs, n * weights / weights.sum(), atol=0.04)


def test_systematic_resampling_known_answer():
    rng = np.random.default_rng(3)
    u = np.random.default_rng(3).random()  # the offset the call will draw
    weights = np.array([1.0, 2.0, 1.0])  # cumulative 0.25, 0.75, 1.0
    pointers = (u + np.arange(4)) / 4
    expected = [0 if p < 0.25 else 1 if p < 0.75 else 2 for p in pointers]
    np.testing.assert_array_equal(systematic_resample(weights, 4, rng), expected)


@settings(max_examples=100, deadline=None)
@given(counts=st.lists(st.integers(0, 16), min_size=1, max_size=40), seed=st.integers(0, 2**32 - 1))
def test_systematic_resampling_agrees_with_filterpy(counts, seed):
    # filterpy's systematic_resample is the reference (it is not used at run time:
    # it draws its offset from numpy's global state). Fed the offset our Generator
    # draws, it must pick the same particles. The weights are multiples of a power
    # of two, so that both cumulative sums are exact and end at exactly 1 (filterpy
    # would run off its array on a sum that rounds below 1).
    counts = np.array([*counts, 0], dtype=np.float64)
    if counts.sum() == 0:
        counts[0] = 1
    total = 2.0 ** math.ceil(math.log2(counts.sum()))
    counts[-1] += total - counts.sum()
    weights = counts / total
    offset = np.random.default_rng(seed).random()
    with mock.patch.object(filterpy_resampling, "random", lambda: offset):
        expected = filterpy_resampling.systematic_resample(weights)
    ours = systematic_resample(weights, len(weights), np.random.default_rng(seed))
    np.testing.assert_array_equal(ours, expected)


def test_systematic_resampling_does_not_touch_the_global_random_state():
    np.random.seed(123)  # noqa: NPY002 - the global state is what is under test
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    systematic_resample(np.ones(10), 10, np.random.default_rng(0))
    after = np.random.get_state()[1]  # noqa: NPY002
    np.testing.assert_array_equal(before, after)


@pytest.mark.parametrize(
    ("weights", "n", "message"),
    [
        ([0.0, 0.0], 2, "sum to 0"),
        ([1.0, -0.5], 2, "finite and >= 0"),
        ([1.0, np.nan], 2, "finite and >= 0"),
        ([1.0], -1, "n must be >= 0"),
    ],
)
def test_systematic_resampling_refuses_bad_weights(weights, n, message):
    with pytest.raises(ValueError, match=message):
        systematic_resample(np.array(weights), n, np.random.default_rng(0))


@settings(max_examples=100, deadline=None)
@given(weights=weight_arrays, seed=st.integers(0, 2**32 - 1))
def test_resampling_keeps_the_mean_weight(weights, seed):
    n = len(weights)
    before = particles(np.zeros((n, 2)), weights=weights)
    after = resample(before, n, np.random.default_rng(seed))
    assert len(after) == n
    assert after.weight.mean() == pytest.approx(weights.mean(), rel=1e-12)
    assert np.all(after.weight == after.weight[0])  # equal weights after resampling
    bigger = resample(before, 3 * n, np.random.default_rng(seed))
    assert bigger.total_weight == pytest.approx(weights.sum(), rel=1e-12)  # total kept


def test_resampling_copies_whole_particles():
    before = particles(
        [[1, 1], [2, 2], [3, 3]], [[10, 0], [20, 0], [30, 0]], [0, 1.0, 0], labels=[7, 8, 9]
    )
    after = resample(before, 5, np.random.default_rng(0))
    assert after.label.tolist() == [8] * 5
    np.testing.assert_array_equal(after.position, [[2, 2]] * 5)
    np.testing.assert_array_equal(after.velocity, [[20, 0]] * 5)
    assert after.weight.tolist() == [0.2] * 5


def test_effective_sample_size():
    assert effective_sample_size(np.ones(8)) == pytest.approx(8)
    assert effective_sample_size(np.full(8, 0.01)) == pytest.approx(8)  # scale-free
    assert effective_sample_size(np.array([0, 0, 3.0, 0])) == pytest.approx(1)
    assert effective_sample_size(np.array([1.0, 3.0])) == pytest.approx(16 / 10)
    assert effective_sample_size(np.zeros(0)) == 0.0


def test_resample_if_needed_returns_to_n_particles():
    params = FilterParams(n_particles=10, ess_fraction=0.5)
    rng = np.random.default_rng(0)
    even = particles(np.zeros((10, 2)), weights=np.full(10, 0.1))
    assert resample_if_needed(even, params, rng) is even  # ESS 10 >= 5, count right
    grown = particles(np.zeros((25, 2)), weights=np.full(25, 0.1))
    after = resample_if_needed(grown, params, rng)
    assert len(after) == 10 and after.total_weight == pytest.approx(2.5)
    skewed = particles(np.zeros((10, 2)), weights=np.r_[1.0, np.full(9, 1e-3)])  # ESS ~ 1
    assert len(resample_if_needed(skewed, params, rng)) == 10
    assert resample_if_needed(skewed, params, rng) is not skewed
    assert len(resample_if_needed(ParticleSet.empty(), params, rng)) == 0


# --- prediction -------------------------------------------------------------------------


def test_predict_without_noise_is_constant_velocity():
    before = particles([[10, 20], [30, 40]], [[1, -2], [0, 3]], [1.0, 0.5])
    after = predict(before, None, QUIET, np.random.default_rng(0))
    np.testing.assert_allclose(after.position, [[11, 18], [30, 43]])
    np.testing.assert_allclose(after.velocity, before.velocity)
    np.testing.assert_allclose(after.weight, [0.9, 0.45])  # times the survival probability


def test_predict_follows_the_camera_motion():
    before = particles([[10, 20]], [[2, 1]])
    shift = np.array([[1.0, 0, 5], [0, 1, -3], [0, 0, 1]])
    after = predict(before, shift, QUIET, np.random.default_rng(0))
    np.testing.assert_allclose(after.position, [[17, 18]])  # H(p) + v
    np.testing.assert_allclose(after.velocity, [[2, 1]])
    zoom = np.diag([2.0, 2.0, 1.0])  # a zoom about the origin doubles image velocities
    after = predict(before, zoom, QUIET, np.random.default_rng(0))
    np.testing.assert_allclose(after.position, [[24, 42]])
    np.testing.assert_allclose(after.velocity, [[4, 2]])


def test_predict_drops_particles_sent_to_infinity_and_noise_has_the_stated_spread():
    horizon = np.array([[1.0, 0, 0], [0, 1, 0], [0, -0.01, 1]])  # maps y = 100 to infinity
    before = particles([[5, 100], [5, 10]])
    assert len(predict(before, horizon, QUIET, np.random.default_rng(0))) == 1
    params = FilterParams(acceleration_sigma=2.0, position_sigma=1.0)
    many = particles(np.zeros((20000, 2)))
    after = predict(many, None, params, np.random.default_rng(0))
    # p' = a / 2 + e: variance 2^2 / 4 + 1 = 2; v' = a: variance 4.
    assert after.position.std(axis=0) == pytest.approx([math.sqrt(2)] * 2, rel=0.03)
    assert after.velocity.std(axis=0) == pytest.approx([2, 2], rel=0.03)


def test_apply_homography_and_inside():
    h = np.array([[2.0, 0, 1], [0, 1, 0], [0, 0, 2]])
    np.testing.assert_allclose(apply_homography(h, np.array([[3.0, 4.0]])), [[3.5, 2.0]])
    set_ = particles([[0, 0], [319.9, 239.9], [320, 10], [-0.1, 5], [10, 240]])
    assert inside(set_, 320, 240).position.tolist() == [[0, 0], [319.9, 239.9]]


# --- update ---------------------------------------------------------------------------


def test_update_matches_the_phd_formula_by_hand():
    params = FilterParams(detection_probability=0.8, clutter_rate=5.0, likelihood_sigma=4.0)
    before = particles([[100, 100], [103, 104]], weights=[0.5, 0.25])
    z = np.array([[100.0, 100.0]])
    result = update(before, z, params, image_area=10000.0)
    g = np.exp(-0.5 * np.array([0.0, 25.0]) / 16.0) / (2 * math.pi * 16.0)
    kappa = 5.0 / 10000.0
    c = 0.8 * (g * [0.5, 0.25]).sum()
    contributions = 0.8 * g * [0.5, 0.25] / (kappa + c)
    np.testing.assert_allclose(result.contributions[:, 0], contributions)
    np.testing.assert_allclose(result.existence, [c / (kappa + c)])
    np.testing.assert_allclose(result.particles.weight, 0.2 * np.array([0.5, 0.25]) + contributions)


def test_update_without_candidates_scales_by_the_miss_probability():
    before = particles([[1, 1], [2, 2]], weights=[1.0, 0.5])
    result = update(before, np.zeros((0, 2)), FilterParams(detection_probability=0.7), 1e4)
    np.testing.assert_allclose(result.particles.weight, [0.3, 0.15])
    assert result.contributions.shape == (2, 0) and result.existence.shape == (0,)
    empty = update(ParticleSet.empty(), np.array([[1.0, 1.0]]), FilterParams(), 1e4)
    np.testing.assert_array_equal(empty.existence, [0.0])


def test_objects_do_not_compete_for_weight():
    # A strong object far away does not lower a weak one's existence probability.
    params = FilterParams()
    weak = particles(np.full((50, 2), 200.0), weights=np.full(50, 0.002))
    strong = particles(np.full((500, 2), 20.0), weights=np.full(500, 0.002), labels=np.ones(500))
    z = np.array([[200.0, 200.0], [20.0, 20.0]])
    alone = update(weak, z[:1], params, 1e5).existence[0]
    both = update(
        ParticleSet(
            np.r_[weak.position, strong.position],
            np.r_[weak.velocity, strong.velocity],
            np.r_[weak.weight, strong.weight],
            np.r_[weak.label, strong.label],
        ),
        z,
        params,
        1e5,
    ).existence[0]
    assert both == pytest.approx(alone, rel=1e-9)


def test_gaussian_likelihood_integrates_to_one():
    grid = np.stack(np.meshgrid(np.arange(-30, 30.5, 0.5), np.arange(-30, 30.5, 0.5)), -1)
    g = gaussian_likelihood(grid.reshape(-1, 2), np.array([[0.0, 0.0]]), 4.0)
    assert g.sum() * 0.25 == pytest.approx(1.0, rel=1e-6)


# --- birth, labels, pruning ---------------------------------------------------------------


def test_birth_samples_around_each_candidate():
    params = FilterParams(birth_particles=4000, birth_position_sigma=2.0, birth_velocity_sigma=3.0)
    centres = np.array([[50.0, 60.0], [200.0, 10.0]])
    born = birth(centres, np.array([0.1, 0.05]), params, np.random.default_rng(0), first_label=7)
    assert len(born) == 8000
    assert sorted(set(born.label.tolist())) == [7, 8]
    for label, centre, mass in ((7, centres[0], 0.1), (8, centres[1], 0.05)):
        mine = born.label == label
        assert born.weight[mine].sum() == pytest.approx(mass)
        np.testing.assert_allclose(born.position[mine].mean(axis=0), centre, atol=0.1)
        assert born.position[mine].std(axis=0) == pytest.approx([2, 2], rel=0.05)
        np.testing.assert_allclose(born.velocity[mine].mean(axis=0), [0, 0], atol=0.15)
        assert born.velocity[mine].std(axis=0) == pytest.approx([3, 3], rel=0.05)
    with pytest.raises(ValueError, match="2 centres but 1 masses"):
        birth(centres, np.array([0.1]), params, np.random.default_rng(0), 0)
    with pytest.raises(ValueError, match="finite and >= 0"):
        birth(centres, np.array([0.1, -1]), params, np.random.default_rng(0), 0)


def test_label_summary_and_prune():
    set_ = particles(
        [[0, 0], [10, 0], [100, 100], [5, 5]],
        [[1, 0], [3, 0], [0, 0], [9, 9]],
        [1.0, 3.0, 0.0005, 0.0],
        labels=[4, 4, 2, 9],
    )
    summary = label_summary(set_)
    assert summary.labels.tolist() == [2, 4, 9]
    np.testing.assert_allclose(summary.mass, [0.0005, 4.0, 0.0])
    np.testing.assert_allclose(summary.position[1], [7.5, 0.0])  # weighted mean
    np.testing.assert_allclose(summary.velocity[1], [2.5, 0.0])
    np.testing.assert_allclose(summary.position[2], [5, 5])  # no mass: plain mean
    assert summary.index() == {2: 0, 4: 1, 9: 2}
    assert prune(set_, 1e-3).label.tolist() == [4, 4]


def test_filter_params_name_the_bad_field():
    with pytest.raises(
        ValueError, match=r"FilterParams\.detection_probability: must be in \(0, 1\), got 1\.0$"
    ):
        FilterParams(detection_probability=1.0)
    with pytest.raises(ValueError, match=r"FilterParams\.n_particles: must be .*, got 0$"):
        FilterParams(n_particles=0)
    assert replace(FilterParams(), n_particles=5).n_particles == 5
