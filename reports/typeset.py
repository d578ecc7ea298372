"""Tables typeset on PDF pages: column headers with units, aligned numbers, rules,
banded rows, long tables split over pages with the header repeated, and large
published-vs-reproduced differences highlighted.

Each column of a page is drawn as one multi-line text (numbers right-aligned,
labels left-aligned), not one artist per cell: a report has about sixty table
pages and matplotlib's ``Table`` (or a text per cell) costs about a second a
page, which would break the report's time budget; a column of text costs a few
milliseconds. The line pitch of a column is measured once per font size, so the
bands and highlights sit exactly behind their rows.
"""

from __future__ import annotations

import io
import logging
import math
import textwrap
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.backends.backend_pdf import PdfFile, RendererPdf
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from reports.figures import PAGE, PDF_RC
from reports.table_files import Table, _flat, _is_fraction, formatted

#: A published-vs-reproduced difference at least this large (percentage points) is
#: highlighted.
HIGHLIGHT_PP = 10.0
#: Most rows on one page, however small the font (readability when printed).
MAX_ROWS_PER_PAGE = 36
#: Font sizes (pt): the largest that fits the page width is used, never below the least.
MAX_FONT_PT, MIN_FONT_PT = 9.0, 5.0
#: Average width of a Helvetica glyph in em, a little generous (digits are 0.556 em).
GLYPH_EM = 0.58
LINESPACING = 1.35
MARGIN = 0.04  # fraction of the page on each side
CAPTION_CHARS = 170  # characters per caption line at 8 pt on the page width
BAND = "#eef2f7"
HIGHLIGHT = "#f8c9c4"

#: Column-name suffixes and the unit they stand for.
UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_per_hour", "/ h"),
    ("_per_s", "/ s"),
    ("_ms", "ms"),
    ("_px", "px"),
    ("_m", "m"),
    ("_s", "s"),
)


def header(column: str, table: Table) -> str:
    """The header of ``column``: its words and unit, e.g. ``median_warning_s`` ->
    ``"median warning (s)"``, a fraction column ``"recall (%)"``,
    ``false_alarms_per_hour`` -> ``"false alarms / h"``.

    >>> header("median_warning_s", Table("t", "", pd.DataFrame()))
    'median warning (s)'
    """
    if _is_fraction(column, table):
        return f"{_words(column)} (%)"
    if table.frame.attrs.get("unit") == "percent":
        # Published-vs-reproduced: values in percent, differences in points.
        if column.endswith("difference"):
            return f"{column} (pp)"
        if column.endswith(("published", "reproduced")):
            return f"{column} (%)"
    for suffix, unit in UNIT_SUFFIXES:
        if column.endswith(suffix) and len(column) > len(suffix):
            words = _words(column[: -len(suffix)])
            return f"{words} {unit}" if unit.startswith("/") else f"{words} ({unit})"
    return _words(column)


#: Column names printed otherwise than with their underscores as spaces.
LABELS = {"f_score": "F-score", "edr": "EDR", "afdr": "AFDR", "hfar": "HFAR", "fppi": "FPPI",
          "tp": "TP", "fp": "FP", "fn": "FN", "tn": "TN", "pd": "Pd"}  # fmt: skip


def _words(name: str) -> str:
    return LABELS.get(name, name.replace("_", " "))


@dataclass(frozen=True)
class Column:
    """A typeset column: header lines, cell texts, alignment, width in characters."""

    header: tuple[str, ...]
    cells: tuple[str, ...]
    numeric: bool
    chars: int


def columns(table: Table) -> list[Column]:
    """The columns of ``table`` as typeset: headers wrapped to two lines at most."""
    cells = formatted(table)
    flat = _flat(table.frame)
    out = []
    for name in cells.columns:
        values = tuple(cells[name].tolist())
        numeric = pd.api.types.is_numeric_dtype(flat[name]) and not pd.api.types.is_bool_dtype(
            flat[name]
        )
        text = header(str(name), table)
        widest = max((len(v) for v in values), default=1)
        width = max(widest, math.ceil(len(text) / 2), 4)
        lines = tuple(textwrap.wrap(text, width, break_long_words=False)) or ("",)
        if len(lines) > 2:
            lines = (lines[0], " ".join(lines[1:]))
        out.append(Column(lines, values, numeric, max(width, *(len(x) for x in lines))))
    return out


def highlighted(table: Table, threshold: float = HIGHLIGHT_PP) -> np.ndarray:
    """Cells to highlight, (rows, columns) bool: in a published-vs-reproduced table
    (``attrs["unit"] == "percent"``) the differences of at least ``threshold`` points."""
    flat = _flat(table.frame)
    marks = np.zeros(flat.shape, dtype=bool)
    if table.frame.attrs.get("unit") != "percent":
        return marks
    for j, name in enumerate(flat.columns):
        if str(name).endswith("difference"):
            values = pd.to_numeric(flat[name], errors="coerce").to_numpy(float)
            marks[:, j] = np.abs(np.nan_to_num(values)) >= threshold
    return marks


def pages_of(n_rows: int, rows_per_page: int) -> list[slice]:
    """Row slices of each page: ``n_rows`` split into pages of ``rows_per_page``
    (one empty page for an empty table).

    >>> pages_of(5, 2)
    [slice(0, 2, None), slice(2, 4, None), slice(4, 5, None)]
    """
    if rows_per_page < 1:
        raise ValueError(f"rows_per_page must be >= 1, got {rows_per_page}")
    if n_rows == 0:
        return [slice(0, 0)]
    return [slice(i, min(i + rows_per_page, n_rows)) for i in range(0, n_rows, rows_per_page)]


@contextmanager
def pdf_fonts() -> Iterator[None]:
    """Matplotlib set up as the PDF is written (`PDF_RC`), its font lookup quiet:
    it logs once per font that Helvetica's weight is "medium"."""
    log = logging.getLogger("matplotlib.font_manager")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with matplotlib.rc_context(PDF_RC):
            yield
    finally:
        log.setLevel(level)


@lru_cache(maxsize=32)
def line_pitch_pt(size: float) -> float:
    """Distance between two lines of a multi-line text at ``size`` pt, measured with
    the PDF backend's own font metrics (`PDF_RC`)."""
    fig = Figure(dpi=72)
    with pdf_fonts():
        renderer = RendererPdf(PdfFile(io.BytesIO()), 72, PAGE[0], PAGE[1])
        one = fig.text(0, 0, "0", fontsize=size, linespacing=LINESPACING)
        three = fig.text(0, 0, "0\n0\n0", fontsize=size, linespacing=LINESPACING)
        h1 = one.get_window_extent(renderer).height
        h3 = three.get_window_extent(renderer).height
    return (h3 - h1) / 2


@dataclass(frozen=True)
class PageLayout:
    """Font size and rows per page of a table."""

    font_pt: float
    rows_per_page: int
    widths_pt: tuple[float, ...]


def layout(cols: list[Column], caption_lines: int = 3, width_pt: float | None = None) -> PageLayout:
    """The largest font that fits the columns on ``width_pt`` (default the page
    width less margins), and the rows that fit under the header at that size."""
    width_pt = (1 - 2 * MARGIN) * PAGE[0] * 72 if width_pt is None else width_pt
    gap = 2.0  # characters between columns
    total = sum(c.chars for c in cols) + gap * len(cols)
    size = float(np.clip(width_pt / (GLYPH_EM * max(total, 1)), MIN_FONT_PT, MAX_FONT_PT))
    em = GLYPH_EM * size
    widths = tuple((c.chars + gap) * em for c in cols)
    pitch = line_pitch_pt(size)
    # Page height less title, caption, header and margins.
    body_pt = PAGE[1] * 72 * (1 - 2 * MARGIN) - 38 - 11.5 * caption_lines - 3 * pitch
    rows = int(np.clip(body_pt // pitch, 1, MAX_ROWS_PER_PAGE))
    return PageLayout(size, rows, widths)


def table_pages(table: Table, title: str | None = None) -> list[Figure]:
    """``table`` typeset on as many pages as it needs, header and caption on each.

    Parameters
    ----------
    table : Table
    title : str, optional
        Page title; default the table's name.

    Returns
    -------
    list of Figure
        A4 landscape pages.
    """
    cols = columns(table)
    marks = highlighted(table)
    caption = table.caption
    if marks.any():
        caption += f" Shaded: differences of {HIGHLIGHT_PP:g} percentage points or more."
    wrapped = textwrap.wrap(caption, CAPTION_CHARS)
    lay = layout(cols, len(wrapped))
    n_rows = len(cols[0].cells) if cols else 0
    slices = pages_of(n_rows, lay.rows_per_page)
    ph = PAGE[1] * 72  # page height in points
    figs = []
    for k, rows in enumerate(slices):
        fig = Figure(figsize=PAGE)
        suffix = f" (page {k + 1} of {len(slices)})" if len(slices) > 1 else ""
        top = 1 - MARGIN
        fig.text(MARGIN, top, f"{title or table.name}{suffix}", fontsize=12, weight="bold",
                 va="top")  # fmt: skip
        fig.text(MARGIN, top - 24 / ph, "\n".join(wrapped), fontsize=8, va="top", color="0.25")
        y_header = top - (38 + 11.5 * len(wrapped)) / ph
        draw_table(fig, cols, rows, marks, lay, MARGIN, y_header)
        figs.append(fig)
    return figs


def draw_table(
    fig: Figure,
    cols: list[Column],
    rows: slice,
    marks: np.ndarray,
    lay: PageLayout,
    left: float,
    y_header: float,
) -> float:
    """Draw the rows ``rows`` of ``cols`` on ``fig``: header at ``y_header`` (figure
    fraction, top), from ``left``; ``marks`` (rows, columns) cells are shaded.
    Returns the figure y of the table's bottom rule."""
    pw, ph = fig.get_figwidth() * 72, fig.get_figheight() * 72
    pitch = line_pitch_pt(lay.font_pt)
    n_header = max((len(c.header) for c in cols), default=1)
    y_body = y_header - (n_header * 1.1 + 0.2) * lay.font_pt * 1.2 / ph
    n = rows.stop - rows.start
    right = left + sum(lay.widths_pt) / pw
    for i in range(1, n, 2):
        _band(fig, left, y_body - (i + 1) * pitch / ph, right - left, pitch / ph, BAND)
    x = left
    for j, (col, w) in enumerate(zip(cols, lay.widths_pt)):
        w_frac = w / pw
        for i in np.flatnonzero(marks[rows, j]) if n else []:
            _band(fig, x, y_body - (i + 1) * pitch / ph, w_frac, pitch / ph, HIGHLIGHT)
        pad = GLYPH_EM * lay.font_pt / pw  # one character's gap on the aligned side
        tx, ha = (x + w_frac - pad, "right") if col.numeric else (x + pad, "left")
        fig.text(tx, y_body + 0.25 * lay.font_pt / ph, "\n".join(col.header),
                 fontsize=lay.font_pt, weight="bold", ha=ha, ma=ha, va="bottom",
                 linespacing=1.1)  # fmt: skip
        if n:
            fig.text(tx, y_body - 0.15 * pitch / ph, "\n".join(col.cells[rows]),
                     fontsize=lay.font_pt, ha=ha, ma=ha, va="top",
                     linespacing=LINESPACING)  # fmt: skip
        x += w_frac
    bottom = y_body - n * pitch / ph
    for y, lw in ((y_header + 4 / ph, 1.2), (y_body, 0.6), (bottom, 1.2)):
        fig.add_artist(Line2D([left, right], [y, y], lw=lw, color="k"))
    if not n:
        fig.text(left, y_body - pitch / ph, "(no rows)", fontsize=lay.font_pt, va="top")
    return bottom


def _band(fig: Figure, x: float, y: float, w: float, h: float, colour: str) -> None:
    """A filled rectangle behind the text, in figure coordinates."""
    fig.add_artist(Rectangle((x, y), w, h, facecolor=colour, edgecolor="none", zorder=-1))
