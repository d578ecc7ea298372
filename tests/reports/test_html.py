"""report.html: valid, self-contained (no external URL), every figure and table in it."""

import re
from html.parser import HTMLParser

import pandas as pd
from pypdf import PdfReader

from experiments.scoring import load_results
from reports.html import table_html
from reports.table_files import Table


class Collector(HTMLParser):
    """Tags, attributes and nesting errors of a page."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input"})

    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.tags = [], [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:]}")
        else:
            self.stack.pop()


def _parse(text):
    parser = Collector()
    parser.feed(text)
    parser.close()
    return parser


def test_the_page_is_valid_self_contained_and_holds_every_figure_and_table(tiny_report):
    text = (tiny_report / "report.html").read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>")
    page = _parse(text)
    assert page.errors == [] and page.stack == []
    # Self-contained: no resource or link leaves the file.
    assert not re.search(r"https?://", text)
    for tag, attrs in page.tags:
        for name in ("src", "href"):
            if name in attrs:
                assert attrs[name].startswith(("data:", "#")), (tag, attrs[name][:40])
    # Every figure written is embedded once, as a PNG data URI.
    pngs = sorted((tiny_report / "figures").rglob("*.png"))
    images = [a for t, a in page.tags if t == "img"]
    assert len(images) == len(pngs) >= 8
    assert all(a["src"].startswith("data:image/png;base64,") for a in images)
    names = {str(p.relative_to(tiny_report / "figures").with_suffix("")) for p in pngs}
    assert {a["alt"] for a in images} == names
    assert {"verdict", "examples", "gallery/frame-diff-false-alarms", "timelines/page-01"} <= names
    # Every table of tables/ is there, sortable, and the verdict table too.
    csvs = sorted((tiny_report / "tables").rglob("*.csv"))
    ids = {a["id"] for t, a in page.tags if t == "h3"}
    assert ids == {
        "table-"
        + "".join(
            c if c.isalnum() else "-"
            for c in str(p.relative_to(tiny_report / "tables").with_suffix(""))
        )
        for p in csvs
    }
    sortable = [a for t, a in page.tags if t == "table" and a.get("class") == "sortable"]
    assert len(sortable) == len(csvs) + 1
    assert "addEventListener" in text


def test_footage_without_ranges_says_no_range_data(tiny_report):
    encounters = pd.read_csv(tiny_report / "tables" / "encounters.csv")
    assert set(encounters["in_time"]) == {"no range data"}
    summary = pd.read_csv(tiny_report / "tables" / "encounter_summary.csv")
    assert set(summary["in_time"]) == {"no range data"}
    text = "".join(p.extract_text() for p in PdfReader(tiny_report / "report.pdf").pages[:1])
    assert "no range data" in text


def test_the_pdf_opens_with_the_verdict_and_one_example_per_clip(tiny_report):
    reader = PdfReader(tiny_report / "report.pdf")
    first = reader.pages[0].extract_text()
    assert "airprox report: tiny-report" in first
    assert "Verdict (generated from the numbers)" in first
    assert "cmo-hmm: wins on" in first and "frame-diff: wins on" in first
    results = load_results(tiny_report)
    text = "".join(p.extract_text() for p in reader.pages)
    for sequence in results.meta["sequence"]:
        assert f"{sequence}, frame" in text  # an example frame of every clip


def test_cells_carry_raw_values_for_sorting_and_escape_text():
    table = Table(
        "t",
        "c",
        pd.DataFrame({"name": ["<b>", "a&b"], "recall": [0.5, float("nan")], "n": [10, 2]}),
    )
    text = table_html(table)
    assert "&lt;b&gt;" in text and "a&amp;b" in text and "<b>" not in text
    assert '<td class="num" data-v="0.5">50.00%</td>' in text
    assert '<td class="num" data-v="">–</td>' in text
    assert '<th class="num">recall (%)</th>' in text
    assert _parse(text).errors == []
