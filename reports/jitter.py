"""The jitter study's tables and figures (README, "The jitter study"), self-contained.

Each jitter level of ``python -m experiments jitter`` is an ordinary stored
experiment; `experiments.scoring.jitter_scores` scores each with the metrics
engine (the same calls as the main report) and this module puts the levels side
by side: F score, detection probability per range bin and the median warning
time (time to closest approach at the first stable detection) against the
jitter's RMS in pixels.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_pdf import PdfPages
from matplotlib.figure import Figure

from plumbing.atomic import atomic_path, write_text


def figures(summary: pd.DataFrame, pd_range: pd.DataFrame) -> list[tuple[str, Figure]]:
    """F score, warning time and detection probability per range against jitter."""
    out = []
    detectors = sorted(summary["detector"].unique())
    for column, label in (("f_score", "F score"), ("warning_s", "median warning time (s)")):
        fig = Figure(figsize=(7.5, 4.5))
        ax = fig.add_subplot()
        for name in detectors:
            d = summary[summary["detector"] == name].sort_values("level_px")
            ax.plot(d["level_px"], d[column], marker="o", label=name)
        ax.set_xlabel("jitter RMS per axis (px)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        out.append((f"jitter_{column}", fig))
    if len(pd_range):
        n = len(detectors)
        cols = 3
        rows = (n + cols - 1) // cols
        fig = Figure(figsize=(10, 3.2 * rows))
        for i, name in enumerate(detectors):
            ax = fig.add_subplot(rows, cols, i + 1)
            d = pd_range[pd_range["detector"] == name]
            for level, g in d.groupby("level_px"):
                g = g.sort_values("lo")
                mid = (g["lo"] + g["hi"].where(np.isfinite(g["hi"]), g["lo"] * 1.5)) / 2
                ax.plot(mid, g["pd"], marker=".", label=f"{level:g} px")
            ax.set_title(name, fontsize=9)
            ax.set_xlabel("range (m)", fontsize=8)
            ax.set_ylabel("P(detect)", fontsize=8)
            ax.set_ylim(-0.02, 1.02)
            ax.grid(alpha=0.3)
            if i == 0:
                ax.legend(fontsize=6)
        fig.tight_layout()
        out.append(("jitter_pd_range", fig))
    return out


def write_study(
    summary: pd.DataFrame, pd_range: pd.DataFrame, root: Path, pdf: bool = True
) -> list[Path]:
    """Write the scores of every level (`experiments.scoring.jitter_scores`) as
    ``jitter_summary.csv``, ``jitter_pd_range.csv`` and (with ``pdf``)
    ``jitter-report.pdf`` under ``root``."""
    written = [root / "jitter_summary.csv", root / "jitter_pd_range.csv"]
    write_text(written[0], summary.to_csv(index=False, float_format="%.6g"))
    write_text(written[1], pd_range.to_csv(index=False, float_format="%.6g"))
    if pdf:
        path = root / "jitter-report.pdf"
        with atomic_path(path) as tmp, PdfPages(tmp, metadata={"Creator": None}) as pages:
            for _, fig in figures(summary, pd_range):
                pages.savefig(fig)
        written.append(path)
    return written
