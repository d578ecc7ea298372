"""The jitter study's tables and figures, on the hand-made results of `handmade`."""

import numpy as np
import pandas as pd

from experiments.scoring import jitter_scores
from reports.jitter import figures, write_study
from tests.reports import handmade


def _summary() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "level_px": [2.0, 0.0, 1.0, 0.0],
            "detector": ["a", "a", "a", "b"],
            "f_score": [0.2, 0.8, 0.5, 0.6],
            "warning_s": [1.0, 9.0, 5.0, np.nan],
        }
    )


def test_figures_plot_each_detector_against_the_jitter_in_increasing_order():
    named = dict(figures(_summary(), pd.DataFrame()))
    assert list(named) == ["jitter_f_score", "jitter_warning_s"]  # no range table: no third
    a, b = named["jitter_f_score"].axes[0].lines
    assert (a.get_label(), b.get_label()) == ("a", "b")
    np.testing.assert_allclose(a.get_xdata(), [0.0, 1.0, 2.0])
    np.testing.assert_allclose(a.get_ydata(), [0.8, 0.5, 0.2])
    a_warn, _ = named["jitter_warning_s"].axes[0].lines
    np.testing.assert_allclose(a_warn.get_ydata(), [9.0, 5.0, 1.0])


def test_the_range_figure_draws_an_open_last_bin_at_a_quarter_past_its_start():
    pd_range = pd.DataFrame(
        {
            "level_px": [0.0, 0.0],
            "detector": ["a", "a"],
            "lo": [0.0, 400.0],
            "hi": [400.0, np.inf],
            "pd": [0.9, 0.3],
        }
    )
    named = dict(figures(_summary(), pd_range))
    (line,) = named["jitter_pd_range"].axes[0].lines
    np.testing.assert_allclose(line.get_xdata(), [200.0, 500.0])  # (400 + 1.5 * 400) / 2
    np.testing.assert_allclose(line.get_ydata(), [0.9, 0.3])
    assert line.get_label() == "0 px"


def test_the_study_writes_one_summary_row_per_level_and_detector(tmp_path):
    levels = [(0.0, handmade.approaching()), (1.5, handmade.results())]
    written = write_study(*jitter_scores(levels), tmp_path, pdf=False)
    assert [p.name for p in written] == ["jitter_summary.csv", "jitter_pd_range.csv"]
    summary = pd.read_csv(written[0])
    assert summary[["level_px", "detector", "detected"]].values.tolist() == [
        [0.0, "a", 1],
        [1.5, "a", 0],
    ]
