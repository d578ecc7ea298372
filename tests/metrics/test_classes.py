"""Class-aware scoring of real footage on hand-worked cases (metrics.classes)."""

import numpy as np
import pandas as pd
import pytest

from metrics.classes import class_counts, class_false_alarms, clip_table
from metrics.counting import count_frames
from metrics.matching import MatchParams

CLASSES = {"air": "airplane", "bird": "bird", "heli": "helicopter"}
ON = (8.0, 8.0, 22.0, 22.0)  # contains the target's centre (15, 15), area 196 <= 25 * 100
FAR = (100.0, 100.0, 110.0, 110.0)


def tables():
    """Three 1 s clips (10 frames at 10 fps), one 10x10 px target in every frame.

    Detector ``d``: on ``air`` hits frames 0-4 and a far box in frame 5; on ``bird``
    hits the bird in frames 0-2 and a far box in frame 3; on ``heli`` hits frames 0-1.
    """
    frames = pd.DataFrame(
        [{"sequence": s, "frame": k, "t": k / 10} for s in CLASSES for k in range(10)]
    )
    truth = frames.assign(
        target=0, x0=10.0, y0=10.0, x1=20.0, y1=20.0, range_m=np.nan, visible=1.0,
        ttc_s=np.nan, collision=False,
    )  # fmt: skip
    hits = [("air", k, ON) for k in range(5)] + [("air", 5, FAR)]
    hits += [("bird", k, ON) for k in range(3)] + [("bird", 3, FAR)]
    hits += [("heli", k, ON) for k in range(2)]
    detections = pd.DataFrame(
        [
            {"detector": "d", "sequence": s, "frame": k, "x0": b[0], "y0": b[1], "x1": b[2],
             "y1": b[3], "score": 1.0, "track": -1}
            for s, k, b in hits
        ]
    )  # fmt: skip
    return truth, detections, frames


def per_clip(counts):
    return counts.groupby("sequence")[["tp", "fp", "fn"]].sum()


@pytest.mark.parametrize("rule", ["paper", "aot"])
def test_bird_hit_is_neither_hit_nor_false_alarm_and_helicopter_hit_counts(rule):
    truth, detections, frames = tables()
    counts, status = class_counts(truth, detections, frames, CLASSES, MatchParams(rule=rule))
    got = per_clip(counts)
    assert got.loc["air"].tolist() == [5, 1, 5]
    assert got.loc["bird"].tolist() == [0, 1, 0]  # three bird hits ignored, one FA, no FN
    assert got.loc["heli"].tolist() == [2, 0, 8]
    bird = status[status["sequence"] == "bird"].sort_values("frame")["status"].tolist()
    assert bird == ["ignored", "ignored", "ignored", "fp"]
    # Without classes the bird is a target: its hits are TPs and its misses FNs.
    plain = per_clip(count_frames(truth, detections, frames))
    assert plain.loc["bird"].tolist() == [3, 1, 7]


def test_clip_table_scores_and_false_alarms_per_hour_with_garwood_interval():
    truth, detections, frames = tables()
    counts, _ = class_counts(truth, detections, frames, CLASSES)
    table = clip_table(counts, frames, CLASSES).set_index("clip")
    air = table.loc["air"]
    assert (air["precision"], air["recall"]) == pytest.approx((5 / 6, 0.5))
    assert air["f_score"] == pytest.approx(2 * 5 / (2 * 5 + 1 + 5))  # 0.625
    bird = table.loc["bird"]
    assert bird["label"] == "bird" and np.isnan(bird["recall"]) and bird["f_score"] == 0.0
    # One false alarm in one second: 3600 per hour; Garwood 95 % for k = 1 is
    # [-ln(0.975), chi2_0.975(4) / 2] = [0.025318, 5.5716] events per second.
    assert bird["hours"] == pytest.approx(1 / 3600)
    assert bird["false_alarms_per_hour"] == pytest.approx(3600.0)
    assert bird["fa_low"] == pytest.approx(-np.log(0.975) * 3600, rel=1e-6)
    assert bird["fa_high"] == pytest.approx(5.571643 * 3600, rel=1e-5)
    heli = table.loc["heli"]
    assert heli["false_alarms_per_hour"] == 0.0 and heli["fa_low"] == 0.0
    # No event in one second: the upper bound is -ln(0.025) = 3.6889 per second.
    assert heli["fa_high"] == pytest.approx(-np.log(0.025) * 3600, rel=1e-6)
    assert heli["f_score"] == pytest.approx(2 * 2 / (2 * 2 + 0 + 8))


def test_false_alarms_pooled_per_class():
    truth, detections, frames = tables()
    classes = {**CLASSES, "heli": "airplane"}  # two airplane clips: 1 FA in 2 s
    counts, _ = class_counts(truth, detections, frames, classes)
    by = class_false_alarms(counts, frames, classes).set_index("label")
    assert by.loc["airplane", ["clips", "false_alarms"]].tolist() == [2, 1]
    assert by.loc["airplane", "per_hour"] == pytest.approx(1800.0)
    assert by.loc["bird", "per_hour"] == pytest.approx(3600.0)


def test_a_sequence_without_a_class_is_named():
    truth, detections, frames = tables()
    with pytest.raises(ValueError, match=r"sequences \['heli'\] have no label class.*'air'"):
        class_counts(truth, detections, frames, {"air": "airplane", "bird": "bird"})
