"""Encounter metrics: first stable detection, warning time, Pd curves, false alarms per hour."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from metrics import (
    EncounterMetricsParams,
    detection_probability,
    false_alarms_per_hour,
    first_detections,
    match,
    stable_early_rate,
)
from tests.metrics.tables_helpers import (
    detection,
    detections_table,
    frames_table,
    target,
    truth_table,
)

T = (100, 100, 110, 110)
T2 = (300, 100, 310, 110)


@pytest.fixture(scope="module")
def scene():
    """One sequence of 12 frames (10 fps).

    Target 1: frames 0-9, range 1000 - 50 f m, time to closest approach 15 - 0.1 f s,
    hit in frames 1, 3, 4, 6, 7.  Target 2: frames 5-9, unknown range and ttc, hit in
    frames 5 and 9.  Frame 11: one false detection (no target).
    """
    truth = [
        target("a", f, T, 1, range_m=1000 - 50 * f, ttc_s=15 - 0.1 * f, collision=True)
        for f in range(10)
    ] + [target("a", f, T2, 2) for f in range(5, 10)]
    dets = [detection("a", f, T, track=1) for f in (1, 3, 4, 6, 7)]
    dets += [detection("a", f, T2) for f in (5, 9)]
    dets += [detection("a", 11, (0, 0, 10, 10))]
    return match(truth_table(truth), detections_table(dets), frames_table(a=12))


def test_first_stable_detection_by_hand(scene):
    first = first_detections(scene).set_index("target")
    one = first.loc[1]
    # 3 of the last 5 frames: frames 0-4 hold hits 1, 3, 4 -> stable at frame 4, t 0.4 s,
    # range 1000 - 200 = 800 m, warning 15 - 0.4 = 14.6 s >= 12.5 s: in time.
    assert one["detected"] and one["detect_frame"] == 4
    assert one["detect_t"] == pytest.approx(0.4) and one["latency_s"] == pytest.approx(0.4)
    assert one["detect_range_m"] == pytest.approx(800)
    assert one["warning_s"] == pytest.approx(14.6)
    assert bool(one["in_time"])
    assert (one["frames"], one["hits"], one["min_range_m"], one["collision"]) == (10, 5, 550, True)
    # Target 2: hits in frames 5 and 9, never 3 in 5 frames: not detected, not in time.
    two = first.loc[2]
    assert not two["detected"] and pd.isna(two["detect_frame"]) and math.isnan(two["warning_s"])
    assert not two["in_time"]


def test_reaction_time_and_window_are_parameters(scene):
    # Demanding 15 s of warning: 14.6 s is too late.
    late = first_detections(scene, EncounterMetricsParams(reaction_time_s=15.0)).set_index("target")
    assert not late.loc[1, "in_time"]
    # 2 of 5: target 1 is stable at frame 3 (hits 1, 3); target 2 at frame 9 (hits 5, 9),
    # whose time to closest approach is unknown: in_time is NA, not False.
    loose = first_detections(scene, EncounterMetricsParams(m=2, n=5)).set_index("target")
    assert loose.loc[1, "detect_frame"] == 3
    assert loose.loc[2, "detect_frame"] == 9 and pd.isna(loose.loc[2, "in_time"])
    # 1 of 1: the first hit.
    assert (
        first_detections(scene, EncounterMetricsParams(m=1, n=1))
        .set_index("target")
        .loc[1, "detect_frame"]
        == 1
    )


def test_absent_frames_count_as_misses():
    # Target present in frames 0-2 and 6-8 (hidden in 3-5), hit in 0, 2 and 6. With
    # 3 of 5 the window ending at frame 6 covers frames 2-6: hits 2 and 6 only.
    truth = [target("a", f, T) for f in (0, 1, 2, 6, 7, 8)]
    dets = [detection("a", f, T) for f in (0, 2, 6)]
    result = match(truth_table(truth), detections_table(dets), frames_table(a=9))
    assert not first_detections(result)["detected"].iloc[0]
    # 3 of 7 reaches back to frame 0: stable at frame 6.
    assert first_detections(result, EncounterMetricsParams(m=3, n=7))["detect_frame"].iloc[0] == 6


def test_dont_care_hits_count_for_first_detection():
    # A 1.5 px target (don't care for the counts) detected in 3 consecutive frames is a
    # stable detection: early detection of a tiny intruder is what matters here.
    small = (100, 100, 101.5, 101.5)
    truth = [target("a", f, small, range_m=3000.0, ttc_s=40.0) for f in range(3)]
    dets = [detection("a", f, (99, 99, 103, 103)) for f in range(3)]
    result = match(truth_table(truth), detections_table(dets), frames_table(a=3))
    first = first_detections(result)
    assert first["detected"].iloc[0] and first["detect_size_px"].iloc[0] == 1.5


def test_detection_probability_by_range(scene):
    pd_range = detection_probability(scene).set_index("bin")
    # Target 1's ranges: frame 0 1000 m; frames 1-5 950-750 m; frames 6-9 700-550 m.
    # Target 2 has no range and is left out.
    assert pd_range.loc["[1000, 1500)", ["targets", "hits"]].tolist() == [1, 0]
    assert pd_range.loc["[750, 1000)", ["targets", "hits"]].tolist() == [5, 3]
    assert pd_range.loc["[500, 750)", ["targets", "hits"]].tolist() == [4, 2]
    assert pd_range.loc["[750, 1000)", "pd"] == pytest.approx(0.6)
    assert math.isnan(pd_range.loc["[0, 250)", "pd"])
    # Wilson 95 % interval of 3/5: (0.231, 0.882).
    assert pd_range.loc["[750, 1000)", ["ci_low", "ci_high"]].tolist() == pytest.approx(
        [0.2307, 0.8824], abs=1e-3
    )


def test_detection_probability_by_size(scene):
    # Both targets are 10 px: all 15 target-frames in [8, 16), 7 of them hit.
    size = detection_probability(scene, by="size").set_index("bin")
    assert size.loc["[8, 16)", ["targets", "hits"]].tolist() == [15, 7]
    assert size["targets"].sum() == 15
    custom = detection_probability(scene, by="size", bins=[0, 10, 20]).set_index("bin")
    assert custom.index.tolist() == ["[0, 10)", "[10, 20)"] and custom["targets"].tolist() == [
        0,
        15,
    ]
    with pytest.raises(ValueError, match="bins must be at least two increasing edges"):
        detection_probability(scene, bins=[5, 1])
    with pytest.raises(ValueError, match="by must be 'range' or 'size'"):
        detection_probability(scene, by="colour")


def test_hidden_targets_are_left_out_of_pd():
    truth = [target("a", 0, T, range_m=500.0, visible=0.2), target("a", 1, T, range_m=500.0)]
    result = match(truth_table(truth), detections_table([]), frames_table(a=2), detectors=["d"])
    assert detection_probability(result)["targets"].sum() == 1


def test_false_alarms_per_hour(scene):
    # One FP (frame 11) in 12 frames of 0.1 s = 1.2 s = 1/3000 h: 3000 per hour.
    fa = false_alarms_per_hour(scene)
    assert fa[["false_alarms", "per_hour"]].values.tolist() == [[1, pytest.approx(3000.0)]]
    per_seq = false_alarms_per_hour(scene, by="sequence")
    assert per_seq[["sequence", "false_alarms"]].values.tolist() == [["a", 1]]
    with pytest.raises(ValueError, match="by must be"):
        false_alarms_per_hour(scene, by="frame")


def test_stable_early_rate():
    # Encounters are targets with a known range. a/1: stable at 800 m -> detected.
    # a/2: stable at 200 m but 2.5 s after it appeared -> detected (fast).
    # a/3: stable at 200 m, 4 s after appearing -> missed. a/4: never stable -> missed.
    # a/5: no range -> not an encounter. Detector e: no rows with range at all.
    first = pd.DataFrame(
        {
            "detector": ["d"] * 5 + ["e"],
            "target": [1, 2, 3, 4, 5, 1],
            "min_range_m": [100, 100, 100, 100, np.nan, np.nan],
            "detected": [True, True, True, False, True, True],
            "detect_range_m": [800, 200, 200, np.nan, np.nan, np.nan],
            "latency_s": [9.0, 2.5, 4.0, np.nan, 0.1, 0.1],
        }
    )
    rate = stable_early_rate(first)
    assert rate.loc["d"].tolist() == [4, 2, 0.5]
    assert rate.loc["e", "encounters"] == 0 and math.isnan(rate.loc["e", "stable_early_rate"])


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"m": 6}, r"^EncounterMetricsParams\.m: must be <= n \(5\), got 6$"),
        ({"m": 0}, r"^EncounterMetricsParams\.m: must be an integer >= 1, got 0$"),
        ({"n": 0}, r"^EncounterMetricsParams\.n: must be an integer >= 1, got 0$"),
        (
            {"reaction_time_s": -1.0},
            r"^EncounterMetricsParams\.reaction_time_s: must be a finite number >= 0, got -1\.0$",
        ),
        (
            {"confidence": 1.0},
            r"^EncounterMetricsParams\.confidence: must be in \(0, 1\), got 1\.0$",
        ),
    ],
)
def test_encounter_params_are_checked(kw, message):
    with pytest.raises(ValueError, match=message):
        EncounterMetricsParams(**kw)
