"""Hand-worked matching cases: counts worked out by hand in the comments.

The standard target is the 10x10 box T = (100, 100, 110, 110), area 100, centre
(105, 105); frames are at 10 fps.
"""

from __future__ import annotations

import numpy as np
import pytest

from metrics import MatchParams, count_frames, count_matches, match
from metrics.matching import assign
from tests.metrics.tables_helpers import (
    detection,
    detections_table,
    frames_table,
    target,
    totals,
    truth_table,
)

T = (100, 100, 110, 110)
PAPER = MatchParams()
AOT = MatchParams(rule="aot")


def count(truth_rows, det_rows, frames, params=PAPER, **kw):
    return count_frames(truth_table(truth_rows), detections_table(det_rows), frames, params, **kw)


@pytest.mark.parametrize("params", [PAPER, AOT], ids=["paper", "aot"])
def test_perfect_detector(params):
    # Frames 0-2 hold the target, each detected exactly: 3 TP. Frame 3 is empty and
    # nothing is reported there: 1 TN.
    truth = [target("a", i, T) for i in range(3)]
    dets = [detection("a", i, T) for i in range(3)]
    counts = count(truth, dets, frames_table(a=4), params)
    assert totals(counts) == (3, 0, 0, 1)
    assert counts["tn"].tolist() == [0, 0, 0, 1]


def test_silent_detector_needs_the_detectors_list():
    # Targets in frames 0-2, nothing reported, frames 3-4 empty: FN 3, TN 2.
    truth = [target("a", i, T) for i in range(3)]
    counts = count(truth, [], frames_table(a=5), detectors=["d"])
    assert totals(counts) == (0, 0, 3, 2)
    assert len(counts) == 5
    # Without the list there is no detector to count.
    assert count(truth, [], frames_table(a=5)).empty


def test_false_alarms_only():
    # No target anywhere; frame 1 has one detection, frame 2 two: FP 3; frames 0 and 3
    # are true negatives.
    dets = [
        detection("a", 1, (0, 0, 5, 5)),
        detection("a", 2, (0, 0, 5, 5)),
        detection("a", 2, (50, 50, 60, 60)),
    ]
    counts = count([], dets, frames_table(a=4))
    assert totals(counts) == (0, 3, 0, 2)
    assert counts["fp"].tolist() == [0, 1, 2, 0]


def test_empty_frames_are_true_negatives_even_without_truth_or_detections():
    # Two sequences, nothing in them at all: every frame is a TN.
    counts = count([], [], frames_table(a=2, b=3), detectors=["d"])
    assert totals(counts) == (0, 0, 0, 5)
    assert counts[["sequence", "frame"]].values.tolist() == [
        ["a", 0], ["a", 1], ["b", 0], ["b", 1], ["b", 2],
    ]  # fmt: skip


def test_frame_with_two_targets():
    # Frame 0: targets 1 and 2 both hit, plus one stray box: TP 2, FP 1.
    # Frame 1: the same two targets, only target 2 hit: TP 1, FN 1.
    t2 = (200, 100, 210, 110)
    truth = [
        target("a", 0, T, 1),
        target("a", 0, t2, 2),
        target("a", 1, T, 1),
        target("a", 1, t2, 2),
    ]
    dets = [
        detection("a", 0, T),
        detection("a", 0, t2),
        detection("a", 0, (0, 0, 10, 10)),
        detection("a", 1, t2),
    ]
    counts = count(truth, dets, frames_table(a=2))
    assert counts[["tp", "fp", "fn", "tn"]].values.tolist() == [[2, 1, 0, 0], [1, 0, 1, 0]]


def test_tie_two_detections_one_target():
    # Two identical detections of one target: one TP, the other an FP (paper rule:
    # unmatched detections are FPs), whichever of the two is matched.
    counts = count(
        [target("a", 0, T)], [detection("a", 0, T), detection("a", 0, T)], frames_table(a=1)
    )
    assert totals(counts) == (1, 1, 0, 0)


def test_tie_one_detection_covering_two_targets():
    # One box containing both targets' centres can match only one of them: TP 1, FN 1.
    truth = [target("a", 0, (0, 0, 10, 10), 1), target("a", 0, (20, 0, 30, 10), 2)]
    counts = count(truth, [detection("a", 0, (0, 0, 30, 10))], frames_table(a=1))
    assert totals(counts) == (1, 0, 1, 0)


def test_hungarian_is_not_greedy():
    # Targets 1 at (0,0,10,10) and 2 at (20,0,30,10). Box A = (0,0,30,10) contains
    # both centres (IoU 1/3 with each), box B = (0,0,10,10) only target 1's. A greedy
    # matcher taking A first could give A target 1 and leave B and target 2 unmatched;
    # the one-to-one optimum is A -> 2, B -> 1: TP 2.
    truth = [target("a", 0, (0, 0, 10, 10), 1), target("a", 0, (20, 0, 30, 10), 2)]
    dets = [
        detection("a", 0, (0, 0, 30, 10), score=0.9),
        detection("a", 0, (0, 0, 10, 10), score=0.1),
    ]
    result = match(truth_table(truth), detections_table(dets), frames_table(a=1))
    assert totals(count_matches(result)) == (2, 0, 0, 0)
    assert result.detections.set_index("x1")["target"].to_dict() == {30.0: 2, 10.0: 1}


def test_ties_go_to_the_better_overlap():
    # Two boxes contain the target's centre; the tight one (IoU 1) is the TP, the loose
    # one (20x20, IoU 0.25) the FP, whatever the input order or the scores.
    dets = [detection("a", 0, (95, 95, 115, 115), score=0.9), detection("a", 0, T, score=0.2)]
    for rows in (dets, dets[::-1]):
        result = match(truth_table([target("a", 0, T)]), detections_table(rows), frames_table(a=1))
        status = result.detections.set_index("x0")["status"].to_dict()
        assert status == {100.0: "tp", 95.0: "fp"}


def test_dont_care_targets():
    # Frame 0: a target 1.5 px across (below min_size_px = 2) with a detection on it:
    #   neither TP nor FP; no counted target but a detection -> no TN either.
    # Frame 1: a 10x10 target only 30 % visible, nothing reported: no FN, and the
    #   frame has no counted target and no detection -> TN 1.
    # Frame 2: the small target again with two detections on it: both ignored.
    # Frame 3: a counted target and the small one, one box covering both centres:
    #   it serves the counted target (TP 1), the small one is not missed.
    small = (100, 100, 101.5, 101.5)
    truth = [
        target("a", 0, small),
        target("a", 1, T, visible=0.3),
        target("a", 2, small),
        target("a", 3, T, 1),
        target("a", 3, (108, 108, 109, 109), 2),
    ]
    dets = [
        detection("a", 0, (99, 99, 103, 103)),
        detection("a", 2, (99, 99, 103, 103)),
        detection("a", 2, (100, 100, 102, 102)),
        detection("a", 3, T),
    ]
    result = match(truth_table(truth), detections_table(dets), frames_table(a=4))
    counts = count_matches(result)
    assert counts[["tp", "fp", "fn", "tn"]].values.tolist() == [
        [0, 0, 0, 0],
        [0, 0, 0, 1],
        [0, 0, 0, 0],
        [1, 0, 0, 0],
    ]
    assert result.detections["status"].tolist() == ["ignored", "ignored", "ignored", "tp"]
    # Hits: the small targets of frames 0 and 2 were hit; the hidden one was not; in
    # frame 3 the only box went to the counted target.
    assert result.targets["hit"].tolist() == [True, False, True, True, False]
    assert result.targets["counted"].tolist() == [False, False, False, True, False]


def test_paper_area_ratio():
    # Target area 100: a 50x50 box (2500 = 25 x 100) still hits, a 51x51 one (2601)
    # does not (FP + FN). A 3x3 target's area is floored at 100 px^2, so the 50x50
    # box hits it too.
    big, bigger = (80, 80, 130, 130), (80, 80, 131, 131)
    assert totals(count([target("a", 0, T)], [detection("a", 0, big)], frames_table(a=1))) == (
        1,
        0,
        0,
        0,
    )
    assert totals(count([target("a", 0, T)], [detection("a", 0, bigger)], frames_table(a=1))) == (
        0,
        1,
        1,
        0,
    )
    tiny = (104, 104, 107, 107)
    assert totals(count([target("a", 0, tiny)], [detection("a", 0, big)], frames_table(a=1))) == (
        1,
        0,
        0,
        0,
    )
    strict = MatchParams(max_area_ratio=4.0)  # at most 400 px^2 now
    assert totals(
        count([target("a", 0, T)], [detection("a", 0, big)], frames_table(a=1), strict)
    ) == (0, 1, 1, 0)


def test_paper_centre_outside_is_a_miss():
    # A box overlapping the target but not containing its centre (105, 105): FP + FN.
    counts = count(
        [target("a", 0, T)], [detection("a", 0, (106, 100, 116, 110))], frames_table(a=1)
    )
    assert totals(counts) == (0, 1, 1, 0)


def test_aot_bands():
    # Against T (area 100, not dilated):
    #   (104,100,114,110): overlap 6x10 = 60, union 140, IoU 0.43 >= 0.2: TP.
    #   (108,100,118,110): overlap 20, union 180, IoU 0.11: don't care -> target FN,
    #       detection neither TP nor FP.
    #   (109.5,100,119.5,110): overlap 5, union 195, IoU 0.026 >= 0.02: don't care.
    #   (200,200,210,210): IoU 0 < 0.02: FP.
    frames = frames_table(a=4)
    truth = [target("a", i, T) for i in range(4)]
    dets = [
        detection("a", 0, (104, 100, 114, 110)),
        detection("a", 1, (108, 100, 118, 110)),
        detection("a", 2, (109.5, 100, 119.5, 110)),
        detection("a", 3, (200, 200, 210, 210)),
    ]
    counts = count(truth, dets, frames, AOT)
    assert counts[["tp", "fp", "fn", "tn"]].values.tolist() == [
        [1, 0, 0, 0],
        [0, 0, 1, 0],
        [0, 0, 1, 0],
        [0, 1, 1, 0],
    ]


def test_aot_duplicates_are_not_false_positives():
    # The challenge does not penalise a second box on a detected target: TP 1, FP 0
    # (the paper rule makes it an FP).
    truth, dets = [target("a", 0, T)], [detection("a", 0, T), detection("a", 0, T)]
    assert totals(count(truth, dets, frames_table(a=1), AOT)) == (1, 0, 0, 0)
    assert totals(count(truth, dets, frames_table(a=1), PAPER)) == (1, 1, 0, 0)


def test_aot_small_boxes_are_dilated():
    # 2x2 target and a 2x2 box 1 px beside it: plain IoU 0, extended IoU 70/130: TP.
    truth = [target("a", 0, (100, 100, 102, 102))]
    counts = count(truth, [detection("a", 0, (103, 100, 105, 102))], frames_table(a=1), AOT)
    assert totals(counts) == (1, 0, 0, 0)


def test_score_threshold_drops_before_matching():
    # Frame 0: a 0.3-score hit and a 0.8-score stray box. Without threshold: TP 1, FP 1.
    # With threshold 0.5 the hit is gone: FP 1, FN 1.
    truth = [target("a", 0, T)]
    dets = [detection("a", 0, T, score=0.3), detection("a", 0, (0, 0, 5, 5), score=0.8)]
    assert totals(count(truth, dets, frames_table(a=1))) == (1, 1, 0, 0)
    assert totals(count(truth, dets, frames_table(a=1), score_threshold=0.5)) == (0, 1, 1, 0)


def test_several_detectors_are_counted_separately_in_the_given_order():
    truth = [target("a", 0, T)]
    dets = [detection("a", 0, T, detector="z"), detection("a", 0, (0, 0, 5, 5), detector="b")]
    counts = count(truth, dets, frames_table(a=1), detectors=["z", "b", "quiet"])
    assert counts["detector"].tolist() == ["z", "b", "quiet"]
    assert counts[["tp", "fp", "fn"]].values.tolist() == [[1, 0, 0], [0, 1, 1], [0, 0, 1]]


def test_count_matches_equals_count_frames():
    truth = [target("a", i, T) for i in range(3)] + [target("b", 1, (5, 5, 9, 9))]
    dets = [
        detection("a", 0, T),
        detection("a", 2, (0, 0, 3, 3)),
        detection("b", 1, (4, 4, 10, 10)),
    ]
    frames = frames_table(a=3, b=2)
    result = match(truth_table(truth), detections_table(dets), frames)
    assert count_matches(result).equals(count(truth, dets, frames))


def test_assign_maximises_matches_then_quality():
    # Two targets, three detections, in one frame; admissible pairs (t, d, quality):
    # (0,0,.9) (0,1,.5) (1,0,.8). Max matches = 2 (t0-d1, t1-d0) beats the single best
    # pair t0-d0.
    m = assign(
        np.array([0, 0, 1]),
        np.array([0, 1, 0]),
        np.array([0, 0, 0]),
        np.array([0.9, 0.5, 0.8]),
        2,
        3,
    )
    assert m.tolist() == [False, True, True]


def test_match_params_describe_states_the_rule():
    assert PAPER.describe().startswith("paper rule")
    assert "extended IoU" in AOT.describe() and "0.2" in AOT.describe()


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("rule", "coco", r"^MatchParams\.rule: must be one of 'paper', 'aot', got 'coco'$"),
        (
            "max_area_ratio",
            0.0,
            r"^MatchParams\.max_area_ratio: must be a finite number > 0, got 0",
        ),
        ("min_area_px", float("nan"), r"^MatchParams\.min_area_px: must be .*, got nan$"),
        ("min_size_px", -1.0, r"^MatchParams\.min_size_px: must be a finite number >= 0, got -1"),
        ("min_visible", 1.5, r"^MatchParams\.min_visible: must be in \[0, 1\], got 1\.5$"),
        ("iou_match", 0.0, r"^MatchParams\.iou_match: must be in \(0, 1\], got 0\.0$"),
        (
            "iou_no_match",
            0.5,
            r"^MatchParams\.iou_no_match: must be <= iou_match \(0\.2\), got 0\.5$",
        ),
        ("min_target_px", -1.0, r"^MatchParams\.min_target_px: must be .* >= 0, got -1\.0$"),
    ],
)
def test_match_params_are_checked(field, value, message):
    with pytest.raises(ValueError, match=message):
        MatchParams(**{field: value})


def test_min_target_px_is_the_papers_counting_convention():
    """Targets narrower than min_target_px are don't care: a frame whose only
    target is narrower and has no detection is a TN; a detection on it is
    ignored; a target exactly that wide counts. Wide but short targets count
    (the convention is on the width)."""
    narrow = (100, 100, 107.9, 120)  # 7.9 px wide, 20 px tall
    exact = (100, 100, 108, 101)  # 8 px wide, 1 px tall: its longer side passes min_size_px
    truth = [target("a", 0, narrow), target("a", 1, narrow), target("a", 2, exact)]
    dets = [detection("a", 1, (99, 99, 109, 121))]
    params = MatchParams(min_target_px=8.0)
    counts = count_frames(truth_table(truth), detections_table(dets), frames_table(a=4), params)
    assert counts[["tp", "fp", "fn", "tn"]].values.tolist() == [
        [0, 0, 0, 1],
        [0, 0, 0, 0],
        [0, 0, 1, 0],
        [0, 0, 0, 1],
    ]
    every = count_frames(truth_table(truth), detections_table(dets), frames_table(a=4), PAPER)
    assert every[["tp", "fp", "fn", "tn"]].sum().tolist() == [1, 0, 2, 1]
    assert "narrower than 8 px" in params.describe()
    assert "narrower" not in PAPER.describe()


def test_min_target_px_belongs_to_the_paper_rule():
    with pytest.raises(
        ValueError,
        match=r"^MatchParams\.min_target_px: must be 0 unless rule = 'paper' .*, got 8\.0$",
    ):
        MatchParams(rule="aot", min_target_px=8.0)
