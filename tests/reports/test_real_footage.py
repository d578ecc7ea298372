"""The per-clip summary of the real-footage tables, on a hand-made clip table."""

import numpy as np
import pandas as pd

from reports.real_footage import summary_frame
from reports.table_files import Table, formatted


def _clips() -> pd.DataFrame:
    rows = [
        # detector, clip, label, tp, fn, f_score, false alarms per hour
        ("b", "V_AIRPLANE_1", "airplane", 8, 2, 0.8, 12.0),
        ("b", "V_BIRD_1", "bird", 0, 0, np.nan, 30.0),
        ("b", "V_HELICOPTER_1", "helicopter", 5, 5, 0.5, 6.0),
        ("a", "V_AIRPLANE_1", "airplane", 10, 0, 1.0, 0.0),
        ("a", "V_BIRD_1", "bird", 0, 0, np.nan, 60.0),
        ("a", "V_HELICOPTER_1", "helicopter", 0, 10, 0.0, 3.0),
    ]
    columns = ["detector", "clip", "label", "tp", "fn", "f_score", "false_alarms_per_hour"]
    return pd.DataFrame(rows, columns=columns)


def test_summary_has_f_for_clips_with_targets_and_fa_per_hour_for_bird_and_helicopter():
    summary = summary_frame(_clips())
    assert summary.index.name == "detector" and list(summary.index) == ["a", "b"]
    assert list(summary.columns) == [
        "F V_AIRPLANE_1",
        "F V_HELICOPTER_1",
        "FA/h V_BIRD_1",
        "FA/h V_HELICOPTER_1",
    ]
    assert summary.loc["a"].tolist() == [1.0, 0.0, 60.0, 3.0]
    assert summary.loc["b"].tolist() == [0.8, 0.5, 30.0, 6.0]


def test_a_clip_without_targets_gets_no_f_score_column():
    clips = _clips()
    clips = clips[clips["clip"] != "V_HELICOPTER_1"]
    summary = summary_frame(clips)
    assert list(summary.columns) == ["F V_AIRPLANE_1", "FA/h V_BIRD_1"]


def test_the_summary_shows_f_scores_as_percentages_and_false_alarms_per_hour_as_numbers():
    summary = summary_frame(_clips())
    fractions = frozenset(c for c in summary.columns if c.startswith("F "))
    cells = formatted(Table("clip_summary", "c", summary, fraction_columns=fractions))
    assert cells.iloc[1].tolist() == ["b", "80.00%", "50.00%", "30.00", "6.00"]
