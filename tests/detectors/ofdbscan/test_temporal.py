"""The temporal average of the cell flow (the FOE's voters), on hand-worked values."""

import math

import numpy as np
import pytest

from detectors.ofdbscan.temporal import FlowAverage, smoothing_weight


def test_smoothing_weight_hand_worked_values():
    # 1 - exp(-1 / (tau * fps)): tau * fps = 1 frame -> 1 - 1/e.
    assert smoothing_weight(0.5, 2.0) == pytest.approx(1.0 - math.exp(-1.0), abs=1e-15)
    assert smoothing_weight(1.0, 15.0) == pytest.approx(0.0644930, abs=1e-7)
    assert smoothing_weight(0.0, 15.0) == 1.0  # no averaging


def test_a_frame_weighs_one_over_e_after_the_time_constant():
    a = smoothing_weight(2.0, 10.0)
    # After tau * fps = 20 frames a frame's weight in the average fell by 1/e.
    assert (1.0 - a) ** 20 == pytest.approx(math.exp(-1.0), rel=1e-12)


@pytest.mark.parametrize(
    ("time_constant_s", "fps", "field"),
    [
        (-0.1, 15.0, "time_constant_s"),
        (math.nan, 15.0, "time_constant_s"),
        (math.inf, 15.0, "time_constant_s"),
        (1.0, 0.0, "fps"),
        (1.0, -15.0, "fps"),
        (1.0, math.nan, "fps"),
    ],
)
def test_smoothing_weight_rejects_bad_arguments_by_name(time_constant_s, fps, field):
    with pytest.raises(ValueError, match=field):
        smoothing_weight(time_constant_s, fps)


def test_first_frames_are_a_running_mean_then_exponential():
    average = FlowAverage(weight=0.1)
    out = [average.update(np.array([[v, -v]])) for v in (3.0, 6.0, 9.0)]
    # Weights 1, 1/2, 1/3: the plain mean of the frames so far.
    np.testing.assert_allclose(np.vstack(out), [[3.0, -3.0], [4.5, -4.5], [6.0, -6.0]])
    # Frame 4 gets max(0.1, 1/4) = 0.25; frames 10 on get the weight 0.1.
    np.testing.assert_allclose(average.update(np.array([[10.0, -10.0]])), [[7.0, -7.0]])
    for _ in range(5):
        average.update(np.array([[7.0, -7.0]]))
    assert average.count == 9
    np.testing.assert_allclose(average.update(np.array([[17.0, -7.0]])), [[8.0, -7.0]])


def test_plain_exponential_average_hand_worked():
    average = FlowAverage(weight=0.5)
    for cells, expected in [
        ([[0.0, 0.0], [1.0, 1.0]], [[0.0, 0.0], [1.0, 1.0]]),
        ([[2.0, 0.0], [1.0, 3.0]], [[1.0, 0.0], [1.0, 2.0]]),  # weight 1/2
        ([[4.0, 0.0], [1.0, 2.0]], [[2.5, 0.0], [1.0, 2.0]]),  # weight 1/2
    ]:
        np.testing.assert_allclose(average.update(np.array(cells)), expected)


def test_a_constant_field_is_its_own_average_and_noise_shrinks():
    rng = np.random.default_rng(0)
    a = smoothing_weight(1.0, 15.0)
    average = FlowAverage(a)
    truth = np.tile([0.3, -0.2], (4000, 1))
    for _ in range(150):  # ten time constants: the start is forgotten
        out = average.update(truth + rng.normal(0.0, 0.5, truth.shape))
    # Stationary variance of an exponential average: a / (2 - a) of the input's.
    np.testing.assert_allclose(np.std(out - truth), 0.5 * np.sqrt(a / (2 - a)), rtol=0.05)
    np.testing.assert_allclose(out.mean(axis=0), [0.3, -0.2], atol=0.01)


def test_another_number_of_cells_restarts_the_average():
    average = FlowAverage(weight=0.25)
    average.update(np.zeros((4, 2)))
    average.update(np.ones((4, 2)))
    fresh = np.arange(6.0).reshape(3, 2)
    np.testing.assert_array_equal(average.update(fresh), fresh)  # the first frame again
    assert average.count == 1
    # ... and the running mean restarts too: weight 1/2 for the next frame.
    np.testing.assert_allclose(average.update(fresh + 0.5), fresh + 0.25)


def test_update_copies_in_and_out():
    average = FlowAverage(weight=0.5)
    cells = np.array([[1.0, 2.0]])
    out = average.update(cells)
    cells[0, 0] = 100.0
    out[0, 1] = -100.0
    np.testing.assert_array_equal(average.update(np.array([[1.0, 2.0]])), [[1.0, 2.0]])
    second = np.array([[3.0, 2.0]])
    average.update(second)
    np.testing.assert_array_equal(second, [[3.0, 2.0]])  # the input is not modified


@pytest.mark.parametrize("weight", [0.0, -0.5, 1.5, math.nan])
def test_bad_weight_is_a_clear_error(weight):
    with pytest.raises(ValueError, match=r"weight must be in \(0, 1\]"):
        FlowAverage(weight)


def test_cells_of_the_wrong_shape_are_a_clear_error():
    average = FlowAverage(0.5)
    with pytest.raises(ValueError, match=r"cells must be an \(n_cells, 2\) array"):
        average.update(np.zeros((4, 3)))


def test_reset_forgets_every_frame():
    average = FlowAverage(weight=0.5)
    average.update(np.ones((2, 2)))
    average.reset()
    assert average.mean is None and average.count == 0
    np.testing.assert_array_equal(average.update(np.full((2, 2), 3.0)), np.full((2, 2), 3.0))
