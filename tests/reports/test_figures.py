"""The report's figures, read back from their artists (nothing is rendered to a file)."""

import numpy as np
import pandas as pd
from matplotlib.collections import LineCollection, PathCollection

from reports.figures import (
    PALETTE,
    binned,
    colours,
    curves,
    example_frames,
    grouped_bars,
    precision_recall,
    warning_times,
)


def test_colours_follow_sorted_names_whatever_the_order_given():
    assert colours(["b", "a"]) == colours(["a", "b"])
    assert colours(["a", "b"])["a"] != colours(["a", "b"])["b"]


def test_a_detectors_colour_is_its_place_in_the_order_whichever_others_are_drawn():
    order = ["a", "b", "c"]
    assert colours(["a", "b", "c"], order) == {"a": PALETTE[0], "b": PALETTE[1], "c": PALETTE[2]}
    # A figure without "a" (it finished no sequence with ranges, say) keeps b's and c's.
    assert colours(["b", "c"], order) == {"b": PALETTE[1], "c": PALETTE[2]}
    assert colours(["c"], order) == {"c": PALETTE[2]}
    # Names outside the order (a variant) come after it, sorted.
    assert colours(["z-variant", "b"], order) == {"b": PALETTE[1], "z-variant": PALETTE[3]}
    # Twenty distinct colours before one repeats.
    assert len(set(PALETTE)) == 20
    assert colours(["x"], [f"d{i:02d}" for i in range(20)] + ["x"])["x"] == PALETTE[0]


def test_a_figure_lacking_a_detector_draws_the_others_in_their_report_colours():
    order = ["a", "b"]
    frame = pd.DataFrame({"detector": ["b"], "env": ["ocean"], "recall": [0.5]})
    ax = grouped_bars(frame, "env", "recall", "Recall", "recall (%)", colours(["b"], order)).axes[0]
    (bars,) = ax.containers
    assert bars.patches[0].get_facecolor() == PALETTE[1]  # b's colour, not a's first one


def test_grouped_bars_are_percentages_per_group_in_first_seen_order_with_gaps_as_nan():
    frame = pd.DataFrame(
        {
            "detector": ["b", "a", "a"],
            "env": ["ocean", "ocean", "mountains"],
            "recall": [0.5, 0.25, 1.0],
        }
    )
    ax = grouped_bars(frame, "env", "recall", "Recall", "recall (%)").axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["ocean", "mountains"]
    bars = {c.get_label(): c.patches for c in ax.containers}
    assert list(bars) == ["a", "b"]  # detectors sorted
    assert [p.get_height() for p in bars["a"]] == [25.0, 100.0]
    assert bars["b"][0].get_height() == 50.0 and np.isnan(bars["b"][1].get_height())
    # Side by side around each group's tick: a left of b, 0.4 wide each.
    centres = {d: [p.get_x() + p.get_width() / 2 for p in ps] for d, ps in bars.items()}
    np.testing.assert_allclose(centres["a"], [-0.2, 0.8])
    np.testing.assert_allclose(centres["b"], [0.2, 1.2])
    assert ax.get_ylim() == (0.0, 100.0) and ax.get_ylabel() == "recall (%)"
    # The bar colours are the detectors' fixed colours.
    assert bars["b"][0].get_facecolor() == colours(["a", "b"])["b"]


def test_curves_scale_only_the_fraction_axes():
    frame = pd.DataFrame({"detector": ["a", "a"], "range_m": [100.0, 200.0], "pd": [0.1, 0.9]})
    ax = curves(frame, "range_m", "pd", "Pd", "range (m)", "Pd (%)").axes[0]
    (line,) = ax.lines
    np.testing.assert_allclose(line.get_xdata(), [100.0, 200.0])
    np.testing.assert_allclose(line.get_ydata(), [10.0, 90.0])
    assert ax.get_ylim() == (0.0, 100.0)


def test_an_empty_curve_frame_gives_an_empty_figure_without_a_legend():
    frame = pd.DataFrame({"detector": [], "recall": [], "precision": []})
    ax = precision_recall(frame).axes[0]
    assert len(ax.lines) == 0 and ax.get_legend() is None


def test_precision_recall_is_drawn_in_order_of_recall():
    frame = pd.DataFrame(
        {"detector": ["a", "a", "a"], "recall": [0.9, 0.1, 0.5], "precision": [0.2, 1.0, 0.6]}
    )
    (line,) = precision_recall(frame).axes[0].lines
    np.testing.assert_allclose(line.get_xdata(), [10.0, 50.0, 90.0])
    np.testing.assert_allclose(line.get_ydata(), [100.0, 60.0, 20.0])


def test_binned_keeps_the_bin_order_and_leaves_a_missing_bin_as_a_gap():
    frame = pd.DataFrame(
        {
            "detector": ["a", "a", "b", "b", "b"],
            "bin": ["far", "near", "far", "mid", "near"],
            "pd": [0.2, 0.8, 0.1, 0.5, 1.0],
        }
    )
    ax = binned(frame, "bin", "pd", "Pd", "range", "Pd (%)").axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["far", "near", "mid"]
    a, b = ax.lines
    np.testing.assert_allclose(a.get_ydata(), [20.0, 80.0, np.nan])
    np.testing.assert_allclose(b.get_ydata(), [10.0, 100.0, 50.0])


def test_warning_times_count_the_misses_and_mark_the_median_and_the_reaction_time():
    frame = pd.DataFrame(
        {"detector": ["b", "a", "a", "a"], "warning_s": [np.nan, 10.0, np.nan, 20.0]}
    )
    ax = warning_times(frame, reaction_time_s=7.5).axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert texts == ["missed 1/3", "missed 1/1", "7.5 s pilot reaction time"]
    (reaction,) = ax.lines
    assert list(reaction.get_ydata()) == [7.5, 7.5]
    (median,) = [c for c in ax.collections if isinstance(c, LineCollection)]
    np.testing.assert_allclose(median.get_segments()[0][:, 1], [15.0, 15.0])  # a's median
    dots = [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    np.testing.assert_allclose(np.sort(dots[0][:, 1]), [10.0, 20.0])  # a's two warnings
    assert abs(dots[0][:, 0]).max() <= 0.15  # jittered around a's slot only
    assert len(dots[1]) == 0  # b was never detected


def test_example_frames_outline_truth_and_each_detection_in_its_detectors_colour():
    image = np.zeros((20, 30, 3), np.uint8)
    truth = pd.DataFrame({"x0": [1.0], "y0": [2.0], "x1": [5.0], "y1": [8.0]})
    dets = pd.DataFrame(
        {
            "detector": ["a", "zz"],
            "x0": [3.0, 0.0],
            "y0": [3.0, 0.0],
            "x1": [4.0, 2.0],
            "y1": [6.0, 2.0],
        }
    )
    palette = {"a": (0.0, 0.0, 1.0, 1.0)}
    fig = example_frames(
        [("s / 3", image, truth, dets), ("s / 4", image, truth, dets[:0])], palette
    )
    first, second = fig.axes[:2]
    assert first.get_title() == "s / 3" and second.get_title() == "s / 4"
    boxes = [(p.get_xy(), p.get_width(), p.get_height(), p.get_edgecolor()) for p in first.patches]
    assert boxes[0][:3] == ((1.0, 2.0), 4.0, 6.0)  # truth first, white
    assert boxes[0][3] == (1.0, 1.0, 1.0, 1.0)
    assert boxes[1] == ((3.0, 3.0), 1.0, 3.0, (0.0, 0.0, 1.0, 1.0))
    assert boxes[2][3] == (1.0, 0.0, 0.0, 1.0)  # a detector without a colour: red
    assert len(second.patches) == 1
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["truth", "a"]
