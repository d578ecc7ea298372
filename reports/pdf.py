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

from plumbing.atomic import atomic_path
from reports.figures import PAGE
from reports.typeset import pdf_fonts, table_pages

__all__ = ["table_pages", "text_pages", "write_pdf"]

#: Characters per line of a text page at 9 pt on the page width, and lines per page.
TEXT_CHARS = 150
LINES_PER_PAGE = 50


def text_pages(title: str, lines: Sequence[str]) -> list[Figure]:
    """Pages of text under a title; long lines are wrapped (never off the page) and
    a text longer than a page continues on the next."""
    wrapped = [w for line in lines for w in (textwrap.wrap(line, TEXT_CHARS) or [""])]
    pages = []
    chunks = [wrapped[i : i + LINES_PER_PAGE] for i in range(0, len(wrapped), LINES_PER_PAGE)]
    for k, chunk in enumerate(chunks or [[]]):
        fig = Figure(figsize=PAGE)
        suffix = f" (page {k + 1} of {len(chunks)})" if len(chunks) > 1 else ""
        fig.text(0.05, 0.94, title + suffix, fontsize=16, weight="bold", va="top")
        fig.text(0.05, 0.88, "\n".join(chunk), fontsize=9, va="top")
        pages.append(fig)
    return pages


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
