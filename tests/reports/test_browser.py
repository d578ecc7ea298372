"""report.html in a real browser: headless Chromium (Debian's package, installed
by `.ci/run`) loads it without errors, shows every figure at a non-zero size, and
sorts a table when its header is clicked."""

import io
import os
import shutil

import numpy as np
import pytest
from PIL import Image

CHROMIUM = "/usr/bin/chromium"
#: Without the background-networking flags Chromium hangs on a closed network.
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _chromium() -> str:
    path = shutil.which("chromium") or (CHROMIUM if os.path.exists(CHROMIUM) else None)
    if path is None:
        pytest.fail(
            "the browser test needs Chromium: apt-get update && apt-get install -y "
            "--no-install-recommends chromium (as .ci/run does)"
        )
    return path


def test_the_page_loads_without_errors_and_every_figure_has_a_size(tiny_report, tmp_path):
    from playwright.sync_api import sync_playwright

    executable = _chromium()
    problems = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch_persistent_context(
            str(tmp_path / "profile"),
            executable_path=executable,
            args=ARGS,
            headless=True,
            viewport={"width": 1280, "height": 900},
        )
        try:
            page = browser.new_page()
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
            page.goto((tiny_report / "report.html").as_uri(), wait_until="load")
            images = page.locator("figure img")
            n = images.count()
            assert n >= 8
            for i in range(n):
                image = images.nth(i)
                loaded = image.evaluate("i => i.complete && i.naturalWidth > 0")
                box = image.bounding_box()
                assert loaded and box and box["width"] > 100 and box["height"] > 50, i
                shot = Image.open(io.BytesIO(image.screenshot()))
                assert shot.width > 100 and shot.height > 50
                # A figure, not a blank rectangle.
                assert np.unique(np.asarray(shot.convert("L"))).size > 2
            # Sorting: click the recall header of the comparison table, twice.
            table = page.locator("#table-comparison + p + div > table")
            header = table.locator("th", has_text="recall (%)")
            column = table.locator("th").all_inner_texts().index(header.inner_text())
            values = f"rows => rows.map(r => parseFloat(r.cells[{column}].dataset.v))"
            header.click()
            up = table.locator("tbody tr").evaluate_all(values)
            header.click()
            down = table.locator("tbody tr").evaluate_all(values)
            assert up == sorted(up) and down == sorted(down, reverse=True)
        finally:
            browser.close()
    assert problems == []
