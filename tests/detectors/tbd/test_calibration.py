import numpy as np
import pytest

from datasets.memory import InMemorySequence
from datasets.model import Camera
from detectors.tbd.calibration import (
    false_alarm_rate,
    false_alarm_threshold,
    noise_frames,
    sequence_traces,
    statistic_trace,
)
from detectors.tbd.detectors import CmoHmmDetector


def test_threshold_is_the_upper_quantile_after_the_burn_in():
    traces = [
        np.r_[np.full(5, 100.0), np.arange(50.0)],
        np.r_[np.full(5, 100.0), np.arange(50.0, 100.0)],
    ]
    # After the burn-in the pooled values are 0..99: 5 of them (95..99) exceed 94.
    assert false_alarm_threshold(traces, 0.05, burn_in=5) == 95.0
    assert false_alarm_rate(traces, 94.0, burn_in=5) == 0.05
    assert false_alarm_rate(traces, 99.0, burn_in=5) == 0.0


def test_too_few_frames_for_the_rate_are_refused():
    with pytest.raises(ValueError, match="needs at least 1000 frames after the burn-in, got 90"):
        false_alarm_threshold([np.zeros(100)], 1e-3, burn_in=10)
    with pytest.raises(ValueError, match="false_alarm_rate"):
        false_alarm_threshold([np.zeros(100)], 0.0, burn_in=0)
    with pytest.raises(ValueError, match="sigma"):
        next(noise_frames(8, 8, 1, -1.0))


def test_noise_frames_are_seeded_and_have_the_stated_noise():
    a = [f.image for f in noise_frames(64, 48, 3, 4.0, seed=1)]
    b = [f.image for f in noise_frames(64, 48, 3, 4.0, seed=1)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    gray = a[0][..., 0].astype(float)
    assert abs(gray.mean() - 128) < 0.5 and abs(gray.std() - 4.0) < 0.2


def test_statistic_trace_records_every_frame():
    camera = Camera.from_fov(64, 48, 50.0, 15.0)
    trace = statistic_trace(CmoHmmDetector(), camera, noise_frames(64, 48, 12, 4.0))
    assert trace.shape == (12,) and np.all(np.isfinite(trace))
    # From the uniform prior b (mean 1) gives log(1 / N_1) = 0, but for the little
    # probability the prediction moves out of the image: about 0 and negative.
    assert -0.01 < trace[0] < 0


def test_sequence_traces_runs_a_fresh_detector_on_each_sequence():
    camera = Camera.from_fov(64, 48, 50.0, 15.0)
    sequences = [
        InMemorySequence(f"n{i}", camera, [f.image for f in noise_frames(64, 48, 8, 4.0, seed=i)])
        for i in (1, 2)
    ]
    traces = sequence_traces(CmoHmmDetector, sequences)
    assert len(traces) == 2
    for trace, i in zip(traces, (1, 2)):
        expected = statistic_trace(CmoHmmDetector(), camera, noise_frames(64, 48, 8, 4.0, seed=i))
        assert np.array_equal(trace, expected)
