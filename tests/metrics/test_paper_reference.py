"""The vendored published numbers, checked against themselves.

Two questions about the paper's tables (Vera-Yanez et al. 2024) that only its
published percentages can answer:

1. Are the F-scores consistent with the precision and recall printed beside them?
2. Were the aggregate tables (2-6, 7, A2-A5) computed by *pooling* the counts of
   their cells (micro average) or by *averaging* the cells' percentages? The
   paper says "after calculating the averages for each block"; `metrics.protocol`
   pools. The counts are not published, so:

   A cell i with precision P_i, recall R_i and accuracy A_i is fixed, up to its size,
   by its number of true positives t_i >= 0:

       FP_i = a_i t_i,  FN_i = b_i t_i,  TN_i = c_i t_i
       with a_i = 1/P_i - 1,  b_i = 1/R_i - 1,  c_i = A_i (a_i + b_i) / (1 - A_i) - 1

   (from Eqs. 5-7). Pooling cells with weights t_i gives

       P = sum t / sum (1 + a) t,  R = sum t / sum (1 + b) t,
       Acc = sum (1 + c) t / sum (1 + a + b + c) t,

   so "the published aggregate is the pooled value within rounding" is a set of
   *linear* inequalities in t: a linear programme, feasible or not
   (`scipy.optimize.linprog`). A 3-cell aggregate (Table 3 pools 3 altitudes) has
   2 free weights against 3 constraints, so feasibility is a real test; the
   arithmetic mean is a single point, tested directly.

Tolerance: values are printed to 0.01 points; a pooled value (a weighted harmonic
mean) moves by at most the rows' half-unit (0.005) when they are rounded, and the
aggregate's own rounding adds 0.005; accuracy, through the TN reconstruction,
roughly doubles that. 0.02 points (0.0002 as a fraction) covers all of it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import linprog

from metrics.paper_tables import (
    PUBLISHED_IDS,
    REFERENCE_CSV,
    TABLE_LAYOUT,
    load_published,
    published,
    recompute_f_score,
)

TOL = 0.0002  # 0.02 percentage points, as a fraction


@pytest.fixture(scope="module")
def pub() -> pd.DataFrame:
    df = load_published()
    for c in ("precision", "recall", "accuracy", "f_score"):
        df[c] = df[c] / 100.0
    return df


def test_vendored_copy_has_every_table():
    df = load_published()
    assert sorted(df["table"].unique()) == sorted(TABLE_LAYOUT)
    assert len(df) == 2 * (36 + 12 + 3 + 3 + 4 + 3)
    sizes = df.groupby("table").size().to_dict()
    assert sizes["1"] == sizes["A1"] == 36
    assert sizes["3"] == sizes["7"] == 12
    assert REFERENCE_CSV.with_name("README.md").read_text().count("10.3390/s24103016") >= 1


def test_f_scores_recomputed_from_p_and_r(pub):
    f = recompute_f_score(pub["precision"], pub["recall"])
    off = (f - pub["f_score"]).abs()
    # Material inconsistencies (more than 1 point) are exactly the noted ones.
    material = pub[off > 0.01]
    assert material[["table", "group"]].values.tolist() == [["A3", "total"]]
    assert "F-score 84.09 disagrees" in material["note"].iloc[0]
    assert f[material.index[0]] == pytest.approx(0.7896, abs=5e-5)
    # Beyond rounding (2PR/(P+R) from P, R rounded to 0.01 is within 0.01 points of
    # the printed F), three more rows deviate by 0.06-0.15 points and are not noted:
    # Table 3 ocean-with-clear-sky close-in (69.77 vs 69.83), and Table A3 ocean and
    # mountains, whose F-scores (72.34, 86.09) are the means of the two Table A4 rows
    # of each terrain (70.35/74.34 and 88.10/84.09): averaged, not pooled, F-scores.
    beyond_rounding = pub[off > 0.0001]
    keys = [tuple(r) for r in beyond_rounding[["table", "environment", "scenario", "group"]].values]
    assert keys == [
        ("3", "ocean with clear sky", "close-in", ""),
        ("A3", "", "", "ocean"),
        ("A3", "", "", "mountains"),
        ("A3", "", "", "total"),
    ]
    a4 = pub[pub["table"] == "A4"].set_index("environment")["f_score"]
    a3 = pub[pub["table"] == "A3"].set_index("group")["f_score"]
    assert a3["ocean"] == pytest.approx(
        (a4["ocean with clouds"] + a4["ocean with clear sky"]) / 2, abs=5e-5
    )
    assert a3["mountains"] == pytest.approx(
        (a4["mountains with clear sky"] + a4["mountains with clouds"]) / 2, abs=5e-5
    )


def pooling_feasible(cells: pd.DataFrame, agg: pd.Series, tol: float = TOL) -> bool:
    """Whether some non-negative cell sizes pool ``cells`` into ``agg`` (P, R, Acc ± tol)."""
    p, r, a = (cells[c].to_numpy() for c in ("precision", "recall", "accuracy"))
    fa, fb = 1 / p - 1, 1 / r - 1
    fc = a * (fa + fb) / (1 - a) - 1
    n = len(cells)
    rows, bounds = [], []
    for value, num, den in (
        (agg["precision"], np.ones(n), 1 + fa),
        (agg["recall"], np.ones(n), 1 + fb),
        (agg["accuracy"], 1 + fc, 1 + fa + fb + fc),
    ):
        # lo <= num.t / den.t <= hi  <=>  (lo den - num).t <= 0  and  (num - hi den).t <= 0
        rows += [(value - tol) * den - num, num - (value + tol) * den]
        bounds += [0.0, 0.0]
    res = linprog(
        np.zeros(n), A_ub=np.array(rows), b_ub=bounds, A_eq=np.ones((1, n)), b_eq=[1.0],
        bounds=[(0, None)] * n, method="highs",
    )  # fmt: skip
    return res.status == 0


def mean_agrees(cells: pd.DataFrame, agg: pd.Series, tol: float = TOL) -> bool:
    """Whether ``agg`` is the arithmetic mean of the cells' P, R and Acc (± tol)."""
    mean = cells[["precision", "recall", "accuracy"]].mean()
    return bool((mean - agg[["precision", "recall", "accuracy"]].astype(float)).abs().max() <= tol)


def cells_of(base: pd.DataFrame, layout: str, agg: pd.Series) -> pd.DataFrame:
    """The rows of the detailed table that the aggregate row ``agg`` groups."""
    if layout == "2":
        return base[base["altitude"] == agg["altitude"]]
    if layout == "3":
        return base[
            (base["environment"] == agg["environment"]) & (base["scenario"] == agg["scenario"])
        ]
    if layout == "4":
        return (
            base
            if agg["group"] == "total"
            else base[base["environment"].str.startswith(agg["group"])]
        )
    if layout == "5":
        return base[base["environment"] == agg["environment"]]
    return base[base["scenario"] == agg["scenario"]]


def aggregate_rows(pub):
    """(table id, label, cells, aggregate row) of every aggregate row, from Table 1 / A1."""
    for ids in PUBLISHED_IDS.values():
        base = pub[pub["table"] == ids["1"]]
        for layout in ("2", "3", "4", "5", "6"):
            for _, agg in pub[pub["table"] == ids[layout]].iterrows():
                label = agg["environment"] or agg["scenario"] or agg["altitude"] or agg["group"]
                if layout == "3":
                    label = f"{agg['environment']} / {agg['scenario']}"
                yield ids[layout], label, cells_of(base, layout, agg), agg


def test_aggregates_agree_with_pooling_not_with_averaging(pub):
    rows = list(aggregate_rows(pub))
    assert len(rows) == 50
    not_pooled = [
        (tid, label) for tid, label, cells, agg in rows if not pooling_feasible(cells, agg)
    ]
    averaged = [(tid, label) for tid, label, cells, agg in rows if mean_agrees(cells, agg)]
    # 44 of the 50 aggregate rows are pooled values of their Table 1 / A1 cells. The six
    # that are not all involve a cell whose published numbers are inconsistent:
    assert not_pooled == [
        # noted: Table 3's recall 60.79 lies outside its three Table 1 rows (42-47) ...
        ("3", "ocean with clear sky / head-on"),
        # ... and Tables 5 and 6 pool that same wrong cell (see the next test).
        ("5", "ocean with clear sky"),
        ("6", "head-on"),
        # not noted in the csv: Table 7's mountains-with-clouds head-on row
        # (P 79.84, R 79.80) lies below all three of its Table A1 rows (P >= 91.18,
        # R >= 87.04), like the noted crossing row right after it;
        ("7", "mountains with clouds / head-on"),
        ("7", "mountains with clouds / crossing"),
        # and Table A4 pools those two wrong Table 7 rows.
        ("A4", "mountains with clouds"),
    ]
    # Only 3 of 50 rows equal the arithmetic mean of their cells, all of them 3-cell
    # rows whose cells are so alike that mean and pooled value coincide; every
    # aggregate of 9 or more cells (Tables 2, 4, 5, 6, A2-A5) rejects the mean.
    assert averaged == [
        ("3", "ocean with clear sky / crossing"),
        ("3", "mountains with clouds / crossing"),
        ("7", "mountains with clouds / close-in"),
    ]
    for tid, label, cells, agg in rows:
        if (tid, label) in averaged:
            assert pooling_feasible(cells, agg)


def test_tables_5_6_a4_a5_pool_tables_3_and_7_flaws_included(pub):
    # Pooled from the 3-cell rows of Table 3 (Table 7 for ref54) instead of Table 1,
    # every row of Tables 5, 6, A4 and A5 is consistent, including the three that
    # were not above: the authors pooled their Table 3 / 7, erroneous rows and all.
    for mid, ids in (("3", ("5", "6")), ("7", ("A4", "A5"))):
        base = pub[pub["table"] == mid]
        for tid in ids:
            layout = TABLE_LAYOUT[tid]
            for _, agg in pub[pub["table"] == tid].iterrows():
                assert pooling_feasible(cells_of(base, layout, agg), agg), (
                    tid,
                    agg["environment"],
                    agg["scenario"],
                )


def test_pooling_test_can_fail():
    # A control: two cells of P = R = Acc = 0.5 cannot pool into 0.9.
    cells = pd.DataFrame({"precision": [0.5, 0.5], "recall": [0.5, 0.5], "accuracy": [0.5, 0.5]})
    assert pooling_feasible(cells, pd.Series({"precision": 0.5, "recall": 0.5, "accuracy": 0.5}))
    assert not pooling_feasible(
        cells, pd.Series({"precision": 0.9, "recall": 0.5, "accuracy": 0.5})
    )


def test_published_layouts_are_complete():
    for tid in TABLE_LAYOUT:
        table = published(tid)
        assert not table[["Precision", "Recall", "Accuracy", "F-Score"]].isna().any().any(), tid
    assert published("4").index.tolist() == ["ocean", "mountains", "Total"]
    assert published("A5").index.tolist() == ["Close-in", "Head-on", "Crossing"]
    assert published("1").loc[("ocean with clouds", "head-on", "same"), "Recall"] == 37.10
