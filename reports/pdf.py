"""The PDF report: pages (matplotlib figures) written to one file.

The PDF carries no creation date, so the same results give the same file. It
uses the standard 14 PDF fonts (`reports.figures.PDF_RC`): text-heavy pages are
written several times faster than with embedded fonts.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from reports.atomic import atomic_path
from reports.figures import PAGE
from reports.typeset import pdf_fonts, table_pages

__all__ = ["table_pages", "text_page", "write_pdf"]

#: Characters per line of a text page at 9 pt on the page width.
TEXT_CHARS = 150


def text_page(title: str, lines: Sequence[str]) -> Figure:
    """A page of text under a title; long lines are wrapped (never off the page)."""
    fig = Figure(figsize=PAGE)
    fig.text(0.05, 0.94, title, fontsize=16, weight="bold", va="top")
    wrapped = [w for line in lines for w in (textwrap.wrap(line, TEXT_CHARS) or [""])]
    fig.text(0.05, 0.88, "\n".join(wrapped), fontsize=9, va="top")
    return fig


def write_pdf(path: Path, pages: Sequence[Figure]) -> int:
    """Write ``pages`` to ``path`` (atomically); return the page count.

    The pages are plain `Figure` objects (not pyplot's), so nothing keeps them
    alive after the report is written.
    """
    metadata = {"Creator": "airprox", "CreationDate": None}
    with pdf_fonts(), atomic_path(path) as tmp, PdfPages(tmp, metadata=metadata) as pdf:
        for fig in pages:
            pdf.savefig(fig)
    return len(pages)
