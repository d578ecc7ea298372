"""The verdict sentences are generated from the numbers: known numbers, known sentences."""

import numpy as np
import pandas as pd
import pytest

from reports.verdict import VERDICT_COLUMNS, verdict_cells, verdict_frame, verdict_lines


def _frame(rows):
    return pd.DataFrame(rows, columns=["detector", *VERDICT_COLUMNS]).set_index("detector")


def test_known_numbers_give_known_sentences():
    frame = _frame(
        [
            # detector, F, FA/h, encounters, in time, median warning s, median range m
            ("a", 0.513, 21547.0, 36, 9, 11.0, 385.0),
            ("b", 0.316, 49370.0, 36, 0, 6.0, 250.0),
            ("c", 0.014, 441505.0, 36, 0, 5.1, 200.0),
            ("d", 0.251, 8293.0, 36, 0, 3.7, 150.0),
        ]
    )
    assert verdict_lines(frame, 12.5) == {
        "a": "a: wins on highest F-score (51.3 %), most encounters warned in time (9 of 36), "
        "longest median warning (11.0 s), farthest median first detection (385 m); fails on "
        "none.",
        "b": "b: wins on no measure; fails on no encounter warned 12.5 s ahead.",
        "c": "c: wins on no measure; fails on lowest F-score (1.4 %), most false alarms "
        "(441,505 / h), no encounter warned 12.5 s ahead.",
        "d": "d: wins on fewest false alarms (8,293 / h); fails on shortest median warning "
        "(3.7 s), nearest median first detection (150 m), no encounter warned 12.5 s ahead.",
    }


def test_ties_share_the_win_and_equal_values_decide_nothing():
    frame = _frame(
        [
            ("a", 0.5, 100.0, 10, 2, 5.0, 300.0),
            ("b", 0.5, 200.0, 10, 2, 5.0, 300.0),
        ]
    )
    lines = verdict_lines(frame, 10)
    assert lines["a"] == "a: wins on fewest false alarms (100 / h); fails on none."
    assert lines["b"] == "b: wins on no measure; fails on most false alarms (200 / h)."


def test_the_reaction_time_comes_from_the_caller_and_unknown_values_are_skipped():
    frame = _frame(
        [
            ("a", 0.6, 10.0, 5, np.nan, np.nan, np.nan),
            ("b", 0.4, 20.0, 5, np.nan, np.nan, np.nan),
        ]
    )
    lines = verdict_lines(frame, 8.0)
    assert lines == {
        "a": "a: wins on highest F-score (60.0 %), fewest false alarms (10 / h); fails on none.",
        "b": "b: wins on no measure; fails on lowest F-score (40.0 %), most false alarms (20 / h).",
    }
    frame.loc["b", "in_time"] = 0
    assert verdict_lines(frame, 8.0)["b"].endswith("no encounter warned 8 s ahead.")
    # Without range data the table says so instead of 0.
    cells = dict((h, c) for h, c, _ in verdict_cells(frame))
    assert cells["median first detection (m)"] == ["no range data", "no range data"]
    assert cells["warned in time"] == ["no range data", "0 of 5"]


def test_a_single_detector_wins_and_fails_on_nothing_relative():
    frame = _frame([("a", 0.6, 10.0, 5, 0, 1.0, 100.0)])
    assert verdict_lines(frame, 12.5) == {
        "a": "a: wins on no measure; fails on no encounter warned 12.5 s ahead."
    }


def test_a_verdict_table_without_a_column_is_an_error():
    with pytest.raises(ValueError, match=r"misses the column\(s\) \['in_time'\]"):
        verdict_lines(_frame([("a", 0.6, 10.0, 5, 0, 1.0, 1.0)]).drop(columns="in_time"), 12.5)


def test_verdict_frame_from_comparison_and_first_detections():
    comparison = pd.DataFrame(
        {"f_score": [0.5, 0.25], "false_alarms_per_hour": [10.0, 20.0]},
        index=pd.Index(["a", "b"], name="detector"),
    )
    first = pd.DataFrame(
        {
            "detector": ["a", "a", "b", "b"],
            "target": [0, 0, 0, 0],
            "in_time": pd.array([True, False, pd.NA, False], dtype="boolean"),
            "warning_s": [14.0, 2.0, np.nan, np.nan],
            "detect_range_m": [500.0, 100.0, np.nan, np.nan],
        }
    )
    frame = verdict_frame(comparison, first, has_range=True, has_ttc=True)
    assert frame.loc["a"].tolist() == [0.5, 10.0, 2, 1.0, 8.0, 300.0]
    assert frame.loc["b", "in_time"] == 0 and np.isnan(frame.loc["b", "median_warning_s"])
    blind = verdict_frame(comparison, first, has_range=False, has_ttc=False)
    assert blind[["in_time", "median_warning_s", "median_detect_range_m"]].isna().all().all()
