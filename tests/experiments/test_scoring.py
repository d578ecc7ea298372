"""`experiments.scoring.score`: the paper's counting convention (min_target_px)
applies to the paper's counts only; the encounter (DAA) metrics of the report
count every target."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from experiments.scoring import colour_order, jitter_level_scores, score
from metrics import MatchParams
from metrics.options import MetricsOptions
from reports.results import Results
from tests.metrics.tables_helpers import detection, detections_table, frames_table, target
from tests.reports import handmade


def _results(min_target_px: float) -> Results:
    # Sequence a, 10 frames: a 5 px wide target in every frame, 100 m away and
    # closing (ttc 10 s down to 1 s), detected in frames 2-9.
    truth = pd.DataFrame(
        [target("a", k, (100, 100, 105, 103), range_m=100.0 - k, ttc_s=10.0 - k) for k in range(10)]
    )
    dets = detections_table([detection("a", k, (98, 98, 107, 105)) for k in range(2, 10)])
    frames = frames_table(a=10)
    return Results(
        name="t",
        dataset="sim",
        group_columns=(),
        meta=pd.DataFrame({"sequence": ["a"]}),
        truth=truth,
        frames=frames,
        detections=dets,
        timings=pd.DataFrame(columns=["detector", "sequence", "frame", "seconds"]),
        detectors={"d": {}},
        finished={"d": ["a"]},
        failures={},
        warnings={},
        examples={},
        options=MetricsOptions(match=MatchParams(min_target_px=min_target_px)),
        info={},
    )


def test_min_target_px_excuses_small_targets_in_the_counts_not_in_the_encounters():
    every, paper = score(_results(0.0)), score(_results(8.0))
    # Counts: every target counts (8 TP, 2 FN), or none does (the 5 px target is
    # don't care: its hits are ignored, the frames without detection are TN).
    assert every.counts[["tp", "fp", "fn", "tn"]].sum().tolist() == [8, 0, 2, 0]
    assert paper.counts[["tp", "fp", "fn", "tn"]].sum().tolist() == [0, 0, 0, 2]
    # Encounters: the same first stable detection (3 of 5 hits: frame 4) either way.
    pd.testing.assert_frame_equal(every.first, paper.first)
    assert every.first["detect_frame"].tolist() == [4]
    assert every.first["warning_s"].tolist() == [6.0]
    # Without the second matching, the excused hits would not count at all.
    pd.testing.assert_frame_equal(every.false_alarms, paper.false_alarms)


def test_the_colour_order_is_the_registrys_names_then_the_experiments_others():
    from detectors.registry import registry

    registered = sorted(registry.available())
    assert {"cmo-hmm", "frame-diff", "of-foe-dbscan"} <= set(registered)
    order = colour_order(["fusion", "zz-variant", "a-variant"])
    assert order == (*registered, "a-variant", "zz-variant")
    # The same order whichever detectors an experiment ran: each keeps its colour.
    assert colour_order(["cmo-hmm"]) == tuple(registered)


def test_a_levels_scores_are_the_hand_counted_ones():
    summary, pd_range = jitter_level_scores(handmade.results(), 0.5)
    (row,) = summary.to_dict("records")
    assert (row["level_px"], row["detector"]) == (0.5, "a")
    assert row["precision"] == pytest.approx(2 / 3) and row["recall"] == pytest.approx(1 / 2)
    assert row["f_score"] == pytest.approx(4 / 7)
    assert (row["encounters"], row["detected"]) == (1, 0)
    assert np.isnan(row["warning_s"])  # never stably detected
    assert set(pd_range["level_px"]) == {0.5}


def test_the_median_warning_time_of_a_level_is_its_detected_encounters():
    summary, pd_range = jitter_level_scores(handmade.approaching(), 2.0)
    assert summary.loc[0, "detected"] == 1
    assert summary.loc[0, "warning_s"] == pytest.approx(9.8)
    # Every frame hit: detection probability 1 in every range bin that has targets.
    assert (pd_range.loc[pd_range["targets"] > 0, "pd"] == 1.0).all()
    assert pd_range.loc[pd_range["targets"] > 0, "hits"].sum() == 4
