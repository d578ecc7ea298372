"""Detection timelines: per sequence, one row per detector over the frames — when
a target is present, when it is detected, when the detector raises a false alarm —
with the time to closest approach (or the range, or the time) under the frame
numbers of the axis.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from reports.figures import PAGE

PANELS_PER_PAGE = 6  # 3 rows x 2 columns
PRESENT, DETECTED, FALSE_ALARM = "0.82", "tab:green", "tab:red"


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(start, length)`` of each run of True in ``mask``.

    >>> runs(np.array([0, 1, 1, 0, 1], bool))
    [(1, 2), (4, 1)]
    """
    padded = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b - a)) for a, b in zip(edges[::2], edges[1::2])]


def sequence_tracks(
    sequence: str,
    frames: np.ndarray,
    targets: pd.DataFrame,
    detections: pd.DataFrame,
    detectors: Sequence[str],
) -> dict[str, dict[str, np.ndarray]]:
    """Per detector, boolean arrays over ``frames`` (sorted frame numbers):
    ``present`` (a counted target in view), ``detected`` (one hit), ``false_alarm``
    (at least one false positive)."""
    pos = {int(f): i for i, f in enumerate(frames)}
    out = {}
    t_seq = targets[(targets["sequence"] == sequence) & targets["counted"].astype(bool)]
    d_seq = detections[(detections["sequence"] == sequence) & (detections["status"] == "fp")]
    for name in detectors:
        tracks = {k: np.zeros(len(frames), bool) for k in ("present", "detected", "false_alarm")}
        t = t_seq[t_seq["detector"] == name]
        idx = np.array([pos[f] for f in t["frame"]], dtype=np.int64)
        tracks["present"][idx] = True
        tracks["detected"][idx[t["hit"].to_numpy(bool)]] = True
        d = d_seq[d_seq["detector"] == name]
        tracks["false_alarm"][[pos[f] for f in d["frame"].unique() if f in pos]] = True
        out[name] = tracks
    return out


def axis_labels(
    sequence_truth: pd.DataFrame, frames: np.ndarray, times: np.ndarray, ticks: np.ndarray
) -> tuple[list[str], str]:
    """Tick labels at frames ``ticks``: the frame and, under it, the time to closest
    approach (else the range, else the time), and the axis label saying which."""
    ttc = sequence_truth.groupby("frame")["ttc_s"].min()
    rng = sequence_truth.groupby("frame")["range_m"].min()
    t_of = dict(zip(frames.tolist(), times.tolist()))
    if np.isfinite(ttc.to_numpy(float)).any():
        # Time to closest approach falls with time: extrapolate from one known frame.
        known = ttc.dropna()
        t_cpa = float(known.iloc[0]) + t_of.get(int(known.index[0]), 0.0)
        second = [f"{t_cpa - t_of.get(int(f), np.nan):.1f} s" for f in ticks]
        what = "frame / time to closest approach"
    elif np.isfinite(rng.to_numpy(float)).any():
        second = ["" if pd.isna(rng.get(int(f))) else f"{rng.get(int(f)):.0f} m" for f in ticks]
        what = "frame / range"
    else:
        second = [f"{t_of.get(int(f), np.nan):.1f} s" for f in ticks]
        what = "frame / time"
    return [f"{int(f)}\n{b}" for f, b in zip(ticks, second)], what


def timeline_pages(
    sequences: Sequence[str],
    frames: pd.DataFrame,
    truth: pd.DataFrame,
    targets: pd.DataFrame,
    detections: pd.DataFrame,
    detectors: Sequence[str],
) -> list[Figure]:
    """Timelines of every sequence, `PANELS_PER_PAGE` per page.

    Parameters
    ----------
    sequences : sequence of str
    frames : DataFrame
        ``sequence, frame, t``.
    truth : DataFrame
        The truth table (``ttc_s``, ``range_m`` for the top axis).
    targets, detections : DataFrame
        `metrics.matching.MatchResult.targets` and ``.detections`` of all detectors.
    detectors : sequence of str
    """
    pages = []
    by_seq = dict(iter(frames.groupby("sequence", sort=False)))
    truth_by_seq = dict(iter(truth.groupby("sequence", sort=False)))
    for start in range(0, len(sequences), PANELS_PER_PAGE):
        chunk = sequences[start : start + PANELS_PER_PAGE]
        fig = Figure(figsize=PAGE)
        page = start // PANELS_PER_PAGE + 1
        n_pages = -(-len(sequences) // PANELS_PER_PAGE)
        fig.suptitle(
            f"Detection timelines ({page} of {n_pages}): target present (grey), detected "
            "(green), false alarm (red)",
            fontsize=10,
            x=0.04,
            ha="left",
        )
        # Fixed margins, not tight_layout: it costs more than drawing the page.
        axes = fig.subplots(
            3,
            2,
            squeeze=False,
            gridspec_kw={"left": 0.12, "right": 0.98, "top": 0.9, "bottom": 0.07,
                         "wspace": 0.28, "hspace": 0.62},
        ).ravel()  # fmt: skip
        for ax in axes[len(chunk) :]:
            ax.axis("off")
        for ax, seq in zip(axes, chunk):
            f = by_seq.get(seq)
            if f is None or not len(f):
                ax.axis("off")
                continue
            f = f.sort_values("frame")
            fr, times = f["frame"].to_numpy(), f["t"].to_numpy(float)
            tracks = sequence_tracks(seq, fr, targets, detections, detectors)
            for i, name in enumerate(detectors):
                tr = tracks[name]
                y = len(detectors) - 1 - i
                for key, colour, (lo, hi) in (
                    ("present", PRESENT, (0.05, 0.75)),
                    ("detected", DETECTED, (0.05, 0.75)),
                    ("false_alarm", FALSE_ALARM, (-0.35, 0.28)),
                ):
                    spans = [(int(fr[a]), int(fr[a + n - 1]) - int(fr[a]) + 1)
                             for a, n in runs(tr[key])]  # fmt: skip
                    if spans:
                        ax.broken_barh(spans, (y + lo - 0.4, hi), color=colour, lw=0)
            ax.set_yticks(range(len(detectors)), list(reversed(detectors)), fontsize=6)
            ax.set_ylim(-0.8, len(detectors) - 0.2)
            ax.set_xlim(fr[0], fr[-1] + 1)
            ticks = np.unique(np.linspace(fr[0], fr[-1], 6).round().astype(int))
            labels, what = axis_labels(truth_by_seq.get(seq, truth.iloc[0:0]), fr, times, ticks)
            ax.set_xticks(ticks, labels)
            ax.tick_params(axis="x", labelsize=6, pad=1)
            ax.tick_params(axis="y", length=0)
            ax.set_xlabel(what, fontsize=6, labelpad=1)
            ax.set_title(seq, fontsize=7, pad=3)
        fig.legend(
            handles=[
                Patch(color=PRESENT, label="target present"),
                Patch(color=DETECTED, label="detected"),
                Patch(color=FALSE_ALARM, label="false alarm"),
            ],
            loc="upper right",
            ncols=3,
            fontsize=7,
        )
        pages.append(fig)
    return pages
