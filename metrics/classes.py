"""Class-aware scoring of real footage: targets, ignored classes and false alarms.

Real clips show airborne objects that are not aircraft to avoid. The Halmstad
clips label airplanes, helicopters, drones and birds; the Airborne Object Tracking
challenge (AOT) scores a detection on a bird as neither a hit nor a false alarm.
So, per label class:

- a class in ``ignored`` (default: ``bird``) is "don't care": missing it is no FN,
  and a detection that the matching rule pairs with it (and that serves no counted
  target) is neither TP nor FP;
- every other class (airplane, helicopter, drone) is a target, counted as in the
  paper's protocol (`metrics.counting`, `metrics.matching`; its own don't-care
  rules, too small or hidden, still apply);
- every detection matched to nothing is a false alarm.

The class of a truth row is its sequence's label (``meta["label"]`` of the
Halmstad adapter: one class per clip). A clip that labels two classes would need
the class per truth row, which the truth table does not carry.

False alarms per hour are counted per clip with Garwood's exact Poisson interval
(`metrics.rates.rate_per_hour`), so the rate on a 10 s clip carries its
uncertainty.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from metrics.counting import count_detectors
from metrics.footage import SECONDS_PER_HOUR, footage_seconds
from metrics.matching import (
    MatchParams,
    counted_targets,
    prepare,
)
from metrics.protocol import scores_from_counts
from metrics.rates import rate_per_hour

#: Classes scored as neither hit nor false alarm by default (the AOT convention).
IGNORED_CLASSES: tuple[str, ...] = ("bird",)


def label_classes(meta: pd.DataFrame) -> dict[str, str] | None:
    """Sequence name to its label class (``meta["label"]`` of labelled footage such as
    the Halmstad clips), or None when the sequences carry no label class."""
    if "label" not in meta.columns:
        return None
    labels = meta.set_index("sequence")["label"].astype(str)
    return None if (labels == "").all() else labels.to_dict()


def class_counts(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    classes: Mapping[str, str],
    params: MatchParams | None = None,
    ignored: Sequence[str] = IGNORED_CLASSES,
    detectors: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per-frame TP/FP/FN/TN with the targets of ``ignored`` classes as don't care.

    Parameters
    ----------
    truth, detections, frames : pandas.DataFrame
        The tables of `metrics.validation`.
    classes : mapping of str to str
        Sequence id to its label class (``"airplane"``, ``"bird"``, ...); every
        sequence of ``frames`` must have one.
    params : MatchParams, optional
        The matching rule (default ``MatchParams()``, the paper's).
    ignored : sequence of str
        Classes whose targets are don't care (default ``("bird",)``).
    detectors : sequence of str, optional
        Detectors to score (default: those in ``detections``).

    Returns
    -------
    counts : pandas.DataFrame
        ``detector, sequence, frame, tp, fp, fn, tn``: one row per frame per detector.
    status : pandas.DataFrame
        The validated detections with ``status`` (``"tp"``, ``"fp"``, ``"ignored"``).

    Raises
    ------
    ValueError
        A sequence of ``frames`` without a class (the message names it and the
        sequences that have one), or bad tables (`metrics.validation`).
    """
    params = params or MatchParams()
    prep = prepare(truth, detections, frames, None if detectors is None else list(detectors))
    sequences = prep.frames["sequence"].unique()
    missing = [s for s in sequences if s not in classes]
    if missing:
        raise ValueError(
            f"classes: sequences {missing} have no label class; classes are given for "
            f"{sorted(classes) or 'no sequence'}"
        )
    tclass = prep.truth["sequence"].map(dict(classes)).to_numpy(dtype=object)
    counted = counted_targets(prep.truth, params) & ~np.isin(tclass, list(ignored))
    counts_df, status = count_detectors(prep, params, counted)
    return counts_df, prep.detections.assign(status=status)


def clip_table(
    counts: pd.DataFrame,
    frames: pd.DataFrame,
    classes: Mapping[str, str],
    fps: float | None = None,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """One row per detector and clip: P/R/F and false alarms per hour with its interval.

    Parameters
    ----------
    counts : pandas.DataFrame
        `class_counts` output.
    frames : pandas.DataFrame
        ``sequence, frame, t`` of the scored frames (the footage's length).
    classes : mapping of str to str
        Sequence id to label class.
    fps : float, optional
        Frame rate, if ``t`` alone cannot tell a clip's length.
    confidence : float
        Level of the Garwood interval (default 0.95).

    Returns
    -------
    pandas.DataFrame
        ``detector, clip, label, frames, tp, fp, fn, precision, recall, f_score,
        hours, false_alarms_per_hour, fa_low, fa_high`` (scores are fractions, NaN
        where undefined: recall on a clip with no counted target).
    """
    seconds = footage_seconds(frames, fps)
    summed = counts.groupby(["detector", "sequence"], sort=True)[["tp", "fp", "fn"]].sum()
    n = counts.groupby(["detector", "sequence"], sort=True).size()
    rows = []
    for (detector, seq), row in summed.iterrows():
        hours = float(seconds[seq]) / SECONDS_PER_HOUR
        tp, fp, fn = int(row["tp"]), int(row["fp"]), int(row["fn"])
        s = scores_from_counts(tp, fp, fn, 0)
        rate, low, high = rate_per_hour(fp, hours, confidence)
        rows.append(
            {
                "detector": detector,
                "clip": seq,
                "label": classes[seq],
                "frames": int(n[(detector, seq)]),
                "tp": tp,
                "fp": fp,
                "fn": fn,
                "precision": float(s["precision"]),
                "recall": float(s["recall"]),
                "f_score": float(s["f_score"]),
                "hours": hours,
                "false_alarms_per_hour": rate,
                "fa_low": low,
                "fa_high": high,
            }
        )
    return pd.DataFrame(rows)


def class_false_alarms(
    counts: pd.DataFrame,
    frames: pd.DataFrame,
    classes: Mapping[str, str],
    fps: float | None = None,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """False alarms per hour per detector and clip class, pooled over its clips.

    Returns
    -------
    pandas.DataFrame
        ``detector, label, clips, false_alarms, hours, per_hour, low, high``.
    """
    seconds = footage_seconds(frames, fps)
    fp = counts.groupby(["detector", "sequence"], sort=True)["fp"].sum().reset_index()
    fp["label"] = fp["sequence"].map(dict(classes))
    fp["seconds"] = fp["sequence"].map(seconds)
    rows = []
    for (detector, label), group in fp.groupby(["detector", "label"], sort=True):
        count = int(group["fp"].sum())
        hours = float(group["seconds"].sum()) / SECONDS_PER_HOUR
        rate, low, high = rate_per_hour(count, hours, confidence)
        rows.append(
            {
                "detector": detector,
                "label": label,
                "clips": len(group),
                "false_alarms": count,
                "hours": hours,
                "per_hour": rate,
                "low": low,
                "high": high,
            }
        )
    return pd.DataFrame(rows)
