"""DAA report helpers: threshold wording and the SOC figure's log axis."""

import math

import numpy as np
import pandas as pd

from reports.daa_report import _threshold_text, soc_figure


def test_threshold_wording():
    values = pd.Series([-math.inf, math.inf, 0.5, float(np.nextafter(0.6, 1.0))])
    assert _threshold_text(values).tolist() == ["all kept", "none kept", ">= 0.5", "> 0.6"]


def test_soc_figure_puts_zero_rates_on_the_log_axis():
    soc = pd.DataFrame(
        {
            "detector": ["a", "a", "b"],
            "threshold": [-math.inf, 0.7, -math.inf],
            "operating": [False, True, True],
            "false_tracks": [4, 0, 0],
            "false_tracks_per_hour": [8.0, 0.0, 0.0],
            "aot_edr": [0.5, 0.25, 1.0],
            "median_warning_s": [10.0, 6.0, np.nan],
            "distinct_scores": [10, 10, 1],
        }
    )
    fig = soc_figure(soc, {"a": 0.5, "b": 0.5}, 0.5, reaction_time_s=10.0)
    ax_edr, _ = fig.axes
    markers = [line for line in ax_edr.lines if line.get_marker() == "o"]
    xs = np.concatenate([line.get_xdata() for line in markers if len(line.get_xdata())])
    # Zero false tracks in 0.5 h are drawn at 0.5 / 0.5 h = 1 per hour, never at 0.
    assert xs.min() == 1.0 and ax_edr.get_xscale() == "log"
    labels = [t.get_text() for t in ax_edr.get_legend().get_texts()]
    assert any("one point" in label for label in labels)
    # The reaction-time line is the config's, not a constant.
    _, ax_warn = fig.axes
    assert any(list(line.get_ydata()) == [10.0, 10.0] for line in ax_warn.lines)
