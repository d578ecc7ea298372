"""Operating points at a matched false-track rate: hand-worked cases."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from metrics.operating_point import (
    false_track_curve,
    operating_point,
    threshold_for_rate,
)


def test_known_scores():
    # 5 false tracks in 4 h; at most 0.5/h -> 2 tracks may stay: 0.9 and 0.8.
    peaks = np.array([0.2, 0.9, 0.4, 0.8, 0.6])
    threshold = threshold_for_rate(peaks, 4.0, 0.5)
    assert 0.6 < threshold < 0.6 + 1e-12
    point = operating_point("d", peaks, peaks, 4.0, 0.5)
    assert point.false_tracks == 2 and point.false_tracks_per_hour == 0.5
    assert point.note == ""


def test_ties_at_the_threshold_all_go():
    # Allowed 2, but three tracks tie at 0.7 behind 0.9: only 0.9 can stay.
    peaks = np.array([0.9, 0.7, 0.7, 0.7, 0.1])
    threshold = threshold_for_rate(peaks, 2.0, 1.0)
    assert threshold > 0.7
    assert operating_point("d", peaks, peaks, 2.0, 1.0).false_tracks == 1


def test_no_false_alarms_at_any_threshold_keeps_everything():
    point = operating_point("d", np.array([]), np.array([0.3, 0.5]), 1.0, 0.5)
    assert point.threshold == -math.inf and point.false_tracks == 0
    assert point.ci_high == pytest.approx(3.689, abs=1e-3)
    assert "no false track" in point.note


def test_few_enough_false_tracks_keep_everything():
    assert threshold_for_rate(np.array([0.5, 0.2]), 4.0, 0.5) == -math.inf


def test_detector_without_useful_scores_has_one_point():
    peaks = np.ones(10)
    point = operating_point("d", peaks, np.ones(50), 1.0, 0.5)
    assert point.threshold > 1.0 and point.false_tracks == 0
    assert point.distinct_scores == 1 and "one operating point" in point.note
    keep = operating_point("d", np.ones(1), np.ones(5), 2.0, 0.5)
    assert keep.threshold == -math.inf and keep.false_tracks == 1


@given(
    st.lists(st.integers(0, 20).map(lambda i: i / 20), max_size=60),
    st.floats(0.1, 10.0),
    st.floats(0.05, 5.0),
)
def test_lowest_threshold_meeting_the_target(values, hours, target):
    peaks = np.array(values, dtype=float)
    threshold = threshold_for_rate(peaks, hours, target)
    kept = (peaks >= threshold).sum()
    assert kept / hours <= target + 1e-9
    # Any lower candidate threshold (a peak below it) breaks the target.
    lower = peaks[peaks < threshold]
    if len(lower):
        assert (peaks >= lower.max()).sum() / hours > target - 1e-9


def test_curve_steps():
    curve = false_track_curve(np.array([0.5, 0.9, 0.5]), 2.0)
    assert curve["threshold"].tolist() == [0.9, 0.5]
    assert curve["false_tracks"].tolist() == [1, 3]
    assert curve["per_hour"].tolist() == [0.5, 1.5]


@pytest.mark.parametrize("target", [0, -1, math.nan, math.inf, "0.5", True])
def test_target_must_be_positive(target):
    with pytest.raises(ValueError, match=r"\[metrics.daa\] target_false_alarms_per_hour"):
        threshold_for_rate(np.array([0.5]), 1.0, target)


def test_no_intruder_free_footage_is_an_error():
    with pytest.raises(ValueError, match=r"intruder-free footage.*include_none"):
        threshold_for_rate(np.array([]), 0.0, 0.5)
