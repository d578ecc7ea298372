"""Detect-and-avoid scores: every detector at a matched false-alarm rate.

The detect-and-avoid (DAA) evaluation (README, "Detect-and-avoid comparison"),
from stored tables only:

1. **False alarms** on the intruder-free (``scenario = none``) footage are
   counted in false tracks (`metrics.false_tracks`) per hour, with a Garwood 95 %
   interval (`metrics.rates`).
2. **Operating point**: each detector's score threshold is the lowest whose
   false-track rate is at most ``target_false_alarms_per_hour``
   (`metrics.operating_point`); every figure below is computed from the stored
   detections with ``score >= threshold``, nothing is re-run.
3. **Warning time, honestly** (`warning_table`): the warning of a target is the
   time to closest approach left at its first stable detection (``m`` hits in
   the last ``n`` frames, `metrics.encounters`). It is **censored** when the
   target was already in view at the sequence's first frame and the detection
   came at the earliest frame a stable detection was possible (its ``m``-th
   frame): the true warning could be longer than the clip allowed. "In time"
   (at least ``reaction_time_s``) is counted only over encounters where it was
   **geometrically possible**: the largest possible warning (the sequence's
   ``max_warning_s`` from the simulator — the target in view and at least 1 px
   — else the time to closest approach at the first truth row at least 1 px
   wide) is at least ``reaction_time_s``.
4. **One name per metric**: ``aot_edr`` is the Airborne Object Tracking
   challenge's encounter detection rate with its published constants (encounters
   within 700 m, valid when closer than 330 m and at least 30 rows long,
   detected when half of a 30-frame window is hit, at >= 300 m or within 3 s of
   the encounter's start; `metrics.aot`), any detection counting, split by the
   sequence's ``horizon`` (below / above); ``aot_edr_ranked`` is the challenge's
   ranking variant, which needs one track id in 15 of the 30 frames — NaN, with
   a note, for a detector that reports no track ids. The rate of first
   *stable* detections at >= 300 m or within 3 s is
   `metrics.encounters.stable_early_rate`, under that name.
5. **System operating characteristic** (`soc`): the encounter detection rate and
   the median warning time against false tracks per hour, over a sweep of
   thresholds at the steps of the false-track curve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from metrics import aot
from metrics.encounters import (
    EncounterMetricsParams,
    detection_probability,
    first_detections,
    stable_early_rate,
)
from metrics.false_tracks import TrackParams, false_tracks
from metrics.footage import footage_hours
from metrics.matching import MatchParams, MatchResult, match
from metrics.operating_point import (
    check_hours,
    false_track_curve,
    operating_points,
)
from metrics.rates import format_rate, rate_per_hour
from plumbing.params import param, validate

NONE = "none"
RANKED_NOTE = (
    "no track ids: the ranked EDR needs Detection.track (the AOT ranking setting); "
    "make the detector report track ids to be ranked, see aot_edr for any detection"
)


@dataclass(frozen=True)
class DaaParams:
    """The DAA evaluation (the config's ``[metrics.daa]`` table).

    Attributes
    ----------
    enabled : bool
        Compute the DAA tables, default False (the paper experiment has none);
        needs intruder-free (``none``) footage.
    target_false_alarms_per_hour : float
        The matched false-alarm rate: false tracks per hour on the intruder-free
        footage, default 0.5 (the AOT challenge ranks only entries at or below
        it).
    soc_points : int
        At most this many thresholds per detector in the system operating
        characteristic (evenly spaced along its false-track curve, plus keeping
        everything and the operating point), default 12.
    confidence : float
        Level of the Garwood intervals, default 0.95.
    tracks : TrackParams
        How false detections are linked into false tracks (``[metrics.daa.tracks]``).
    """

    enabled: bool = False
    # > 0: at 0 no detector could report anything (`check_target`'s rule).
    target_false_alarms_per_hour: float = param(0.5, gt=0, finite=True)
    soc_points: int = param(12, integer=True, ge=2, le=1000)
    confidence: float = param(0.95, gt=0, lt=1)
    tracks: TrackParams = field(default_factory=TrackParams)

    def __post_init__(self) -> None:
        validate(self)


@dataclass
class DaaTables:
    """Everything the DAA report shows (see the module docstring)."""

    points: pd.DataFrame
    false_alarms: pd.DataFrame
    encounters: pd.DataFrame
    summary: pd.DataFrame
    aot_edr: pd.DataFrame
    pd_range: pd.DataFrame
    soc: pd.DataFrame


def intruder_free(meta: pd.DataFrame) -> set[str]:
    """The intruder-free sequences of a meta table (``scenario == "none"``)."""
    if "scenario" not in meta.columns:
        return set()
    return set(meta.loc[meta["scenario"].astype(str) == NONE, "sequence"].astype(str))


def max_warning(first: pd.DataFrame, result: MatchResult, meta: pd.DataFrame) -> np.ndarray:
    """Largest geometrically possible warning of each row of ``first`` (s).

    The sequence's ``max_warning_s`` meta value where there is one (the
    simulator's geometry), else ``ttc_s`` at the target's first truth row at
    least 1 px wide (NaN if none is).
    """
    from_meta = {}
    if "max_warning_s" in meta.columns:
        values = pd.to_numeric(meta["max_warning_s"].replace("", np.nan), errors="coerce")
        from_meta = dict(zip(meta["sequence"].astype(str), values, strict=True))
    t = result.targets
    big = t[t["size_px"] >= 1.0].sort_values("frame", kind="stable")
    from_truth = big.groupby(["sequence", "target"], sort=False)["ttc_s"].first().to_dict()
    out = np.full(len(first), np.nan)
    for i, (seq, target) in enumerate(zip(first["sequence"], first["target"], strict=True)):
        value = from_meta.get(seq, np.nan)
        out[i] = value if np.isfinite(value) else from_truth.get((seq, target), np.nan)
    return out


def warning_table(
    result: MatchResult, meta: pd.DataFrame, params: EncounterMetricsParams | None = None
) -> pd.DataFrame:
    """First stable detections with the censoring and possibility flags.

    Returns
    -------
    pandas.DataFrame
        The columns of `metrics.encounters.first_detections` plus
        ``max_warning_s`` (largest possible warning), ``possible`` (bool: it is at
        least ``reaction_time_s``), ``censored`` (bool, see the module docstring)
        and ``in_time_possible`` (bool: in time and possible).
    """
    params = params or EncounterMetricsParams()
    first = first_detections(result, params)
    first["max_warning_s"] = max_warning(first, result, meta)
    first["possible"] = first["max_warning_s"].to_numpy(float) >= params.reaction_time_s
    seq_start = result.frames.groupby("sequence")["frame"].min()
    # The earliest frame a stable detection was possible: the target's m-th frame.
    t = result.targets.sort_values("frame", kind="stable")
    earliest = {
        key: int(g.iloc[params.m - 1]) if len(g) >= params.m else -1
        for key, g in t.groupby(["detector", "sequence", "target"], sort=False)["frame"]
    }
    censored = np.zeros(len(first), dtype=bool)
    for i, row in enumerate(first.itertuples(index=False)):
        if not row.detected:
            continue
        at_start = row.first_frame == seq_start.get(row.sequence, -1)
        key = (row.detector, row.sequence, row.target)
        censored[i] = bool(at_start and earliest.get(key, -1) == row.detect_frame)
    first["censored"] = censored
    first["in_time_possible"] = first["in_time"].fillna(False).astype(bool) & first["possible"]
    return first


def summarise(first: pd.DataFrame, params: EncounterMetricsParams) -> pd.DataFrame:
    """Per detector: encounters, 12.5 s possible, detected, in time (of the
    possible ones), censored, median warning and first-detection range, and the
    stable-early rate."""
    if not len(first):
        return pd.DataFrame()
    out = first.groupby("detector").agg(
        encounters=("target", "size"),
        possible=("possible", "sum"),
        detected=("detected", "sum"),
        in_time_of_possible=("in_time_possible", "sum"),
        censored=("censored", "sum"),
        median_warning_s=("warning_s", "median"),
        median_detect_range_m=("detect_range_m", "median"),
    )
    early = stable_early_rate(first, params)
    out["stable_early_rate"] = early["stable_early_rate"].reindex(out.index)
    return out


def aot_edr(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    meta: pd.DataFrame,
    detector: str,
    has_tracks: bool | None = None,
) -> pd.DataFrame:
    """The AOT EDR (published constants) of one detector, split by horizon.

    ``has_tracks`` says whether the detector reports track ids (default: whether
    any of ``detections`` has one); without, the ranked EDR is NaN with a note.

    Returns
    -------
    pandas.DataFrame
        One row per horizon (``below``, ``above``, ``unknown`` where the meta has
        no ``horizon``, and ``all``): ``detector, horizon, encounters, detected,
        aot_edr, ranked_detected, aot_edr_ranked, note``.
    """
    horizon = {}
    if "horizon" in meta.columns:
        horizon = dict(zip(meta["sequence"].astype(str), meta["horizon"].astype(str), strict=True))
    any_det = aot.encounter_detections(
        truth, detections, frames, aot.AotMetricsParams(same_track=False), detectors=[detector]
    )
    if has_tracks is None:
        has_tracks = bool(detections["track"].notna().any())
    ranked = (
        aot.encounter_detections(
            truth, detections, frames, aot.AotMetricsParams(same_track=True), detectors=[detector]
        )
        if has_tracks
        else None
    )
    side = any_det["sequence"].map(lambda s: horizon.get(s) or "unknown")
    rows = []
    for name in ["below", "above", "unknown", "all"]:
        sel = (side == name) if name != "all" else pd.Series(True, index=any_det.index)
        if name == "unknown" and not sel.any():
            continue
        n = int(sel.sum())
        hit = int(any_det.loc[sel, "detected"].sum())
        row = {
            "detector": detector,
            "horizon": name,
            "encounters": n,
            "detected": hit,
            "aot_edr": hit / n if n else np.nan,
        }
        if ranked is not None:
            r_hit = int(ranked.loc[sel.to_numpy(), "detected"].sum())
            row.update(ranked_detected=r_hit, aot_edr_ranked=r_hit / n if n else np.nan, note="")
        else:
            row.update(ranked_detected=pd.NA, aot_edr_ranked=np.nan, note=RANKED_NOTE)
        rows.append(row)
    return pd.DataFrame(rows).astype({"ranked_detected": "Int64"})


def _at_threshold(dets: pd.DataFrame, threshold: float) -> pd.DataFrame:
    return dets[dets["score"].to_numpy(float) >= threshold]


def _soc_thresholds(curve: pd.DataFrame, operating: float, points: int) -> list[float]:
    """-inf, then up to ``points`` steps of the false-track curve (evenly spaced
    along it), the step just above its highest peak (nothing kept) and the
    operating threshold."""
    steps = curve["threshold"].to_numpy(float)
    chosen = {-math.inf, operating}
    if len(steps):
        idx = np.unique(np.linspace(0, len(steps) - 1, min(points, len(steps))).round().astype(int))
        chosen.update(steps[idx].tolist())
        chosen.add(float(np.nextafter(steps[0], math.inf)))
    return sorted(chosen)


def evaluate(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    meta: pd.DataFrame,
    finished: dict[str, list[str]],
    match_params: MatchParams,
    encounter_params: EncounterMetricsParams,
    params: DaaParams,
) -> DaaTables:
    """All DAA tables (module docstring).

    Parameters
    ----------
    truth, detections, frames : pandas.DataFrame
        The stored tables of `metrics.validation`.
    meta : pandas.DataFrame
        ``sequence`` and the meta columns (``scenario``; optional
        ``max_warning_s``, ``horizon``).
    finished : dict of str to list of str
        Detector to the sequences it finished (it is scored on these only).
    match_params, encounter_params, params
        Matching rule, stable-detection parameters, DAA parameters. The DAA
        tables count every target: the paper's counting convention
        (``match_params.min_target_px``) is not applied here.

    Raises
    ------
    ValueError
        No intruder-free footage (the message names the config keys to add it).
    """
    match_params = replace(match_params, min_target_px=0.0)  # every target counts
    free = intruder_free(meta)
    parts: dict[str, list[pd.DataFrame]] = {k: [] for k in DaaTables.__dataclass_fields__}
    names = sorted(d for d, seqs in finished.items() if seqs)
    hours, tracks_all, free_dets = {}, [], []
    for name in names:
        seqs = set(finished[name])
        f_free = frames[frames["sequence"].isin(seqs & free)]
        hours[name] = footage_hours(f_free) if len(f_free) else 0.0
        check_hours(hours[name])
        dets = detections[(detections["detector"] == name) & detections["sequence"].isin(free)]
        free_dets.append(dets)
        tracks_all.append(false_tracks(dets, params.tracks))
    if not names:
        check_hours(0.0)
    tracks = pd.concat(tracks_all, ignore_index=True)
    points = operating_points(
        tracks, detections, hours, params.target_false_alarms_per_hour, params.confidence
    )
    parts["points"].append(points)
    for name, dets in zip(names, free_dets, strict=True):
        threshold = float(points.set_index("detector").loc[name, "threshold"])
        peaks = tracks.loc[tracks["detector"] == name, "peak_score"].to_numpy(float)
        row = {"detector": name, "hours": hours[name]}
        for label, thr in (("stored", -math.inf), ("operating", threshold)):
            n_det = int((dets["score"].to_numpy(float) >= thr).sum())
            n_trk = int((peaks >= thr).sum())
            rate, low, high = rate_per_hour(n_trk, hours[name], params.confidence)
            row.update(
                {
                    f"{label}_false_detections": n_det,
                    f"{label}_false_tracks": n_trk,
                    f"{label}_per_hour": rate,
                    f"{label}_ci_low": low,
                    f"{label}_ci_high": high,
                    f"{label}_reads": format_rate(n_trk, hours[name], params.confidence),
                }
            )
        parts["false_alarms"].append(pd.DataFrame([row]))

        seqs = set(finished[name]) - free
        enc_frames = frames[frames["sequence"].isin(seqs)]
        enc_truth = truth[truth["sequence"].isin(seqs)]
        all_dets = detections[(detections["detector"] == name) & detections["sequence"].isin(seqs)]
        if not len(enc_frames):
            continue
        curve = false_track_curve(peaks, hours[name])
        has_tracks = bool(all_dets["track"].notna().any())
        for thr in _soc_thresholds(curve, threshold, params.soc_points):
            kept = _at_threshold(all_dets, thr)
            result = match(enc_truth, kept, enc_frames, match_params, detectors=[name])
            first = warning_table(result, meta, encounter_params)
            edr = aot_edr(enc_truth, kept, enc_frames, meta, name, has_tracks)
            n_trk = int((peaks >= thr).sum())
            rate, low, high = rate_per_hour(n_trk, hours[name], params.confidence)
            summary = summarise(first, encounter_params)
            all_row = edr[edr["horizon"] == "all"].iloc[0]
            parts["soc"].append(
                pd.DataFrame(
                    [
                        {
                            "detector": name,
                            "threshold": thr,
                            "operating": thr == threshold,
                            "false_tracks": n_trk,
                            "false_tracks_per_hour": rate,
                            "ci_low": low,
                            "ci_high": high,
                            "aot_edr": all_row["aot_edr"],
                            "stable_early_rate": summary["stable_early_rate"].iloc[0]
                            if len(summary)
                            else np.nan,
                            "detected": int(first["detected"].sum()),
                            "in_time_of_possible": int(first["in_time_possible"].sum()),
                            "median_warning_s": float(first["warning_s"].median()),
                            "distinct_scores": int(
                                points.set_index("detector").loc[name, "distinct_scores"]
                            ),
                        }
                    ]
                )
            )
            if thr == threshold:
                parts["encounters"].append(first.assign(threshold=thr))
                summary = summary.assign(threshold=thr)
                parts["summary"].append(summary.reset_index())
                parts["aot_edr"].append(edr)
                parts["pd_range"].append(
                    detection_probability(result, "range", params=encounter_params)
                )
    return DaaTables(
        **{k: pd.concat(v, ignore_index=True) if v else pd.DataFrame() for k, v in parts.items()}
    )
