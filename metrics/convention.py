"""The paper's counting convention, inferred from its published scores.

The paper prints precision, recall and accuracy per sequence (its Table 1) but
not the counts. With Eqs. 5-7,

    P = TP / (TP + FP),   R = TP / (TP + FN),   A = (TP + TN) / (TP + TN + FP + FN),

the counts are fixed up to a common scale: with ``TP = 1``,

    FP = (1 - P) / P,   FN = (1 - R) / R,   TN = (A (1 + FP + FN) - 1) / (1 - A).

The share of true-negative frames among the frames with a target or a true
negative, ``TN / (TN + TP + FN)`` (one target per frame), says how many frames
the paper counted as having no target. Its median is 69 % for head-on, 32 %
close-in and 36 % crossing: most head-on frames (a distant intruder) were counted
as empty, which fits "Objects smaller than this size [32 pixels wide] are not
recognised" (section 4.1). `no_target_share` gives the same share for the
simulator's clips under a candidate `MatchParams.min_target_px`, so the value can
be chosen from this evidence (README, "What it finds").
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from metrics.matching import MatchParams, counted_targets
from metrics.validation import validate_frames, validate_truth


def solve_counts(
    precision: np.ndarray | float,
    recall: np.ndarray | float,
    accuracy: np.ndarray | float,
    tp: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """FP, FN and TN that give the scores with ``tp`` true positives.

    Parameters
    ----------
    precision, recall, accuracy : array_like
        Fractions in (0, 1] (``accuracy < 1``), broadcast together.
    tp : float
        The true positives (the scale of the answer), default 1.

    Returns
    -------
    fp, fn, tn : ndarray of float
        Counts relative to ``tp`` (not integers: the scores are rounded).

    Raises
    ------
    ValueError
        A precision or recall outside (0, 1] or an accuracy outside [0, 1).

    Examples
    --------
    >>> [float(x[()]) for x in solve_counts(0.5, 0.5, 0.5)]
    [1.0, 1.0, 1.0]
    """
    p, r, a = (np.asarray(x, float) for x in (precision, recall, accuracy))
    for name, x, ok in (
        ("precision", p, (p > 0) & (p <= 1)),
        ("recall", r, (r > 0) & (r <= 1)),
        ("accuracy", a, (a >= 0) & (a < 1)),
    ):
        if not np.all(ok):
            bad = x[~ok] if x.ndim else x
            raise ValueError(
                f"solve_counts: {name} must be in {'[0, 1)' if name == 'accuracy' else '(0, 1]'}"
                f" (a fraction), got {np.ravel(bad)[0]!r}"
            )
    fp = tp * (1.0 - p) / p
    fn = tp * (1.0 - r) / r
    tn = (a * (tp + fp + fn) - tp) / (1.0 - a)
    return fp, fn, tn


def published_tn_share(table: pd.DataFrame | None = None) -> pd.DataFrame:
    """The counts implied by every row of the paper's Table 1.

    Parameters
    ----------
    table : DataFrame, optional
        The published tables (`metrics.paper_tables.load_published` layout, scores in
        percent); default the vendored copy.

    Returns
    -------
    DataFrame
        One row per Table 1 row: ``environment, scenario, altitude, fp, fn, tn``
        (with TP = 1), ``tn_share`` = TN / (TN + TP + FN) and ``fp_per_frame`` =
        FP / (TN + TP + FN).
    """
    if table is None:
        from metrics.paper_tables import load_published

        table = load_published()
    t1 = table[table["table"].astype(str) == "1"]
    fp, fn, tn = solve_counts(
        t1["precision"].to_numpy(float) / 100,
        t1["recall"].to_numpy(float) / 100,
        t1["accuracy"].to_numpy(float) / 100,
    )
    frames = tn + 1.0 + fn
    out = t1[["environment", "scenario", "altitude"]].reset_index(drop=True)
    out["fp"], out["fn"], out["tn"] = fp, fn, tn
    out["tn_share"] = tn / frames
    out["fp_per_frame"] = fp / frames
    return out


def no_target_share(
    truth: pd.DataFrame, frames: pd.DataFrame, params: MatchParams | None = None
) -> pd.DataFrame:
    """Per sequence, the share of frames without a counted target under ``params``.

    With no false positives this is the true-negative share `published_tn_share`
    computes for the paper (an upper bound otherwise).

    Parameters
    ----------
    truth, frames : DataFrame
        The truth and frame tables (`metrics` layout).
    params : MatchParams, optional
        Which targets count (``min_size_px``, ``min_visible``, ``min_target_px``).

    Returns
    -------
    DataFrame
        ``sequence, frames, no_target, share``, one row per sequence of ``frames``.
    """
    params = params if params is not None else MatchParams()
    frames_v, index = validate_frames(frames)
    truth_v, _ = validate_truth(truth, frames_v, index)
    counted = truth_v[counted_targets(truth_v, params)]
    with_target = counted.groupby("sequence")["frame"].nunique()
    n = frames_v.groupby("sequence")["frame"].nunique()
    out = pd.DataFrame({"frames": n})
    out["no_target"] = out["frames"] - with_target.reindex(out.index).fillna(0).astype(int)
    out["share"] = out["no_target"] / out["frames"]
    return out.rename_axis("sequence").reset_index()
