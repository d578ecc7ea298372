"""The report as one self-contained web page, ``report.html``.

Everything is inside the file: the figures as ``data:image/png;base64`` URIs, the
style sheet and a few lines of plain JavaScript that sort a table by the column
whose header is clicked (numerically where the cells are numbers: each cell
carries its raw value in ``data-v``). No CDN, no font or script from elsewhere:
the page opens offline, from a mail attachment or a CI artefact.
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence

import pandas as pd

from reports.table_files import Table, _flat, formatted
from reports.typeset import header, highlighted

STYLE = """
body { font-family: Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1200px;
       color: #222; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 2em; }
nav { columns: 3; font-size: 0.9em; }
figure { margin: 1em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption, .caption { color: #555; font-size: 0.9em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }
th, td { padding: 2px 8px; border-bottom: 1px solid #e3e3e3; }
th { background: #f0f3f7; cursor: pointer; position: sticky; top: 0; text-align: left; }
th.num, td.num { text-align: right; font-variant-numeric: tabular-nums; }
th[aria-sort="ascending"]::after { content: " \\25B2"; }
th[aria-sort="descending"]::after { content: " \\25BC"; }
tr:nth-child(even) td { background: #f8fafc; }
td.hl { background: #f8c9c4 !important; }
.scroll { overflow-x: auto; }
.verdict li { margin: 0.3em 0; }
"""

# Sort the table of a clicked header: numbers (data-v) numerically, text otherwise;
# a second click reverses. Plain DOM, no library.
SCRIPT = """
document.querySelectorAll("table.sortable th").forEach(function (th) {
  th.addEventListener("click", function () {
    var table = th.closest("table"), body = table.tBodies[0];
    var col = Array.prototype.indexOf.call(th.parentNode.children, th);
    var asc = th.getAttribute("aria-sort") !== "ascending";
    table.querySelectorAll("th").forEach(function (h) { h.removeAttribute("aria-sort"); });
    th.setAttribute("aria-sort", asc ? "ascending" : "descending");
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = a.cells[col].getAttribute("data-v"), y = b.cells[col].getAttribute("data-v");
      var nx = parseFloat(x), ny = parseFloat(y), d;
      if (!isNaN(nx) && !isNaN(ny)) { d = nx - ny; }
      else if (isNaN(nx) !== isNaN(ny)) { d = isNaN(nx) ? 1 : -1; }
      else { d = x < y ? -1 : (x > y ? 1 : 0); }
      return asc ? d : -d;
    });
    rows.forEach(function (r) { body.appendChild(r); });
  });
});
"""


def anchor(name: str) -> str:
    """An id for ``name`` (letters, digits and dashes)."""
    return "".join(c if c.isalnum() else "-" for c in name)


def table_html(table: Table) -> str:
    """``table`` as a sortable HTML table: headers with units, numbers right-aligned,
    large published-vs-reproduced differences highlighted."""
    cells = formatted(table)
    flat = _flat(table.frame)
    marks = highlighted(table)
    numeric = [
        pd.api.types.is_numeric_dtype(flat[c]) and not pd.api.types.is_bool_dtype(flat[c])
        for c in flat.columns
    ]
    head = "".join(
        f'<th class="num">{html.escape(header(str(c), table))}</th>'
        if num
        else f"<th>{html.escape(header(str(c), table))}</th>"
        for c, num in zip(cells.columns, numeric)
    )
    raw = flat.to_numpy(dtype=object)
    shown = cells.to_numpy(dtype=object)
    body = []
    for i in range(len(cells)):
        tds = []
        for j, num in enumerate(numeric):
            value = raw[i, j]
            if num:
                v = "" if value is None or pd.isna(value) else repr(float(value))
                if v in ("nan", "inf", "-inf") or (v and math.isinf(float(v))):
                    v = ""
            else:
                v = "" if value is None or value is pd.NA else str(value)
            cls = " ".join(c for c in ("num" if num else "", "hl" if marks[i, j] else "") if c)
            attr = f' class="{cls}"' if cls else ""
            tds.append(f'<td{attr} data-v="{html.escape(v)}">{html.escape(str(shown[i, j]))}</td>')
        body.append("<tr>" + "".join(tds) + "</tr>")
    return (
        f'<div class="scroll"><table class="sortable"><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table></div>"
    )


def report_html(
    title: str,
    facts: Sequence[str],
    verdict: Sequence[str],
    details: Sequence[str],
    figures: Sequence[tuple[str, bytes]],
    tables: Sequence[Table],
    verdict_table: Table | None = None,
) -> str:
    """The page's text.

    Parameters
    ----------
    title : str
    facts, verdict, details : sequence of str
        The lines of the verdict page and of the run details.
    figures : sequence of (name, PNG bytes)
        In page order; ``"verdict"`` (if present) is shown at the top.
    tables : sequence of Table
    verdict_table : Table, optional
        Shown (sortable) under the verdict sentences.
    """
    esc = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{esc(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{esc(title)}</h1>",
    ]
    parts += [f"<p>{esc(line)}</p>" for line in facts]
    figs = dict(figures)
    if "verdict" in figs:
        parts.append(_figure("verdict", figs["verdict"], "The comparison at a glance."))
    parts.append('<h2 id="verdict">Verdict</h2><ul class="verdict">')
    parts += [f"<li>{esc(line)}</li>" for line in verdict]
    parts.append("</ul>")
    if verdict_table is not None:
        parts.append(f'<p class="caption">{esc(verdict_table.caption)}</p>')
        parts.append(table_html(verdict_table))
    others = [(n, png) for n, png in figures if n != "verdict"]
    parts.append("<h2>Contents</h2><nav><ul>")
    parts += [f'<li><a href="#fig-{anchor(n)}">{esc(n)}</a></li>' for n, _ in others]
    parts += [f'<li><a href="#table-{anchor(t.name)}">{esc(t.name)}</a></li>' for t in tables]
    parts.append('<li><a href="#details">run details</a></li></ul></nav>')
    parts.append("<h2>Figures</h2>")
    parts += [_figure(n, png, n) for n, png in others]
    parts.append("<h2>Tables</h2>")
    for table in tables:
        parts.append(f'<h3 id="table-{anchor(table.name)}">{esc(table.name)}</h3>')
        parts.append(f'<p class="caption">{esc(table.caption)}</p>')
        parts.append(table_html(table))
    parts.append('<h2 id="details">Run details</h2><pre>')
    parts.append(esc("\n".join(details)))
    parts.append(f"</pre><script>{SCRIPT}</script></body></html>")
    return "\n".join(parts) + "\n"


def _figure(name: str, png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (
        f'<figure id="fig-{anchor(name)}"><img alt="{html.escape(name)}" '
        f'src="data:image/png;base64,{data}"><figcaption>{html.escape(caption)}</figcaption>'
        "</figure>"
    )
