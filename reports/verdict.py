"""The verdict: per detector the five figures that decide the comparison, and one
generated sentence each saying where the detector wins and where it fails.

The sentences are written from the numbers (`verdict_lines`), never by hand: a
detector *wins* on a measure where it is the best of the detectors compared (ties
share the win) and *fails* where it is the worst, or where it never warns a
pilot in time.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import dataclass

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, NullFormatter

from reports.figures import PAGE
from reports.typeset import Column, PageLayout, draw_table

#: Columns of the verdict table, in order.
VERDICT_COLUMNS = (
    "f_score",
    "false_alarms_per_hour",
    "encounters",
    "in_time",
    "median_warning_s",
    "median_detect_range_m",
)


@dataclass(frozen=True)
class Measure:
    """A measure the verdict ranks detectors on.

    Attributes
    ----------
    column : str
        Column of the verdict table.
    higher_is_better : bool
    best, worst : str
        Phrases for the best and the worst detector, e.g. "highest F-score".
    """

    column: str
    higher_is_better: bool
    best: str
    worst: str


MEASURES: tuple[Measure, ...] = (
    Measure("f_score", True, "highest F-score", "lowest F-score"),
    Measure("false_alarms_per_hour", False, "fewest false alarms", "most false alarms"),
    Measure("in_time", True, "most encounters warned in time", "fewest encounters warned in time"),
    Measure("median_warning_s", True, "longest median warning", "shortest median warning"),
    Measure(
        "median_detect_range_m", True, "farthest median first detection",
        "nearest median first detection",
    ),
)  # fmt: skip


def value_text(column: str, row: pd.Series) -> str:
    """A measure's value as the verdict prints it, e.g. ``"51.3 %"``, ``"9 of 36"``."""
    value = row[column]
    if column == "f_score":
        return f"{100 * value:.1f} %"
    if column == "false_alarms_per_hour":
        return f"{value:,.0f} / h"
    if column == "in_time":
        return f"{int(value)} of {int(row['encounters'])}"
    if column == "median_warning_s":
        return f"{value:.1f} s"
    if column == "median_detect_range_m":
        return f"{value:,.0f} m"
    raise ValueError(f"no verdict format for column {column!r}")


def verdict_lines(frame: pd.DataFrame, reaction_time_s: float) -> dict[str, str]:
    """One sentence per detector: where it wins and where it fails.

    Parameters
    ----------
    frame : DataFrame
        Indexed by detector, with `VERDICT_COLUMNS` (``f_score`` a fraction,
        ``in_time`` the encounters stably detected at least ``reaction_time_s``
        before closest approach; NaN where unknown, e.g. footage without ranges).
    reaction_time_s : float
        The warning time a pilot needs (s), from the experiment's config.

    Returns
    -------
    dict of str to str
        Detector -> ``"<name>: wins on ...; fails on ..."``.
    """
    missing = [c for c in VERDICT_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"verdict table misses the column(s) {missing}")
    several = len(frame) > 1
    out = {}
    for name, row in frame.iterrows():
        wins, fails = [], []
        for m in MEASURES:
            values = frame[m.column].to_numpy(float)
            value = float(row[m.column])
            if not several or math.isnan(value) or np.isnan(values).all():
                continue
            best = np.nanmax(values) if m.higher_is_better else np.nanmin(values)
            worst = np.nanmin(values) if m.higher_is_better else np.nanmax(values)
            if best == worst:
                continue  # all equal: nobody wins or fails on it
            if value == best:
                wins.append(f"{m.best} ({value_text(m.column, row)})")
            elif value == worst:
                fails.append(f"{m.worst} ({value_text(m.column, row)})")
        in_time = float(row["in_time"])
        if in_time == 0 and row["encounters"] > 0:
            never = f"no encounter warned {reaction_time_s:g} s ahead"
            fails = [f for f in fails if not f.startswith("fewest encounters")] + [never]
        win_text = "wins on " + ", ".join(wins) if wins else "wins on no measure"
        fail_text = "fails on " + ", ".join(fails) if fails else "fails on none"
        out[str(name)] = f"{name}: {win_text}; {fail_text}."
    return out


def verdict_frame(
    comparison: pd.DataFrame, first: pd.DataFrame, has_range: bool, has_ttc: bool
) -> pd.DataFrame:
    """The verdict table from the comparison table and the first detections.

    Parameters
    ----------
    comparison : DataFrame
        Indexed by detector; ``f_score`` and ``false_alarms_per_hour``.
    first : DataFrame
        `metrics.encounters.first_detections` of every detector.
    has_range, has_ttc : bool
        Whether the truth has ranges and times to closest approach; without them
        the range and warning columns are NaN ("no range data").

    Returns
    -------
    DataFrame
        Indexed by detector, `VERDICT_COLUMNS`.
    """
    out = pd.DataFrame(index=comparison.index)
    out["f_score"] = comparison["f_score"].astype(float)
    out["false_alarms_per_hour"] = comparison["false_alarms_per_hour"].astype(float)
    g = first.groupby("detector") if len(first) else None
    if g is None:
        out["encounters"] = 0
        for c in ("in_time", "median_warning_s", "median_detect_range_m"):
            out[c] = np.nan
        return out
    out["encounters"] = g["target"].size().reindex(out.index).fillna(0).astype(int)
    if has_ttc:
        in_time = g["in_time"].apply(lambda s: int(s.fillna(False).astype(bool).sum()))
        out["in_time"] = in_time.reindex(out.index).astype(float)
        out["median_warning_s"] = g["warning_s"].median().reindex(out.index)
    else:
        out["in_time"] = np.nan
        out["median_warning_s"] = np.nan
    if has_range:
        out["median_detect_range_m"] = g["detect_range_m"].median().reindex(out.index)
    else:
        out["median_detect_range_m"] = np.nan
    return out[list(VERDICT_COLUMNS)]


NO_RANGE = "no range data"


def verdict_cells(frame: pd.DataFrame) -> list[tuple[str, list[str], bool]]:
    """The verdict table as printed: ``(header, cells, numeric)`` per column;
    unknown ranges and warning times read "no range data"."""

    def fmt(column: str, text) -> list[str]:
        return [NO_RANGE if pd.isna(row[column]) else text(row) for _, row in frame.iterrows()]

    return [
        ("detector", [str(d) for d in frame.index], False),
        ("F-score (%)", [f"{100 * v:.1f}" if pd.notna(v) else "–" for v in frame["f_score"]], True),
        ("false alarms / h", [f"{v:,.0f}" if pd.notna(v) else "–"
                              for v in frame["false_alarms_per_hour"]], True),
        ("warned in time", fmt("in_time", lambda r: value_text("in_time", r)), True),
        ("median warning (s)", fmt("median_warning_s", lambda r: f"{r['median_warning_s']:.1f}"),
         True),
        ("median first detection (m)",
         fmt("median_detect_range_m", lambda r: f"{r['median_detect_range_m']:,.0f}"), True),
    ]  # fmt: skip


def verdict_page(
    title: str, facts: list[str], frame: pd.DataFrame, lines: dict[str, str], colours: dict
) -> Figure:
    """Page 1 of the report: the facts (experiment, data, rule), a figure of F-score
    against false alarms per hour, the verdict table and the verdict sentences.

    Parameters
    ----------
    title : str
    facts : list of str
        Lines saying what was run on what and how it was counted (wrapped here).
    frame : DataFrame
        `verdict_frame`.
    lines : dict of str to str
        `verdict_lines`.
    colours : dict
        Detector -> colour (`reports.figures.colours`).
    """
    fig = Figure(figsize=PAGE)
    fig.text(0.04, 0.96, title, fontsize=16, weight="bold", va="top")
    wrapped = [w for f in facts for w in textwrap.wrap(f, 175)]
    fig.text(0.04, 0.905, "\n".join(wrapped), fontsize=8.5, va="top", linespacing=1.3)
    top = 0.905 - (len(wrapped) * 8.5 * 1.3 + 18) / (PAGE[1] * 72)

    ax = fig.add_axes((0.06, top - 0.42, 0.36, 0.38))
    fa = frame["false_alarms_per_hour"].to_numpy(float)
    f = 100 * frame["f_score"].to_numpy(float)
    for k, (name, x, y) in enumerate(zip(frame.index, fa, f)):
        if np.isfinite(x) and np.isfinite(y):
            ax.scatter(max(x, 1.0), y, s=40, color=colours.get(name, "k"), zorder=3)
            # Alternate the label above and below: detectors with close scores.
            ax.annotate(str(name), (max(x, 1.0), y), xytext=(5, 5 if k % 2 == 0 else -10),
                        textcoords="offset points", fontsize=7)  # fmt: skip
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:,.0f}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_ylim(0, 100)
    ax.set_xlabel("false alarms per hour (log scale; 0 drawn at 1)", fontsize=8)
    ax.set_ylabel("F-score (%)", fontsize=8)
    ax.set_title("F-score against false alarms (better: up and left)", fontsize=9)
    ax.tick_params(labelsize=7)
    ax.grid(alpha=0.3, which="both")

    cells = verdict_cells(frame)
    size = 8.0
    em = 0.58 * size
    cols = []
    for head, values, numeric in cells:
        words = head.split(" ")
        half = (len(words) + 1) // 2
        header = (" ".join(words[:half]), " ".join(words[half:])) if len(words) > 2 else (head,)
        chars = max([len(v) for v in values] + [len(h) for h in header] + [4])
        cols.append(Column(header, tuple(values), numeric, chars))
    widths = tuple((c.chars + 2) * em for c in cols)
    lay = PageLayout(size, len(frame), widths)
    marks = np.zeros((len(frame), len(cols)), dtype=bool)
    bottom = draw_table(fig, cols, slice(0, len(frame)), marks, lay, 0.48, top - 0.03)
    fig.text(0.48, bottom - 0.015, "warned in time: encounters stably detected with at least the "
             "config's reaction time left before closest approach.", fontsize=7, va="top",
             color="0.3")  # fmt: skip

    y = min(top - 0.52, bottom - 0.06)
    fig.text(0.04, y, "Verdict (generated from the numbers)", fontsize=11, weight="bold",
             va="top")  # fmt: skip
    text = [w for s in lines.values() for w in textwrap.wrap(s, 160, subsequent_indent="    ")]
    fig.text(0.04, y - 0.035, "\n".join(text), fontsize=9, va="top", linespacing=1.35)
    return fig
