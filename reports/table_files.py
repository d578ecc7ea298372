"""Tables to CSV, Markdown and LaTeX, byte-for-byte reproducible.

CSV keeps the numbers (fractions in [0, 1] for rates, 6 decimals) for machines;
Markdown and LaTeX show rates as percentages with two decimals, as the paper
prints them. The same table always gives the same bytes: fixed float formats,
no timestamps.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from plumbing.atomic import write_text

#: Columns shown as percentages in Markdown and LaTeX unless a table says otherwise.
RATE_COLUMNS = frozenset(
    {"precision", "recall", "accuracy", "f_score", "stable_early_rate", "edr", "afdr", "pd"}
)


@dataclass(frozen=True)
class Table:
    """A named table with a caption.

    Attributes
    ----------
    name : str
        File stem, e.g. ``"of-foe-dbscan/table1"``.
    caption : str
        One sentence saying what the table shows (and the matching rule).
    frame : DataFrame
        The numbers; the index is written as leading columns.
    fraction_columns : frozenset of str, optional
        Columns holding fractions, shown as percentages; default `RATE_COLUMNS`
        (matched case-insensitively, "F-Score" as "f_score").
    """

    name: str
    caption: str
    frame: pd.DataFrame
    fraction_columns: frozenset[str] | None = None


def _flat(frame: pd.DataFrame) -> pd.DataFrame:
    flat = frame.reset_index() if _has_named_index(frame) else frame.reset_index(drop=True)
    flat.columns = [
        " ".join(str(c) for c in col if str(c)) if isinstance(col, tuple) else str(col)
        for col in flat.columns
    ]
    return flat


def _has_named_index(frame: pd.DataFrame) -> bool:
    return any(name is not None for name in frame.index.names)


def _key(column: str) -> str:
    return column.lower().replace("-", "_")


def _is_fraction(column: str, table: Table) -> bool:
    names = RATE_COLUMNS if table.fraction_columns is None else table.fraction_columns
    # Both sides normalised: a table's own names ("F V_AIRPLANE_1") are matched
    # case-insensitively too, not only the lower-case defaults.
    return _key(column) in {_key(name) for name in names}


def formatted(table: Table) -> pd.DataFrame:
    flat = _flat(table.frame)
    out = pd.DataFrame(index=flat.index)
    for column in flat.columns:
        values = flat[column]
        if pd.api.types.is_bool_dtype(values):
            out[column] = values.map({True: "yes", False: "no"})
        elif pd.api.types.is_float_dtype(values):
            if _is_fraction(column, table):
                out[column] = values.map(lambda v: "–" if pd.isna(v) else f"{100 * v:.2f}%")
            else:
                out[column] = values.map(lambda v: "–" if pd.isna(v) else f"{v:.2f}")
        else:
            out[column] = values.map(lambda v: "–" if v is None or v is pd.NA else str(v))
    return out


def to_csv(table: Table) -> str:
    flat = _flat(table.frame)
    return flat.to_csv(index=False, float_format="%.6f", lineterminator="\n")


def to_markdown(table: Table) -> str:
    cells = formatted(table)
    flat = _flat(table.frame)
    align = ["right" if pd.api.types.is_numeric_dtype(flat[c]) else "left" for c in flat.columns]
    body = cells.to_markdown(index=False, disable_numparse=True, colalign=align)
    return f"{table.caption}\n\n{body}\n"


def to_latex(table: Table) -> str:
    cells = formatted(table)
    escaped = cells.map(_latex_escape)
    escaped.columns = [_latex_escape(c) for c in cells.columns]
    align = "l" * len(escaped.columns)
    lines = [
        "\\begin{table}[ht]",
        "\\centering",
        f"\\caption{{{_latex_escape(table.caption)}}}",
        f"\\begin{{tabular}}{{{align}}}",
        "\\hline",
        " & ".join(escaped.columns) + " \\\\",
        "\\hline",
    ]
    lines += [" & ".join(row) + " \\\\" for row in escaped.itertuples(index=False)]
    lines += ["\\hline", "\\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines)


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "–": "--",
}


def _latex_escape(text: object) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(text))


def write_tables(tables: Iterable[Table], directory: Path) -> list[Path]:
    """Write each table as ``.csv``, ``.md`` and ``.tex`` under ``directory``."""
    written = []
    for table in tables:
        for suffix, render in ((".csv", to_csv), (".md", to_markdown), (".tex", to_latex)):
            path = directory / f"{table.name}{suffix}"
            write_text(path, render(table))
            written.append(path)
    return written
