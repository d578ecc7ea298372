"""The reference paper's tables, for any detector, and its published numbers.

Vera-Yanez et al. (Sensors 2024, 24(10), 3016) report their detector in Table 1
(environment x airprox scenario x obstacle altitude) and its groupings, Tables 2-6,
and the particle-filter method of their ref. [54] in the same layouts: Table A1
(= layout 1), A2 (= 2), Table 7 (= 3), A3 (= 4), A4 (= 5), A5 (= 6).

=======  =====================================================  ==========  =======
layout   rows                                                   vera2024    ref54
=======  =====================================================  ==========  =======
``1``    environment x scenario x altitude (36 rows)            Table 1     A1
``2``    obstacle altitude                                      Table 2     A2
``3``    environment x scenario                                 Table 3     Table 7
``4``    ocean / mountains / Total                              Table 4     A3
``5``    environment (with cloud cover)                         Table 5     A4
``6``    airprox scenario                                       Table 6     A5
=======  =====================================================  ==========  =======

Every table pools the counts of its cells' sequences (micro average, as the paper
did: see `metrics.protocol`). The tables cover the paper's grid only: sequences whose
``scenario`` is one of close-in, head-on, crossing (a sequence with no intruder,
``scenario = none``, and the overtaking reading of close-in, ``close-in-overtaking``,
have no row in the paper). A cell without sequences is a row of
NaN, so the layout is always the paper's.

Values in the tables this module builds are fractions in [0, 1]; the paper prints
percent, and `published` returns its numbers in percent. `published_vs_reproduced`
puts both in percent side by side.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from metrics.protocol import COUNT_NAMES, SCORE_NAMES, grouped, scores_from_counts
from metrics.validation import validate_counts, validate_meta

REFERENCE_CSV = Path(__file__).parent / "reference" / "paper_tables.csv"

ENVIRONMENTS: tuple[str, ...] = (
    "ocean with clouds",
    "ocean with clear sky",
    "mountains with clear sky",
    "mountains with clouds",
)
SCENARIOS: tuple[str, ...] = ("close-in", "head-on", "crossing")
#: Scenarios of the simulator that have no row in the paper's tables: no intruder,
#: and the second reading of close-in (the intruder overtaking the ownship).
OTHER_SCENARIOS: tuple[str, ...] = ("none", "close-in-overtaking")
ALTITUDES: tuple[str, ...] = ("higher", "same", "lower")
TERRAINS: tuple[str, ...] = ("ocean", "mountains")
META_VALUES: dict[str, tuple[str, ...]] = {
    "environment": TERRAINS,
    "clouds": ("no", "yes"),
}

#: The paper's column headers, in order, for our score names.
COLUMNS: dict[str, str] = {
    "precision": "Precision",
    "recall": "Recall",
    "accuracy": "Accuracy",
    "f_score": "F-Score",
}
ENV, SCEN, ALT = "Environment", "Airprox Scenario", "Obstacle Altitude"
#: How Tables 4 and 6 (and A3, A5) print their row labels.
TOTAL = "Total"
SCENARIO_TITLES: dict[str, str] = {s: s[0].upper() + s[1:] for s in SCENARIOS}

LAYOUTS: tuple[str, ...] = ("1", "2", "3", "4", "5", "6")
#: Published table id of each layout, per published detector.
PUBLISHED_IDS: dict[str, dict[str, str]] = {
    "vera2024": {layout: layout for layout in LAYOUTS},
    "ref54": {"1": "A1", "2": "A2", "3": "7", "4": "A3", "5": "A4", "6": "A5"},
}
#: Layout of each published table id.
TABLE_LAYOUT: dict[str, str] = {
    tid: layout for ids in PUBLISHED_IDS.values() for layout, tid in ids.items()
}
TABLE_DETECTOR: dict[str, str] = {
    tid: det for det, ids in PUBLISHED_IDS.items() for tid in ids.values()
}


def environment_label(environment: str, clouds: str) -> str:
    """The paper's environment label: ``("ocean", "yes")`` -> ``"ocean with clouds"``."""
    if environment not in TERRAINS:
        raise ValueError(f"environment must be one of {TERRAINS}, got {environment!r}")
    if clouds not in ("no", "yes"):
        raise ValueError(f"clouds must be 'no' or 'yes', got {clouds!r}")
    return f"{environment} with {'clouds' if clouds == 'yes' else 'clear sky'}"


def paper_meta(meta: pd.DataFrame, sequences: list[str]) -> pd.DataFrame:
    """The meta rows of ``sequences`` with the paper's grouping columns.

    Returns a table indexed by sequence with ``terrain`` (ocean/mountains),
    ``env`` (the paper's environment label), ``scenario`` and ``altitude``, keeping only
    the sequences of the paper's grid (scenario close-in, head-on or crossing).

    Raises
    ------
    ValueError
        A sequence without meta row, or an environment / clouds / altitude value
        outside the simulator's vocabulary (naming the sequence and the valid values).
    """
    m = validate_meta(meta, sequences, ["environment", "clouds", "scenario"])
    m = m.loc[sorted(set(sequences))]
    rows = {}
    for seq, row in m.iterrows():
        scenario = str(row["scenario"])
        if scenario not in SCENARIOS:
            if scenario in OTHER_SCENARIOS:
                continue
            raise ValueError(
                f"meta: sequence {seq!r}: scenario {scenario!r} is not one of "
                f"{(*SCENARIOS, *OTHER_SCENARIOS)}"
            )
        for column, valid in META_VALUES.items():
            if row[column] not in valid:
                raise ValueError(
                    f"meta: sequence {seq!r}: {column} {row[column]!r} is not one of {valid}"
                )
        altitude = row.get("altitude", None)
        if altitude not in ALTITUDES:
            raise ValueError(
                f"meta: sequence {seq!r} (scenario {scenario!r}): altitude {altitude!r} is "
                f"not one of {ALTITUDES}"
            )
        rows[seq] = {
            "terrain": row["environment"],
            "env": environment_label(row["environment"], row["clouds"]),
            "scenario": scenario,
            "altitude": altitude,
        }
    out = pd.DataFrame.from_dict(
        rows, orient="index", columns=["terrain", "env", "scenario", "altitude"]
    )
    out.index.name = "sequence"
    return out.reset_index()


def _layout_index(layout: str) -> pd.Index:
    if layout == "1":
        return pd.MultiIndex.from_product(
            [ENVIRONMENTS, SCENARIOS, ALTITUDES], names=[ENV, SCEN, ALT]
        )
    if layout == "2":
        return pd.Index(ALTITUDES, name=ALT)
    if layout == "3":
        return pd.MultiIndex.from_product([ENVIRONMENTS, SCENARIOS], names=[ENV, SCEN])
    if layout == "4":
        return pd.Index([*TERRAINS, TOTAL], name=ENV)
    if layout == "5":
        return pd.Index(ENVIRONMENTS, name=ENV)
    if layout == "6":
        return pd.Index([SCENARIO_TITLES[s] for s in SCENARIOS], name=SCEN)
    raise ValueError(f"unknown paper table layout {layout!r}; choose from {LAYOUTS}")


_GROUP_KEYS: dict[str, list[str]] = {
    "1": ["env", "scenario", "altitude"],
    "2": ["altitude"],
    "3": ["env", "scenario"],
    "4": ["terrain"],
    "5": ["env"],
    "6": ["scenario"],
}


def paper_table(
    layout: str,
    counts: pd.DataFrame,
    meta: pd.DataFrame,
    detector: str,
    *,
    with_counts: bool = False,
) -> pd.DataFrame:
    """One detector's scores in the layout of one of the paper's tables.

    Parameters
    ----------
    layout : {"1", "2", "3", "4", "5", "6"}
        The paper's table number for its own detector (module docstring); "3" is also
        the layout of Table 7, "1" of A1 and so on.
    counts : pandas.DataFrame
        From `metrics.counting.count_frames` (may hold several detectors).
    meta : pandas.DataFrame
        One row per sequence with ``environment, clouds, scenario, altitude``.
    detector : str
        Which detector of ``counts``.
    with_counts : bool
        Add the pooled ``tp, fp, fn, tn`` and the number of ``sequences`` per row.

    Returns
    -------
    pandas.DataFrame
        Index as in the paper (names "Environment", "Airprox Scenario", "Obstacle
        Altitude"), columns "Precision", "Recall", "Accuracy", "F-Score" as fractions.
    """
    index = _layout_index(layout)
    counts = validate_counts(counts)
    mine = counts[counts["detector"] == detector]
    if mine.empty:
        known = sorted(counts["detector"].unique())
        raise ValueError(f"counts have no rows for detector {detector!r} (detectors: {known})")
    pm = paper_meta(meta, sorted(mine["sequence"].astype(str).unique()))
    mine = mine[mine["sequence"].isin(pm["sequence"])]
    keys = _GROUP_KEYS[layout]
    g = grouped(mine, pm, keys).droplevel("detector")
    if layout == "4":
        total = mine[list(COUNT_NAMES)].sum()
        s = scores_from_counts(*(total[c] for c in COUNT_NAMES))
        g.loc[TOTAL] = pd.Series(
            {
                "sequences": mine["sequence"].nunique(),
                "frames": len(mine),
                **total.to_dict(),
                **{k: float(v) for k, v in s.items()},
            }
        )
    if layout == "6":
        g = g.rename(index=SCENARIO_TITLES)
    g = g.reindex(index)
    out = g[list(SCORE_NAMES)].rename(columns=COLUMNS)
    if with_counts:
        extra = g[["sequences", *COUNT_NAMES]].fillna(0).astype("int64")
        out = out.join(extra)
    out.attrs.update({"layout": layout, "detector": detector})
    return out


def _layout_function(layout: str, title: str) -> Callable[..., pd.DataFrame]:
    def table(
        counts: pd.DataFrame, meta: pd.DataFrame, detector: str, *, with_counts: bool = False
    ) -> pd.DataFrame:
        return paper_table(layout, counts, meta, detector, with_counts=with_counts)

    table.__name__ = f"table{layout}"
    table.__doc__ = (
        f"{title} (`paper_table` with layout {layout!r}); for the second detector this is "
        f"the layout of Table {PUBLISHED_IDS['ref54'][layout]}."
    )
    return table


table1 = _layout_function("1", "Table 1: environment x airprox scenario x obstacle altitude")
table2 = _layout_function("2", "Table 2: results by obstacle altitude")
table3 = _layout_function("3", "Table 3: results by airprox scenario and environment")
table4 = _layout_function("4", "Table 4: results by environment (ocean, mountains, Total)")
table5 = _layout_function("5", "Table 5: results by environment and cloud cover")
table6 = _layout_function("6", "Table 6: results by airprox scenario")


def paper_tables(
    counts: pd.DataFrame, meta: pd.DataFrame, detector: str
) -> dict[str, pd.DataFrame]:
    """All six layouts for one detector, keyed by layout ("1" ... "6")."""
    return {layout: paper_table(layout, counts, meta, detector) for layout in LAYOUTS}


def comparison(counts: pd.DataFrame, detectors: list[str] | None = None) -> pd.DataFrame:
    """All detectors side by side: one row per detector, counts pooled over everything.

    Returns a table indexed by ``detector`` with ``precision, recall, accuracy,
    f_score`` (fractions), ``tp, fp, fn, tn``, ``frames`` and ``sequences``, in the order
    of ``detectors`` (default: sorted).
    """
    counts = validate_counts(counts)
    g = grouped(counts, None, [])
    if detectors is not None:
        missing = sorted(set(detectors) - set(g.index))
        if missing:
            raise ValueError(f"counts have no rows for detector(s) {missing}")
        g = g.loc[list(detectors)]
    return g[[*SCORE_NAMES, *COUNT_NAMES, "frames", "sequences"]]


def load_published() -> pd.DataFrame:
    """The paper's published numbers, as vendored in ``metrics/reference/``.

    Columns: ``table`` (id as printed: "1"-"7", "A1"-"A5"), ``detector`` ("vera2024"
    or "ref54"), ``environment, scenario, altitude, group`` (empty where a table has
    no such key), ``precision, recall, accuracy, f_score`` (percent, as printed) and
    ``note`` (the inconsistencies of the published tables, empty where none).
    """
    df = pd.read_csv(REFERENCE_CSV, dtype=str, keep_default_na=False)
    for c in SCORE_NAMES:
        df[c] = df[c].astype(float)
    return df


def published(table_id: str) -> pd.DataFrame:
    """One published table, in the layout `paper_table` produces, in percent.

    Parameters
    ----------
    table_id : str
        "1"-"7" or "A1"-"A5".

    Returns
    -------
    pandas.DataFrame
        Index as `paper_table`'s for the table's layout; columns "Precision", "Recall",
        "Accuracy", "F-Score" (percent) and "note".
    """
    table_id = str(table_id)
    if table_id not in TABLE_LAYOUT:
        raise ValueError(
            f"unknown published table {table_id!r}; choose from {sorted(TABLE_LAYOUT)}"
        )
    layout = TABLE_LAYOUT[table_id]
    df = load_published()
    df = df[df["table"] == table_id]
    if layout == "1":
        keys = [tuple(r) for r in df[["environment", "scenario", "altitude"]].to_numpy()]
    elif layout == "2":
        keys = list(df["altitude"])
    elif layout == "3":
        keys = [tuple(r) for r in df[["environment", "scenario"]].to_numpy()]
    elif layout == "4":
        keys = [TOTAL if g == "total" else g for g in df["group"]]
    elif layout == "5":
        keys = list(df["environment"])
    else:
        keys = [SCENARIO_TITLES[s] for s in df["scenario"]]
    index = _layout_index(layout)
    out = pd.DataFrame(
        df[[*SCORE_NAMES, "note"]].to_numpy(),
        index=pd.MultiIndex.from_tuples(keys, names=index.names)
        if isinstance(index, pd.MultiIndex)
        else pd.Index(keys, name=index.name),
        columns=[*COLUMNS.values(), "note"],
    )
    out[list(COLUMNS.values())] = out[list(COLUMNS.values())].astype(float)
    out = out.reindex(index)
    out.attrs.update({"table": table_id, "layout": layout, "detector": TABLE_DETECTOR[table_id]})
    return out


def published_vs_reproduced(
    table_id: str, reproduced: pd.DataFrame, detector: str | None = None
) -> pd.DataFrame:
    """A published table beside the reproduced one, with the difference.

    Parameters
    ----------
    table_id : str
        Published table id ("1"-"7", "A1"-"A5").
    reproduced : pandas.DataFrame
        Our table in the same layout (from `paper_table`, fractions).
    detector : str, optional
        Our detector's name, for the labels (``attrs``); default the one recorded in
        ``reproduced.attrs``.

    Returns
    -------
    pandas.DataFrame
        Same index; columns a MultiIndex ``(metric, "published" | "reproduced" |
        "difference")`` for the four metrics, all in **percent** (difference =
        reproduced - published, in percentage points), and ``("note", "")``.
    """
    pub = published(table_id)
    layout = TABLE_LAYOUT[str(table_id)]
    if reproduced.attrs.get("layout", layout) != layout:
        raise ValueError(
            f"published table {table_id} has layout {layout}, but the reproduced table has "
            f"layout {reproduced.attrs['layout']}"
        )
    missing = [c for c in COLUMNS.values() if c not in reproduced.columns]
    if missing:
        raise ValueError(f"reproduced table misses the column(s) {missing}")
    if not reproduced.index.equals(pub.index):
        raise ValueError(
            f"reproduced table's rows do not match the layout of published table {table_id} "
            f"(build it with paper_table({layout!r}, ...))"
        )
    parts = {}
    for name in COLUMNS.values():
        p = pub[name].astype(float)
        r = 100.0 * reproduced[name].astype(float)
        parts[(name, "published")] = p
        parts[(name, "reproduced")] = r
        parts[(name, "difference")] = r - p
    parts[("note", "")] = pub["note"]
    out = pd.DataFrame(parts, index=pub.index)
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    out.attrs.update(
        {
            "table": str(table_id),
            "layout": layout,
            "published_detector": TABLE_DETECTOR[str(table_id)],
            "detector": detector or reproduced.attrs.get("detector"),
            "unit": "percent",
        }
    )
    return out


def recompute_f_score(precision: np.ndarray, recall: np.ndarray) -> np.ndarray:
    """Eq. 8, ``2PR/(P+R)``, NaN where ``P + R = 0`` (any unit, percent or fraction)."""
    p = np.asarray(precision, dtype=float)
    r = np.asarray(recall, dtype=float)
    out = np.full(np.broadcast(p, r).shape, np.nan)
    np.divide(2 * p * r, p + r, out=out, where=(p + r) > 0)
    return out
