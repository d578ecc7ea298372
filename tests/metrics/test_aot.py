"""The AOT challenge's metrics, hand-worked: encounters, EDR, HFAR, FPPI, AFDR."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from metrics import aot
from metrics.aot import AotMetricsParams
from tests.metrics.tables_helpers import (
    FPS,
    detection,
    detections_table,
    frames_table,
    target,
    truth_table,
)

T = (100, 100, 110, 110)


def approach(seq, tgt, frames, start_m, step_m, box=T):
    """Truth rows of target ``tgt`` in ``frames``, range start_m - step_m * i (i-th row)."""
    return [target(seq, f, box, tgt, range_m=start_m - step_m * i) for i, f in enumerate(frames)]


def test_encounter_segmentation_by_hand():
    # Target 1: frames 0-9, then 13-19 (gap of 4 frame indices: new encounter), then
    # 22-49 (gap of 3: same encounter), then 50-59 at 800 m (beyond 700 m: no encounter).
    rows = approach("a", 1, range(10), 690, 1)
    rows += approach("a", 1, [*range(13, 20), *range(22, 50)], 650, 10)  # 650 ... 310 m
    rows += [target("a", f, T, 1, range_m=800.0) for f in range(50, 60)]
    # Target 2: no range (not planned). Target 3: 35 rows, never closer than 400 m.
    rows += [target("a", f, (0, 0, 5, 5), 2) for f in range(40)]
    rows += approach("a", 3, range(35), 600, 5, box=(200, 200, 210, 210))  # 600 ... 430 m
    enc = aot.encounters(truth_table(rows), frames_table(a=60)).set_index(["target", "first_frame"])
    assert enc.index.tolist() == [(1, 0), (1, 13), (3, 0)]
    first = enc.loc[(1, 0)]
    assert (first["frames"], first["last_frame"], first["valid"]) == (10, 9, False)  # < 30 rows
    second = enc.loc[(1, 13)]
    # 7 + 28 = 35 rows over frames 13-49 (37 frames), closest 650 - 34 * 10 = 310 m <= 330.
    assert (second["frames"], second["last_frame"], second["length_with_gaps"]) == (35, 49, 37)
    assert second["min_range_m"] == 310 and second["max_range_m"] == 650 and second["valid"]
    assert second["start_t"] == pytest.approx(1.3)
    third = enc.loc[(3, 0)]
    assert third["frames"] == 35 and third["min_range_m"] == 430 and not third["valid"]


def one_encounter(n_rows=40, start_m=640.0, step_m=10.0):
    """Target 1 approaching over frames 0..n-1, range start - step * f (valid encounter)."""
    return truth_table(approach("a", 1, range(n_rows), start_m, step_m)), frames_table(a=n_rows)


def scores_for(truth, dets, frames, **kw):
    return aot.scores(
        truth, detections_table(dets), frames, AotMetricsParams(**kw), detectors=["d"]
    ).loc["d"]


def test_edr_fast_detection():
    # Hits in rows 0-14: the first complete window (rows 0-29, ending at row 29) holds
    # 15/30 = 0.5 -> detected at row 29, 2.9 s after the start (< 3 s): in time, even
    # though the range there (640 - 290 = 350 m) would also do.
    truth, frames = one_encounter()
    dets = [detection("a", f, T, track=1) for f in range(15)]
    enc = aot.encounter_detections(truth, detections_table(dets), frames, detectors=["d"]).iloc[0]
    assert enc["detect_frame"] == 29 and enc["latency_s"] == pytest.approx(2.9)
    assert enc["detect_range_m"] == 350 and enc["detected"] and enc["max_rate"] == 0.5
    s = scores_for(truth, dets, frames)
    assert (s["encounters"], s["detected"], s["edr"]) == (1, 1, 1.0)


def test_edr_late_detection_needs_the_range():
    # Hits in rows 20-39: the window ending at row j holds j - 19 hits, 15 first at
    # j = 34: 3.4 s after the start (not fast), at 640 - 340 = 300 m >= 300: detected.
    # Starting 20 m closer (range 280 m at row 34): missed.
    dets = [detection("a", f, T, track=1) for f in range(20, 40)]
    truth, frames = one_encounter()
    enc = aot.encounter_detections(truth, detections_table(dets), frames, detectors=["d"]).iloc[0]
    assert enc["detect_frame"] == 34 and enc["detect_range_m"] == 300 and enc["detected"]
    truth, frames = one_encounter(start_m=620.0)
    enc = aot.encounter_detections(truth, detections_table(dets), frames, detectors=["d"]).iloc[0]
    assert enc["detect_frame"] == 34 and enc["detect_range_m"] == 280 and not enc["detected"]
    assert scores_for(truth, dets, frames)["edr"] == 0.0


def test_edr_same_track():
    # Rows 0-27 hit, alternately by tracks 1 and 2 (14 rows each). Any track: the window
    # ending at row 29 holds 28/30 -> detected. Same track: at most 14/30 < 0.5 in every
    # window -> not detected. Untracked detections are each their own track (1/30).
    truth, frames = one_encounter()
    dets = [detection("a", f, T, track=1 + f % 2) for f in range(28)]
    assert scores_for(truth, dets, frames, same_track=False)["edr"] == 1.0
    assert scores_for(truth, dets, frames)["edr"] == 0.0
    enc = aot.encounter_detections(truth, detections_table(dets), frames, detectors=["d"]).iloc[0]
    assert enc["max_rate"] == pytest.approx(14 / 30) and pd.isna(enc["detect_frame"])
    untracked = [detection("a", f, T) for f in range(40)]
    assert scores_for(truth, untracked, frames)["edr"] == 0.0
    assert scores_for(truth, untracked, frames, same_track=False)["edr"] == 1.0
    # One track hitting 15 of 30 rows while another fills the rest: detected.
    mixed = [detection("a", f, T, track=1 if f < 15 else 2) for f in range(30)]
    assert scores_for(truth, mixed, frames)["edr"] == 1.0


def test_false_detections_hfar_and_fppi():
    # 40 frames, target 1 planned in all; target 2 unplanned (no range) in frames 0-9.
    #   track 7: false in frames 0, 1, 2 (far from every target)      -> 3 false, 1 track
    #   track 8: false in frame 3                                      -> 1 false, 1 track
    #   two untracked false boxes (frames 4, 5)                        -> 2 false, 2 tracks
    #   track 9 in frame 6: extended IoU 0.11 with target 1 (band)     -> not false
    #   track 9 in frame 7: on the unplanned target 2                  -> not false
    #   a second box on target 1 in frame 8 (duplicate)                -> not false
    truth, frames = one_encounter()
    truth = pd.concat([truth, truth_table([target("a", f, (0, 0, 20, 20), 2) for f in range(10)])])
    far = (300, 300, 310, 310)
    dets = [detection("a", f, far, track=7) for f in (0, 1, 2)]
    dets += [detection("a", 3, far, track=8), detection("a", 4, far), detection("a", 5, far)]
    dets += [
        detection("a", 6, (108, 100, 118, 110), track=9),
        detection("a", 7, (0, 0, 20, 20), track=9),
    ]
    dets += [detection("a", 8, T, track=1), detection("a", 8, T, track=2)]
    s = scores_for(truth, dets, frames)
    hours = 40 / FPS / 3600
    assert (s["false_detections"], s["false_tracks"], s["frames"]) == (6, 4, 40)
    assert s["hours"] == pytest.approx(hours)
    assert s["hfar"] == pytest.approx(4 / hours)
    assert s["fppi"] == pytest.approx(6 / 40)


def test_afdr_by_hand():
    # Valid encounter: target 1, frames 0-39, 640 m down to 250 m -> largest range of a
    # valid encounter row is 640 m. Planned target-frames with range <= 640 m: target 1's
    # 40 rows plus target 3's rows at 600 m (frames 0-4); target 3's rows at 900 m
    # (frames 5-9) are beyond. Hits: target 1 in frames 0-9, target 3 in frames 0 and 7.
    truth, frames = one_encounter()
    near = [target("a", f, (200, 200, 210, 210), 3, range_m=600.0) for f in range(5)]
    far = [target("a", f, (200, 200, 210, 210), 3, range_m=900.0) for f in range(5, 10)]
    truth = pd.concat([truth, truth_table(near + far)])
    dets = [detection("a", f, T) for f in range(10)]
    dets += [detection("a", f, (200, 200, 210, 210)) for f in (0, 7)]
    s = scores_for(truth, dets, frames)
    assert (s["afdr_targets"], s["afdr_hits"]) == (45, 11)
    assert s["afdr"] == pytest.approx(11 / 45)


def test_no_encounters_gives_nan_rates_not_zero():
    truth = truth_table([target("a", f, T, range_m=2000.0) for f in range(40)])
    s = scores_for(truth, [], frames_table(a=40))
    assert s["encounters"] == 0 and math.isnan(s["edr"]) and math.isnan(s["afdr"])
    assert s["false_detections"] == 0 and s["hfar"] == 0 and s["fppi"] == 0


def test_score_threshold_is_the_working_point():
    truth, frames = one_encounter()
    dets = [detection("a", f, T, score=0.3, track=1) for f in range(20)]
    dets += [detection("a", 5, (300, 300, 310, 310), score=0.9, track=5)]
    all_kept = aot.scores(truth, detections_table(dets), frames).loc["d"]
    strict = aot.scores(truth, detections_table(dets), frames, score_threshold=0.5).loc["d"]
    assert all_kept["edr"] == 1.0 and strict["edr"] == 0.0
    assert all_kept["false_tracks"] == strict["false_tracks"] == 1


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        (
            {"max_gap_frames": 0},
            r"^AotMetricsParams\.max_gap_frames: must be an integer >= 1, got 0$",
        ),
        (
            {"window_frames": 2.5},
            r"^AotMetricsParams\.window_frames: must be an integer >= 1, got 2\.5$",
        ),
        (
            {"min_window_rate": 0.0},
            r"^AotMetricsParams\.min_window_rate: must be in \(0, 1\], got 0\.0$",
        ),
        (
            {"max_range_m": np.nan},
            r"^AotMetricsParams\.max_range_m: must be a finite number >= 0, got nan",
        ),
        (
            {"iou_no_match": 0.5},
            r"^AotMetricsParams\.iou_no_match: must be <= iou_match \(0\.2\), got 0\.5",
        ),
        (
            {"min_area_px": 0.0},
            r"^AotMetricsParams\.min_area_px: must be a finite number > 0, got 0\.0$",
        ),
    ],
)
def test_aot_params_are_checked(kw, message):
    with pytest.raises(ValueError, match=message):
        AotMetricsParams(**kw)
