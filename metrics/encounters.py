"""Encounter and safety metrics: when was each intruder first seen, and was it in time?

Frame counts say how often a detector is right; a pilot needs to know whether the
intruder was found early enough to avoid it. Per detector, sequence and target:

- **first stable detection**: the first frame at which the target has been hit in
  at least ``m`` of the last ``n`` processed frames (frames where the target is not
  in the truth count as misses; a window is shorter at the target's first frames);
  its time, its range, and the time to closest approach left at that moment —
  the **warning time** — judged against the 12.5 s a pilot needs to see, decide and
  manoeuvre (the reaction time the reference paper cites, Sec. 2, from its ref.
  [21]);
- **detection probability** against range and against apparent size (bins);
- **false alarms per hour** of footage;
- the **stable-early rate** (`stable_early_rate`): the share of targets with a
  known range that are first *stably* detected at a range of at least 300 m or
  less than 3 s after they appeared. Its two constants are the AOT challenge's,
  but it is not the AOT encounter detection rate (EDR), which segments
  encounters and hits half of a 30-frame window with any detection
  (`metrics.aot`); the two have different names in every table.

A "hit" is the matching's (`metrics.matching`): a counted target matched one-to-one,
or a don't-care target (too small, mostly hidden) that some unmatched detection
hits — an early detection of a 1-pixel intruder is exactly what these metrics
should credit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from metrics.footage import SECONDS_PER_HOUR, footage_seconds
from metrics.matching import FP, MatchResult
from metrics.protocol import ratio
from plumbing.params import param, validate

#: Default range bins in metres (the last bin is open-ended).
RANGE_BINS_M: tuple[float, ...] = (0, 250, 500, 750, 1000, 1500, 2000, 3000, math.inf)
#: Default apparent-size bins in pixels (longer side of the target's box).
SIZE_BINS_PX: tuple[float, ...] = (0, 2, 4, 8, 16, 32, 64, 128, math.inf)


@dataclass(frozen=True)
class EncounterMetricsParams:
    """Parameters of the encounter metrics.

    Attributes
    ----------
    m, n : int
        A target is stably detected once it was hit in at least ``m`` of the last
        ``n`` frames. Default 3 of 5: the classic M-of-N confirmation of radar
        tracking, which rejects a one- or two-frame noise blob yet costs at most
        a few frames (1/6 s at 30 fps) against a 12.5 s budget.
    reaction_time_s : float
        Warning time a pilot needs (s). Default 12.5, the figure the reference
        paper cites (FAA AC 90-48: 12.5 s to see, recognise, decide and manoeuvre).
    edr_range_m : float
        Stable-early rate (`stable_early_rate`; the field keeps its old name so
        that stored manifests and configs stay readable): a first stable
        detection at this range or farther counts. Default 300 (the AOT scorer's
        range).
    edr_within_s : float
        Stable-early rate: a first stable detection less than this long after the
        target appeared counts.
        Default 3 (AOT: 30 frames at its 10 fps).
    confidence : float
        Level of the Wilson intervals of detection probabilities. Default 0.95.
    """

    m: int = param(3, integer=True, ge=1)
    n: int = param(5, integer=True, ge=1)
    reaction_time_s: float = param(12.5, ge=0, finite=True)
    edr_range_m: float = param(300.0, ge=0, finite=True)
    edr_within_s: float = param(3.0, ge=0, finite=True)
    confidence: float = param(0.95, gt=0, lt=1)

    def __post_init__(self) -> None:
        validate(self, [("m", lambda: self.m <= self.n, f"<= n ({self.n!r})")])


def first_detections(
    result: MatchResult, params: EncounterMetricsParams | None = None
) -> pd.DataFrame:
    """First stable detection of every target, per detector.

    Parameters
    ----------
    result : MatchResult
        From `metrics.matching.match`.
    params : EncounterMetricsParams, optional

    Returns
    -------
    pandas.DataFrame
        One row per detector, sequence and target: ``detector, sequence, target,
        collision, first_frame, first_t, last_frame, frames`` (truth rows), ``hits``,
        ``min_range_m``, ``detected`` (bool), ``detect_frame`` (Int64), ``detect_t``,
        ``latency_s`` (detect_t - first_t), ``detect_range_m``, ``detect_size_px``,
        ``warning_s`` (``ttc_s`` at the detection), ``in_time`` (boolean, NA when
        detected but the time to closest approach is unknown; False when never
        detected).
    """
    params = params or EncounterMetricsParams()
    frames = result.frames
    seq_frames = {s: g["frame"].to_numpy() for s, g in frames.groupby("sequence", sort=True)}
    rows = []
    targets = result.targets.sort_values(["detector", "sequence", "target", "frame"], kind="stable")
    for (detector, seq, target), g in targets.groupby(
        ["detector", "sequence", "target"], sort=False
    ):
        all_frames = seq_frames[seq]
        pos = np.searchsorted(all_frames, g["frame"].to_numpy())
        span = pos[-1] - pos[0] + 1
        hit = np.zeros(span, dtype=np.int64)
        hit[pos - pos[0]] = g["hit"].to_numpy(dtype=bool)
        cs = np.concatenate([[0], np.cumsum(hit)])
        k = np.arange(span)
        window = cs[k + 1] - cs[np.maximum(0, k + 1 - params.n)]
        stable = np.flatnonzero(window >= params.m)
        row = {
            "detector": detector,
            "sequence": seq,
            "target": target,
            "collision": bool(g["collision"].any()),
            "first_frame": int(g["frame"].iloc[0]),
            "first_t": float(g["t"].iloc[0]),
            "last_frame": int(g["frame"].iloc[-1]),
            "frames": len(g),
            "hits": int(g["hit"].sum()),
            "min_range_m": float(g["range_m"].min()) if g["range_m"].notna().any() else np.nan,
            "detected": len(stable) > 0,
            "detect_frame": pd.NA,
            "detect_t": np.nan,
            "latency_s": np.nan,
            "detect_range_m": np.nan,
            "detect_size_px": np.nan,
            "warning_s": np.nan,
            "in_time": False,
        }
        if len(stable):
            # The window count first reaches m on a hit, so the truth row exists.
            at = g.iloc[int(np.searchsorted(pos - pos[0], stable[0]))]
            warning = float(at["ttc_s"])
            row.update(
                detect_frame=int(at["frame"]),
                detect_t=float(at["t"]),
                latency_s=float(at["t"]) - row["first_t"],
                detect_range_m=float(at["range_m"]),
                detect_size_px=float(at["size_px"]),
                warning_s=warning,
                in_time=pd.NA if math.isnan(warning) else warning >= params.reaction_time_s,
            )
        rows.append(row)
    columns = [
        "detector", "sequence", "target", "collision", "first_frame", "first_t",
        "last_frame", "frames", "hits", "min_range_m", "detected", "detect_frame",
        "detect_t", "latency_s", "detect_range_m", "detect_size_px", "warning_s", "in_time",
    ]  # fmt: skip
    out = pd.DataFrame(rows, columns=columns)
    return out.astype({"detect_frame": "Int64", "in_time": "boolean", "detected": bool})


def _wilson(hits: int, n: int, confidence: float) -> tuple[float, float]:
    if n == 0:
        return (np.nan, np.nan)
    ci = binomtest(hits, n).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def detection_probability(
    result: MatchResult,
    by: Literal["range", "size"] = "range",
    bins: tuple[float, ...] | list[float] | None = None,
    params: EncounterMetricsParams | None = None,
) -> pd.DataFrame:
    """Fraction of target-frames hit, per detector and bin of range or apparent size.

    Targets mostly hidden (``visible`` below the matching's ``min_visible``) are left
    out: no detector can be expected to see them. Targets too small to count are
    kept (they are the far end of these curves). For ``by="range"`` rows with an
    unknown range are left out.

    Parameters
    ----------
    result : MatchResult
    by : {"range", "size"}
        Bin by ``range_m`` (metres) or by apparent size (longer side, pixels).
    bins : sequence of float, optional
        Increasing bin edges, left-closed ``[lo, hi)``; default `RANGE_BINS_M` or
        `SIZE_BINS_PX`.
    params : EncounterMetricsParams, optional
        For the confidence level.

    Returns
    -------
    pandas.DataFrame
        ``detector, bin`` (label ``"[lo, hi)"``), ``lo, hi, targets`` (target-frames),
        ``hits, pd`` (NaN for an empty bin), ``ci_low, ci_high`` (Wilson interval).
    """
    params = params or EncounterMetricsParams()
    if by not in ("range", "size"):
        raise ValueError(f"by must be 'range' or 'size', got {by!r}")
    column = "range_m" if by == "range" else "size_px"
    edges = np.asarray(
        bins if bins is not None else (RANGE_BINS_M if by == "range" else SIZE_BINS_PX), dtype=float
    )
    if edges.ndim != 1 or len(edges) < 2 or np.any(np.diff(edges) <= 0) or np.isnan(edges).any():
        raise ValueError(f"bins must be at least two increasing edges, got {list(edges)}")
    t = result.targets
    t = t[(t["visible"] >= result.params.min_visible) & t[column].notna()]
    rows = []
    for detector in result.detectors:
        values = t.loc[t["detector"] == detector, column].to_numpy(dtype=float)
        hit = t.loc[t["detector"] == detector, "hit"].to_numpy(dtype=bool)
        which = np.searchsorted(edges, values, side="right") - 1
        inside = (which >= 0) & (which < len(edges) - 1)
        n = np.bincount(which[inside], minlength=len(edges) - 1)
        k = np.bincount(which[inside], weights=hit[inside], minlength=len(edges) - 1).astype(int)
        for i in range(len(edges) - 1):
            lo, hi = _wilson(int(k[i]), int(n[i]), params.confidence)
            rows.append(
                {
                    "detector": detector,
                    "bin": f"[{edges[i]:g}, {edges[i + 1]:g})",
                    "lo": edges[i],
                    "hi": edges[i + 1],
                    "targets": int(n[i]),
                    "hits": int(k[i]),
                    "pd": k[i] / n[i] if n[i] else np.nan,
                    "ci_low": lo,
                    "ci_high": hi,
                }
            )
    return pd.DataFrame(
        rows, columns=["detector", "bin", "lo", "hi", "targets", "hits", "pd", "ci_low", "ci_high"]
    )


def false_alarms_per_hour(
    result: MatchResult, by: Literal["detector", "sequence"] = "detector", fps: float | None = None
) -> pd.DataFrame:
    """False positives (the protocol's FP) per hour of processed footage.

    Parameters
    ----------
    result : MatchResult
    by : {"detector", "sequence"}
        One row per detector, or per detector and sequence.
    fps : float, optional
        Frame rate, if the frames table alone cannot tell the footage's length (see
        `metrics.footage.footage_seconds`).

    Returns
    -------
    pandas.DataFrame
        ``detector`` [, ``sequence``], ``false_alarms, hours, per_hour`` (NaN for no
        footage).
    """
    if by not in ("detector", "sequence"):
        raise ValueError(f"by must be 'detector' or 'sequence', got {by!r}")
    seconds = footage_seconds(result.frames, fps)
    fp = result.detections[result.detections["status"] == FP]
    rows = []
    for detector in result.detectors:
        mine = fp[fp["detector"] == detector]
        if by == "detector":
            groups = [(None, len(mine), float(seconds.sum()))]
        else:
            per = mine.groupby("sequence").size()
            groups = [(s, int(per.get(s, 0)), float(sec)) for s, sec in seconds.items()]
        for seq, n_fp, sec in groups:
            hours = sec / SECONDS_PER_HOUR
            row = {"detector": detector}
            if by == "sequence":
                row["sequence"] = seq
            row.update(
                false_alarms=n_fp, hours=hours, per_hour=n_fp / hours if hours > 0 else np.nan
            )
            rows.append(row)
    columns = [
        "detector",
        *(["sequence"] if by == "sequence" else []),
        "false_alarms",
        "hours",
        "per_hour",
    ]
    return pd.DataFrame(rows, columns=columns)


def stable_early_rate(
    first: pd.DataFrame, params: EncounterMetricsParams | None = None
) -> pd.DataFrame:
    """The stable-early rate, from `first_detections`: the share of encounters first
    stably detected early enough.

    An encounter is a target with a known range; it counts as detected early when
    its first stable detection came at ``detect_range_m >= edr_range_m`` or with
    ``latency_s < edr_within_s`` (the constants of the AOT challenge's scorer,
    "latency < 30 frames"; not the AOT EDR itself, `metrics.aot.scores`).

    Returns
    -------
    pandas.DataFrame
        Indexed by ``detector``: ``encounters, detected, stable_early_rate`` (NaN
        without encounters).
    """
    params = params or EncounterMetricsParams()
    known = first[first["min_range_m"].notna()]
    early = known["detected"] & (
        (known["detect_range_m"] >= params.edr_range_m) | (known["latency_s"] < params.edr_within_s)
    )
    out = (
        known.assign(early=early.astype(int))
        .groupby("detector", sort=True)
        .agg(encounters=("early", "size"), detected=("early", "sum"))
        .reindex(sorted(first["detector"].unique()), fill_value=0)
    )
    out["stable_early_rate"] = ratio(out["detected"].to_numpy(), out["encounters"].to_numpy())
    return out
