"""A detector's operating point at a matched false-alarm rate, from stored scores.

Two detectors compare only at the same false-alarm rate: one that wins at its
own threshold can lose at another. The issue's rule (and the AOT challenge's
ranking limit of 0.5 false tracks per hour): choose each detector's score
threshold so that its false-track rate on intruder-free footage is at most a
target, then report every detect-and-avoid figure at that threshold.

With the false tracks of `metrics.false_tracks` (one peak score each) the rate
at threshold ``s`` (detections with ``score >= s`` kept) is
``#{peak >= s} / hours``. The operating threshold is the *lowest* one whose
rate is at most the target: with ``K = floor(target x hours)`` allowed tracks
and the peaks sorted in decreasing order ``p_1 >= p_2 >= ...``,

- if there are at most ``K`` tracks, every detection is kept (threshold
  ``-inf``: the detector has no more false tracks than allowed at any threshold);
- otherwise the threshold is the smallest float above ``p_{K+1}``
  (``numpy.nextafter``): every track tied with ``p_{K+1}`` goes, because a
  threshold cannot split a tie, so the rate may fall below the target.

No detection is re-run: only stored detections and their scores are used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from metrics.rates import rate_per_hour

#: Columns of `operating_points`.
POINT_COLUMNS: tuple[str, ...] = (
    "detector", "threshold", "false_tracks", "hours", "false_tracks_per_hour",
    "ci_low", "ci_high", "target_per_hour", "tracks_total", "distinct_scores", "note",
)  # fmt: skip

OPTION = "[metrics.daa] target_false_alarms_per_hour"


def check_target(target_per_hour: float) -> float:
    """The target false-track rate, checked (a positive finite number per hour).

    Raises
    ------
    ValueError
        Naming the config option and what to give instead.
    """
    if isinstance(target_per_hour, bool) or not isinstance(target_per_hour, int | float):
        raise ValueError(
            f"{OPTION} must be a number of false tracks per hour, got {target_per_hour!r}"
        )
    if not (math.isfinite(target_per_hour) and target_per_hour > 0):
        raise ValueError(
            f"{OPTION} must be a finite number > 0 (e.g. 0.5, the AOT ranking limit), got "
            f"{target_per_hour!r}: at 0 no detector could report anything"
        )
    return float(target_per_hour)


def check_hours(hours: float) -> float:
    """Hours of intruder-free footage, checked.

    Raises
    ------
    ValueError
        No footage: naming the config keys that add it.
    """
    if not (math.isfinite(hours) and hours > 0):
        raise ValueError(
            "an operating point at a matched false-alarm rate needs intruder-free footage, but "
            "this experiment has none (no 'none' sequence finished). Add intruder-free flights "
            "([dataset.params] include_none = true, none_flights = N, encounter.none_duration_s) "
            "or leave out [metrics.daa]"
        )
    return float(hours)


def threshold_for_rate(peaks: np.ndarray, hours: float, target_per_hour: float) -> float:
    """The lowest score threshold whose false-track rate is at most the target.

    Parameters
    ----------
    peaks : (N,) float ndarray
        Peak score of every false track (any order).
    hours : float
        Hours of intruder-free footage (> 0).
    target_per_hour : float
        Largest acceptable false tracks per hour (> 0).

    Returns
    -------
    float
        Keep detections with ``score >= threshold``; ``-inf`` keeps all.

    Examples
    --------
    Four false tracks in 2 h, at most 1 per hour allowed (2 tracks): the two
    highest stay, the third highest (0.5) is the first to go.

    >>> float(threshold_for_rate(np.array([0.9, 0.5, 0.7, 0.1]), 2.0, 1.0)) > 0.5
    True
    """
    target = check_target(target_per_hour)
    hours = check_hours(hours)
    peaks = np.asarray(peaks, dtype=float)
    if np.isnan(peaks).any():
        raise ValueError("false-track peak scores must not be NaN")
    allowed = math.floor(target * hours + 1e-9)
    if len(peaks) <= allowed:
        return -math.inf
    # The (allowed+1)-th largest peak, without sorting everything.
    kth = np.partition(peaks, len(peaks) - allowed - 1)[len(peaks) - allowed - 1]
    return float(np.nextafter(kth, math.inf))


def false_track_curve(peaks: np.ndarray, hours: float) -> pd.DataFrame:
    """False tracks per hour at every threshold where the count changes.

    Returns
    -------
    pandas.DataFrame
        ``threshold`` (each distinct peak, decreasing, then ``-inf`` is implied by
        the last row), ``false_tracks`` (peaks >= threshold), ``per_hour``.
    """
    hours = check_hours(hours)
    values, counts = np.unique(np.asarray(peaks, dtype=float), return_counts=True)
    values, counts = values[::-1], counts[::-1]
    cum = np.cumsum(counts)
    return pd.DataFrame({"threshold": values, "false_tracks": cum, "per_hour": cum / hours})


@dataclass(frozen=True)
class OperatingPoint:
    """One detector's operating point (see `operating_points`)."""

    detector: str
    threshold: float
    false_tracks: int
    hours: float
    false_tracks_per_hour: float
    ci_low: float
    ci_high: float
    target_per_hour: float
    tracks_total: int
    distinct_scores: int
    note: str


def operating_point(
    detector: str,
    peaks: np.ndarray,
    scores: np.ndarray,
    hours: float,
    target_per_hour: float,
    confidence: float = 0.95,
) -> OperatingPoint:
    """The operating point of one detector.

    Parameters
    ----------
    detector : str
    peaks : (N,) float ndarray
        Peak scores of its false tracks on the intruder-free footage.
    scores : (M,) float ndarray
        Scores of all its stored detections (to tell whether its scores carry
        information: one distinct value means one operating point).
    hours : float
        Hours of intruder-free footage it processed.
    target_per_hour : float
    confidence : float
        Level of the Garwood interval of the achieved rate.
    """
    threshold = threshold_for_rate(peaks, hours, target_per_hour)
    peaks = np.asarray(peaks, dtype=float)
    kept = int((peaks >= threshold).sum())
    rate, low, high = rate_per_hour(kept, hours, confidence)
    distinct = len(np.unique(np.asarray(scores, dtype=float)))
    if len(peaks) == 0:
        note = "no false track at any threshold: every detection kept"
    elif threshold == -math.inf:
        note = "at most the target at every threshold: every detection kept"
    elif distinct <= 1:
        note = (
            "no useful scores (one value): one operating point; above the target it reports nothing"
        )
    elif not np.isfinite(threshold) or kept == 0:
        note = "only a threshold above every false track meets the target"
    else:
        note = ""
    return OperatingPoint(
        detector, threshold, kept, hours, rate, low, high, float(target_per_hour), len(peaks),
        distinct, note,
    )  # fmt: skip


def operating_points(
    tracks: pd.DataFrame,
    detections: pd.DataFrame,
    hours: dict[str, float],
    target_per_hour: float,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """The operating point of every detector in ``hours``.

    Parameters
    ----------
    tracks : pandas.DataFrame
        `metrics.false_tracks.false_tracks` of the intruder-free footage.
    detections : pandas.DataFrame
        Every stored detection (``detector, score``), for the distinct scores.
    hours : dict of str to float
        Detector to hours of intruder-free footage it processed.
    target_per_hour : float
    confidence : float

    Returns
    -------
    pandas.DataFrame
        One row per detector, the columns of `POINT_COLUMNS`.
    """
    check_target(target_per_hour)
    rows = []
    for name in sorted(hours):
        peaks = tracks.loc[tracks["detector"] == name, "peak_score"].to_numpy(float)
        scores = detections.loc[detections["detector"] == name, "score"].to_numpy(float)
        point = operating_point(name, peaks, scores, hours[name], target_per_hour, confidence)
        rows.append(point.__dict__)
    return pd.DataFrame(rows, columns=list(POINT_COLUMNS))
