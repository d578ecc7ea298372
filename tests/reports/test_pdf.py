"""The PDF writer: page count, reproducible bytes, and no half-written file."""

import pytest
from matplotlib.figure import Figure

from reports.pdf import text_pages, write_pdf


def _page_count(data: bytes) -> int:
    return data.count(b"/Type /Page") - data.count(b"/Type /Pages")


def test_the_same_pages_give_the_same_bytes_and_the_page_count(tmp_path):
    first, second = tmp_path / "a.pdf", tmp_path / "b.pdf"
    assert write_pdf(first, text_pages("Notes", ["one line"] * 60)) == 2  # 50 lines a page
    assert write_pdf(second, text_pages("Notes", ["one line"] * 60)) == 2
    data = first.read_bytes()
    assert data.startswith(b"%PDF") and data == second.read_bytes()
    assert b"CreationDate" not in data  # nothing that changes from run to run
    assert _page_count(data) == 2


class _Broken(Figure):
    def savefig(self, *args, **kwargs):
        raise RuntimeError("cannot draw")


def test_a_failed_write_leaves_no_file_behind(tmp_path):
    path = tmp_path / "report.pdf"
    with pytest.raises(RuntimeError, match="cannot draw"):
        write_pdf(path, [*text_pages("Notes", ["fine"]), _Broken()])
    assert list(tmp_path.iterdir()) == []  # neither the PDF nor a temporary file
