"""Typeset PDF tables: headers with units, pagination with repeated headers,
large published-vs-reproduced differences highlighted."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Rectangle

from reports.table_files import Table
from reports.typeset import (
    HIGHLIGHT,
    MAX_ROWS_PER_PAGE,
    columns,
    header,
    highlighted,
    layout,
    pages_of,
    table_pages,
)


def _long_table(n):
    frame = pd.DataFrame(
        {
            "detector": [f"det-{i:03d}" for i in range(n)],
            "recall": np.linspace(0, 1, n),
            "median_warning_s": np.arange(n, dtype=float),
            "tp": np.arange(n),
        }
    )
    return Table("long", "A long table.", frame)


def _texts(fig):
    return [t.get_text() for t in fig.texts]


def _headers(fig):
    """Texts of at most two lines, joined (a header may be wrapped over two)."""
    return {" ".join(t.split("\n")) for t in _texts(fig) if t.count("\n") <= 1}


def test_pages_of_splits_rows_into_pages():
    assert pages_of(0, 10) == [slice(0, 0)]
    assert pages_of(10, 10) == [slice(0, 10)]
    assert pages_of(11, 10) == [slice(0, 10), slice(10, 11)]
    with pytest.raises(ValueError, match="rows_per_page must be >= 1"):
        pages_of(3, 0)


def test_headers_carry_units():
    table = Table("t", "", pd.DataFrame())
    assert header("recall", table) == "recall (%)"
    assert header("f_score", table) == "F-score (%)"
    assert header("false_alarms_per_hour", table) == "false alarms / h"
    assert header("median_detect_range_m", table) == "median detect range (m)"
    assert header("detect_size_px", table) == "detect size (px)"
    assert header("ms_per_frame", table) == "ms per frame"
    assert header("p95_ms", table) == "p95 (ms)"
    assert header("tp", table) == "TP"


def test_a_long_table_is_split_over_pages_each_with_the_header():
    n = 2 * MAX_ROWS_PER_PAGE + 5
    table = _long_table(n)
    rows_per_page = layout(columns(table), 1).rows_per_page
    assert rows_per_page == MAX_ROWS_PER_PAGE  # a narrow table: the row cap decides
    pages = table_pages(table)
    assert len(pages) == 3
    seen = []
    for k, fig in enumerate(pages):
        texts = _texts(fig)
        assert texts[0] == f"long (page {k + 1} of 3)"
        assert {"detector", "recall (%)", "median warning (s)", "TP"} <= _headers(fig)
        body = next(t for t in texts if t.startswith("det-"))
        seen += body.split("\n")
    # Every row once, in order; the last page holds the last five.
    assert seen == [f"det-{i:03d}" for i in range(n)]
    assert "\n".join(["72.00", "73.00", "74.00", "75.00", "76.00"]) in _texts(pages[-1])


def test_numbers_are_right_aligned_and_labels_left_aligned():
    fig = table_pages(_long_table(3))[0]
    align = {t.get_text().split("\n")[0]: t.get_horizontalalignment() for t in fig.texts}
    assert align["det-000"] == "left"
    assert align["0.00%"] == "right" and align["0"] == "right"


def test_a_wide_table_gets_a_smaller_font():
    narrow = layout(columns(_long_table(3)))
    wide = Table("w", "", pd.DataFrame({f"column_{i}": [1.5] for i in range(20)}))
    assert layout(columns(wide)).font_pt < narrow.font_pt


def test_large_published_differences_are_highlighted():
    frame = pd.DataFrame(
        {
            ("Recall", "published"): [50.0, 50.0, np.nan],
            ("Recall", "reproduced"): [55.0, 30.0, 10.0],
            ("Recall", "difference"): [5.0, -20.0, np.nan],
            ("note", ""): ["", "", ""],
        },
        index=pd.Index(["x", "y", "z"], name="Environment"),
    )
    frame.columns = pd.MultiIndex.from_tuples(frame.columns)
    frame.attrs["unit"] = "percent"
    table = Table("published/t", "Published beside ours.", frame, fraction_columns=frozenset())
    marks = highlighted(table)
    assert marks.tolist() == [
        [False, False, False, False, False],
        [False, False, False, True, False],
        [False, False, False, False, False],
    ]
    assert header("Recall difference", table) == "Recall difference (pp)"
    fig = table_pages(table)[0]
    shaded = [
        p
        for p in fig.artists
        if isinstance(p, Rectangle)
        and p.get_facecolor()[:3]
        == pytest.approx(tuple(int(HIGHLIGHT[i : i + 2], 16) / 255 for i in (1, 3, 5)))
    ]
    assert len(shaded) == 1
    assert any("Shaded: differences of 10 percentage points" in t for t in _texts(fig))
    # Not a published table: nothing highlighted.
    assert not highlighted(_long_table(4)).any()


def test_an_empty_table_has_one_page_that_says_so():
    pages = table_pages(Table("empty", "Nothing.", pd.DataFrame({"a": pd.Series(dtype=float)})))
    assert len(pages) == 1 and "(no rows)" in _texts(pages[0])


def test_long_text_is_wrapped_and_continued_on_more_pages():
    from reports.pdf import LINES_PER_PAGE, TEXT_CHARS, text_pages

    lines = ["x" * 10] * (LINES_PER_PAGE + 1) + ["word " * 100]
    pages = text_pages("Run details", lines)
    assert [p.texts[0].get_text() for p in pages] == [
        "Run details (page 1 of 2)",
        "Run details (page 2 of 2)",
    ]
    body = [line for p in pages for line in p.texts[1].get_text().split("\n")]
    assert len(body) == LINES_PER_PAGE + 1 + 4 and max(map(len, body)) <= TEXT_CHARS
