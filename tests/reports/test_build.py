"""The report's tables and texts from a hand-made `Results` with known counts
(`tests.reports.handmade`: detector ``a`` with TP = 2, FP = 1, FN = 2 on four
frames; detector ``b`` finished nothing)."""

import numpy as np
import pytest

from experiments.scoring import score
from metrics.encounters import EncounterMetricsParams
from reports import build
from reports.verdict import NO_RANGE
from tests.reports import handmade


def test_only_detectors_with_a_finished_sequence_are_reported():
    assert handmade.results().detector_names == ["a"]
    assert not handmade.results().is_paper_grid()


def test_the_comparison_has_the_hand_counted_scores_and_false_alarms_per_hour():
    results = handmade.results()
    table = build.comparison_table(results, score(results))
    row = table.frame.loc["a"]
    assert list(table.frame.index) == ["a"]
    assert (row["tp"], row["fp"], row["fn"], row["tn"]) == (2, 1, 2, 0)
    assert row["precision"] == pytest.approx(2 / 3)
    assert row["recall"] == pytest.approx(1 / 2)
    assert row["f_score"] == pytest.approx(4 / 7)  # 2PR / (P + R)
    assert row["accuracy"] == pytest.approx(2 / 5)
    assert row["sequences"] == 1
    # One false alarm in 0.4 s of footage (4 frames at 10 frames/s).
    assert row["false_alarms_per_hour"] == pytest.approx(3600 / 0.4)
    assert "Matching: paper rule" in table.caption


def test_timing_is_per_finished_detector_in_milliseconds():
    timing = build.timing_frame(handmade.results())
    assert timing["detector"].tolist() == ["a"]
    row = timing.iloc[0]
    assert row["frames"] == 4
    assert row["ms_per_frame"] == pytest.approx(25.0)  # mean of 10, 20, 30, 40 ms
    assert row["median_ms"] == pytest.approx(25.0)
    assert row["p95_ms"] == pytest.approx(38.5)  # linear interpolation: 30 + 0.85 * 10
    assert row["frames_per_s"] == pytest.approx(40.0)


def test_timing_of_a_detector_with_no_timed_frame_is_nan_not_an_error():
    timing = build.timing_frame(handmade.results(timings=handmade.results().timings.iloc[:0]))
    row = timing.iloc[0]
    assert row["frames"] == 0 and np.isnan(row["ms_per_frame"]) and np.isnan(row["frames_per_s"])


def test_the_details_page_lists_every_detector_the_first_line_of_each_failure_and_warnings():
    assert build.details_lines(handmade.results()) == [
        "Detectors (source, parameters hash, sequences finished):",
        "    a: builtin, parameters abc123, 1 of 1 sequences",
        "    b: plugin b-pkg, parameters def456, 0 of 1 sequences",
        "",
        "Failures (1; tracebacks in manifest.json):",
        "    b/s: ValueError: boom",
        "",
        "Data warnings: 2 (listed in manifest.json)",
    ]
    clean = build.details_lines(handmade.results(failures={}, warnings={}))
    assert clean == build.details_lines(handmade.results())[:3]


def test_the_facts_state_the_run_and_the_configs_reaction_time():
    results = handmade.results()
    first, rule, encounters = build.facts(results)
    assert first.startswith(
        "Experiment tiny: 1 detectors on dataset synthetic, 1 sequences, 4 frames"
    )
    assert "seed 3, code c0ffee." in first
    assert rule == f"Matching: {results.options.match.describe()}."
    assert "at least 12.5 s (the config's reaction_time_s)" in encounters
    assert encounters.endswith("This footage has no range data, so no warning times.")


def test_non_grid_data_gets_group_tables_and_no_published_comparison():
    results = handmade.results()
    names = [t.name for t in build.all_tables(results, score(results))]
    assert names[:2] == ["comparison", "a/by_motion"]
    assert not any(n.startswith("published/") or "/table" in n for n in names)
    assert "timing" in names and len(names) == len(set(names))


def test_without_ranges_in_time_is_unknown_not_no():
    results = handmade.results()
    encounters, summary = build.encounter_tables(results, score(results))[:2]
    assert (encounters.name, summary.name) == ("encounters", "encounter_summary")
    (row,) = encounters.frame.to_dict("records")
    assert not bool(row["detected"])  # 2 hits: fewer than the 3 of a stable detection
    assert row["in_time"] == NO_RANGE
    assert summary.frame.loc["a", "in_time"] == NO_RANGE
    assert summary.frame.loc["a", "encounters"] == 1 and summary.frame.loc["a", "detected"] == 0


def test_the_first_stable_detection_and_its_warning_time_are_the_hand_worked_ones():
    results = handmade.approaching()
    encounters, summary = build.encounter_tables(results, score(results))[:2]
    (row,) = encounters.frame.to_dict("records")
    assert bool(row["detected"])
    assert row["detect_t"] == pytest.approx(0.2)
    assert row["detect_range_m"] == pytest.approx(900.0)
    assert row["detect_size_px"] == pytest.approx(20.0)
    assert row["warning_s"] == pytest.approx(9.8)
    assert not bool(row["in_time"])  # 9.8 s < the default 12.5 s reaction time
    assert row["min_range_m"] == pytest.approx(850.0)
    assert summary.frame.loc["a", "detected"] == 1 and summary.frame.loc["a", "in_time"] == 0
    assert summary.frame.loc["a", "median_warning_s"] == pytest.approx(9.8)


def test_the_configs_reaction_time_decides_in_time_and_is_drawn_in_the_figure():
    results = handmade.approaching(encounter=EncounterMetricsParams(reaction_time_s=5.0))
    scored = score(results)
    encounters, summary = build.encounter_tables(results, scored)[:2]
    assert bool(encounters.frame.loc[0, "in_time"]) and summary.frame.loc["a", "in_time"] == 1
    assert "in time if >= 5 s" in encounters.caption
    figures = dict(build.all_figures(results, scored))
    assert "warning_times" in figures
    (reaction,) = figures["warning_times"].axes[0].lines
    assert list(reaction.get_ydata()) == [5.0, 5.0]
