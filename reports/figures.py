"""The report's figures, each a function from plain tables to a matplotlib Figure.

Every function takes tidy DataFrames (one row per detector and x value), draws
one figure with labelled axes and units, and returns it; none reads files or
computes metrics. Detectors keep the same colour in every figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import cv2
import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

PAGE = (11.69, 8.27)  # A4 landscape, inches
#: Matplotlib settings of the PDF: the standard 14 fonts (Helvetica), not embedded
#: DejaVu. Text-heavy pages (tables) are written five times faster, and every PDF
#: reader has these fonts.
PDF_RC = {"pdf.use14corefonts": True}


#: Detector colours in order: tab10, then tab20's lighter shades (20 before a repeat).
PALETTE: tuple[tuple, ...] = tuple(matplotlib.colormaps["tab10"](i) for i in range(10)) + tuple(
    matplotlib.colormaps["tab20"](2 * i + 1) for i in range(10)
)

#: A figure's detector colours: detector name -> RGBA.
Palette = Mapping[str, tuple]


def colours(detectors: Sequence[str], order: Sequence[str] = ()) -> dict[str, tuple]:
    """A fixed colour per detector, the same in every figure whichever detectors it
    draws: the ``PALETTE`` entry at the detector's position in ``order`` (the
    report passes `reports.results.Results.colour_order`: the registry's names,
    sorted, then the experiment's other names, such as variants), names missing
    from ``order`` after it, sorted.

    >>> everyone = colours(["a", "b", "c"], order=["a", "b", "c"])
    >>> colours(["c"], order=["a", "b", "c"])["c"] == everyone["c"]
    True
    """
    ranked = list(dict.fromkeys([*order, *sorted(set(detectors) - set(order))]))
    position = {name: i for i, name in enumerate(ranked)}
    return {name: PALETTE[position[name] % len(PALETTE)] for name in sorted(set(detectors))}


def grouped_bars(
    frame: pd.DataFrame,
    group: str,
    value: str,
    title: str,
    ylabel: str,
    palette: Palette | None = None,
) -> Figure:
    """Bars of ``value`` per ``group`` (x) and detector (colour).

    Parameters
    ----------
    frame : DataFrame
        Columns ``detector``, ``group``, ``value``.
    """
    fig = Figure(figsize=PAGE)
    ax = fig.subplots()
    detectors = sorted(frame["detector"].unique())
    groups = list(dict.fromkeys(frame[group]))
    palette = palette or colours(detectors)
    width = 0.8 / max(len(detectors), 1)
    x = np.arange(len(groups))
    for i, det in enumerate(detectors):
        rows = frame[frame["detector"] == det].set_index(group)[value]
        heights = [100 * rows.get(g, np.nan) for g in groups]
        ax.bar(
            x + (i - (len(detectors) - 1) / 2) * width,
            heights,
            width,
            label=det,
            color=palette[det],
        )
    ax.set_xticks(x, groups, rotation=30, ha="right")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize="small", ncols=min(len(detectors), 4))
    fig.tight_layout()
    return fig


def curves(
    frame: pd.DataFrame,
    x: str,
    y: str,
    title: str,
    xlabel: str,
    ylabel: str,
    percent: tuple[bool, bool] = (False, True),
    marker: str = "o",
    palette: Palette | None = None,
) -> Figure:
    """One line per detector of ``y`` against ``x`` (e.g. detection probability vs
    range, precision vs recall); ``percent`` says which axes hold fractions to show
    as percentages."""
    fig = Figure(figsize=PAGE)
    ax = fig.subplots()
    palette = palette or colours(frame["detector"].unique())
    sx, sy = (100 if p else 1 for p in percent)
    for det, rows in frame.groupby("detector", sort=True):
        ax.plot(sx * rows[x], sy * rows[y], marker=marker, ms=3, label=det, color=palette[det])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if percent[0]:
        ax.set_xlim(0, 100)
    if percent[1]:
        ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if len(frame):
        ax.legend(fontsize="small")
    fig.tight_layout()
    return fig


def binned(
    frame: pd.DataFrame,
    label: str,
    y: str,
    title: str,
    xlabel: str,
    ylabel: str,
    palette: Palette | None = None,
) -> Figure:
    """One line per detector of the fraction ``y`` over ordered bins labelled ``label``
    (e.g. detection probability per range bin); empty bins (NaN) leave gaps."""
    fig = Figure(figsize=PAGE)
    ax = fig.subplots()
    palette = palette or colours(frame["detector"].unique())
    labels = list(dict.fromkeys(frame[label]))
    for det, rows in frame.groupby("detector", sort=True):
        values = rows.set_index(label)[y].reindex(labels).to_numpy(float)
        ax.plot(range(len(labels)), 100 * values, marker="o", ms=4, label=det, color=palette[det])
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    return fig


def precision_recall(frame: pd.DataFrame, palette: Palette | None = None) -> Figure:
    """Precision-recall curves from score-threshold sweeps.

    Parameters
    ----------
    frame : DataFrame
        Columns ``detector``, ``recall``, ``precision`` (fractions).
    """
    return curves(
        frame.sort_values(["detector", "recall"]),
        "recall",
        "precision",
        "Precision-recall (score-threshold sweep)",
        "recall (%)",
        "precision (%)",
        percent=(True, True),
        marker=".",
        palette=palette,
    )


def warning_times(
    frame: pd.DataFrame, reaction_time_s: float, palette: Palette | None = None
) -> Figure:
    """Warning time of each encounter per detector, against the pilot's reaction time.

    Parameters
    ----------
    frame : DataFrame
        Columns ``detector``, ``warning_s`` (NaN: never stably detected).
    reaction_time_s : float
        The line drawn: the experiment's ``[metrics.encounter] reaction_time_s``
        (12.5 s by default, the figure the reference paper cites).
    """
    fig = Figure(figsize=PAGE)
    ax = fig.subplots()
    detectors = sorted(frame["detector"].unique())
    palette = palette or colours(detectors)
    rng = np.random.default_rng(0)  # horizontal jitter of the dots only
    for i, det in enumerate(detectors):
        values = frame.loc[frame["detector"] == det, "warning_s"].to_numpy(float)
        seen = values[np.isfinite(values)]
        ax.scatter(i + rng.uniform(-0.15, 0.15, len(seen)), seen, s=14, color=palette[det])
        if len(seen):
            ax.hlines(np.median(seen), i - 0.3, i + 0.3, color="k", lw=1)
        missed = int((~np.isfinite(values)).sum())
        ax.annotate(
            f"missed {missed}/{len(values)}",
            (i, 0),
            ha="center",
            va="bottom",
            fontsize="small",
            xytext=(0, 2),
            textcoords="offset points",
        )
    ax.axhline(reaction_time_s, color="red", ls="--", lw=1)
    ax.annotate(
        f"{reaction_time_s:g} s pilot reaction time",
        (len(detectors) - 0.5, reaction_time_s),
        color="red",
        ha="right",
        va="bottom",
        fontsize="small",
    )
    ax.set_xticks(range(len(detectors)), detectors, rotation=20, ha="right")
    ax.set_ylabel("warning time: time to closest approach at first stable detection (s)")
    ax.set_title("Warning time per encounter (bar: median)")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def example_frames(
    examples: Sequence[tuple[str, np.ndarray, pd.DataFrame, pd.DataFrame]],
    detector_colours: dict[str, tuple],
) -> Figure:
    """A grid of example frames with truth (white) and detections (detector colour).

    Parameters
    ----------
    examples : sequence of (title, image, truth, detections)
        ``image`` BGR uint8; ``truth`` and ``detections`` hold boxes ``x0, y0, x1,
        y1`` of that frame (detections with a ``detector`` column).
    """
    n = len(examples)
    cols = min(n, 2)
    rows = max(1, int(np.ceil(n / cols)))
    fig = Figure(figsize=PAGE)
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, (title, image, truth, detections) in zip(axes.ravel(), examples):
        ax.imshow(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
        for box in truth.itertuples():
            _outline(ax, box, ec="white", lw=1.5, ls="--")
        for box in detections.itertuples():
            _outline(ax, box, ec=detector_colours.get(box.detector, "red"), lw=1.0)
        ax.set_title(title, fontsize="small")
    handles = [Line2D([], [], color="white", ls="--", label="truth")]
    handles += [Line2D([], [], color=c, label=d) for d, c in detector_colours.items()]
    leg = fig.legend(
        handles=handles,
        loc="lower center",
        ncols=min(len(handles), 6),
        fontsize="small",
        facecolor="0.6",
    )
    leg.get_frame().set_alpha(1.0)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def _outline(ax, box, **style) -> None:
    """Draw the outline of ``box`` (a row with x0, y0, x1, y1) on ``ax``."""
    ax.add_patch(Rectangle((box.x0, box.y0), box.x1 - box.x0, box.y1 - box.y0, fill=False, **style))
