"""The paper's table layouts, the published numbers beside ours, the comparison table."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from metrics import scores
from metrics.paper_tables import (
    ALTITUDES,
    ENVIRONMENTS,
    SCENARIOS,
    comparison,
    environment_label,
    paper_table,
    paper_tables,
    published,
    published_vs_reproduced,
    table1,
    table4,
    table6,
)

GRID = list(itertools.product(("ocean", "mountains"), ("yes", "no"), SCENARIOS, ALTITUDES))


@pytest.fixture(scope="module")
def grid():
    """36 grid sequences + one without intruder; counts differ per sequence (seeded)."""
    rng = np.random.default_rng(7)
    meta_rows, count_rows = [], []
    for i, (env, clouds, scen, alt) in enumerate(GRID):
        seq = f"s{i:02d}"
        meta_rows.append(
            {
                "sequence": seq,
                "environment": env,
                "clouds": clouds,
                "scenario": scen,
                "altitude": alt,
            }
        )
        for f in range(4):
            tp, fp, fn = rng.integers(0, 5, size=3)
            count_rows.append(("flow", seq, f, tp, fp, fn, int(f == 3)))
            count_rows.append(("pf", seq, f, fn, tp, fp, 0))
    meta_rows.append(
        {
            "sequence": "none",
            "environment": "ocean",
            "clouds": "no",
            "scenario": "none",
            "altitude": "",
        }
    )
    count_rows.append(("flow", "none", 0, 0, 9, 0, 0))
    count_rows.append(("pf", "none", 0, 0, 9, 0, 0))
    counts = pd.DataFrame(
        count_rows, columns=["detector", "sequence", "frame", "tp", "fp", "fn", "tn"]
    )
    return counts, pd.DataFrame(meta_rows)


def test_environment_labels():
    assert environment_label("ocean", "yes") == "ocean with clouds"
    assert environment_label("mountains", "no") == "mountains with clear sky"
    with pytest.raises(ValueError, match="clouds must be 'no' or 'yes'"):
        environment_label("ocean", "maybe")


def test_table1_layout_and_cells(grid):
    counts, meta = grid
    t1 = table1(counts, meta, "flow")
    assert t1.index.names == ["Environment", "Airprox Scenario", "Obstacle Altitude"]
    assert list(t1.columns) == ["Precision", "Recall", "Accuracy", "F-Score"]
    assert len(t1) == 36
    assert t1.index[0] == ("ocean with clouds", "close-in", "higher")
    assert t1.index[-1] == ("mountains with clouds", "crossing", "lower")
    assert [e for e, _, _ in t1.index[::9]] == list(ENVIRONMENTS)
    # Each cell is its one sequence's pooled counts.
    seq = meta.set_index(["environment", "clouds", "scenario", "altitude"]).loc[
        ("mountains", "no", "head-on", "same"), "sequence"
    ]
    s = scores(counts[(counts["detector"] == "flow") & (counts["sequence"] == seq)])
    row = t1.loc[("mountains with clear sky", "head-on", "same")]
    assert row["Precision"] == pytest.approx(s["precision"], nan_ok=True)
    assert row["F-Score"] == pytest.approx(s["f_score"], nan_ok=True)


def test_aggregate_layouts_pool_their_cells(grid):
    counts, meta = grid
    flow = counts[(counts["detector"] == "flow") & (counts["sequence"] != "none")]
    t4 = table4(counts, meta, "flow", with_counts=True)
    assert t4.index.tolist() == ["ocean", "mountains", "Total"]
    total = scores(flow)
    assert t4.loc["Total", "Accuracy"] == pytest.approx(total["accuracy"])
    assert t4.loc["Total", "tp"] == total["tp"] and t4.loc["Total", "sequences"] == 36
    assert t4.loc["ocean", "tp"] + t4.loc["mountains", "tp"] == total["tp"]
    # The sequence without an intruder (9 FPs) is not in any paper table.
    assert t4.loc["Total", "fp"] == total["fp"]
    t6 = table6(counts, meta, "flow", with_counts=True)
    assert t6.index.tolist() == ["Close-in", "Head-on", "Crossing"]
    assert t6["tp"].sum() == total["tp"]
    tables = paper_tables(counts, meta, "flow")
    assert [len(tables[k]) for k in ("1", "2", "3", "4", "5", "6")] == [36, 3, 12, 3, 4, 3]
    altitude_same = flow[flow["sequence"].isin(meta.loc[meta["altitude"] == "same", "sequence"])]
    assert tables["2"].loc["same", "Recall"] == pytest.approx(scores(altitude_same)["recall"])


def test_missing_cells_are_nan_rows(grid):
    counts, meta = grid
    keep = meta.loc[meta["scenario"] != "crossing", "sequence"]
    t3 = paper_table("3", counts[counts["sequence"].isin(keep)], meta, "pf")
    assert len(t3) == 12
    assert t3.xs("crossing", level="Airprox Scenario").isna().all().all()
    assert t3.xs("head-on", level="Airprox Scenario").notna().any().any()


def test_bad_meta_is_named(grid):
    counts, meta = grid
    bad = meta.copy()
    bad.loc[3, "altitude"] = "up"
    with pytest.raises(
        ValueError, match=r"sequence 's03' \(scenario 'head-on'\): altitude 'up' is not one of"
    ):
        table1(counts, bad, "flow")
    bad = meta.copy()
    bad.loc[0, "environment"] = "desert"
    with pytest.raises(ValueError, match="sequence 's00': environment 'desert' is not one of"):
        table1(counts, bad, "flow")
    bad = meta.copy()
    bad.loc[0, "scenario"] = "overtaking"
    with pytest.raises(ValueError, match="scenario 'overtaking' is not one of"):
        table1(counts, bad, "flow")
    with pytest.raises(
        ValueError, match=r"no rows for detector 'nope' \(detectors: \['flow', 'pf'\]\)"
    ):
        table1(counts, meta, "nope")
    with pytest.raises(ValueError, match="unknown paper table layout '8'"):
        paper_table("8", counts, meta, "flow")


def test_published_vs_reproduced_in_percent():
    # Reproducing Table 7 with its own numbers (as fractions) gives zero differences.
    pub = published("7")
    ours = (pub[["Precision", "Recall", "Accuracy", "F-Score"]] / 100).copy()
    ours.attrs["layout"] = "3"
    side = published_vs_reproduced("7", ours, "pf")
    assert side[("Recall", "published")].iloc[0] == 67.64
    assert np.allclose(side.xs("difference", axis=1, level=1).to_numpy(dtype=float), 0)
    assert side.attrs["published_detector"] == "ref54" and side.attrs["detector"] == "pf"
    assert (
        "identical to the ocean-with-clear-sky"
        in side.loc[("mountains with clouds", "crossing"), ("note", "")]
    )
    # A reproduced value of 0.5 against 75.00 published is -25 points.
    ours.iloc[0, 0] = 0.5
    side = published_vs_reproduced("7", ours)
    assert side[("Precision", "difference")].iloc[0] == pytest.approx(50 - 67.34)


def test_published_vs_reproduced_checks_the_layout(grid):
    counts, meta = grid
    t1 = table1(counts, meta, "flow")
    with pytest.raises(
        ValueError, match="published table 7 has layout 3, but the reproduced table has layout 1"
    ):
        published_vs_reproduced("7", t1)
    side = published_vs_reproduced("A1", t1)
    assert side.shape == (36, 13)
    assert side.attrs["detector"] == "flow"
    with pytest.raises(ValueError, match="unknown published table '9'"):
        published("9")


def test_comparison_one_row_per_detector(grid):
    counts, _ = grid
    comp = comparison(counts)
    assert comp.index.tolist() == ["flow", "pf"]
    assert list(comp.columns[:4]) == ["precision", "recall", "accuracy", "f_score"]
    s = scores(counts[counts["detector"] == "pf"])
    assert comp.loc["pf", "f_score"] == pytest.approx(s["f_score"])
    assert comparison(counts, ["pf", "flow"]).index.tolist() == ["pf", "flow"]
    with pytest.raises(ValueError, match=r"no rows for detector\(s\) \['x'\]"):
        comparison(counts, ["x"])
    assert all(0 <= v <= 1 or math.isnan(v) for v in comp["precision"])
