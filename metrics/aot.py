"""The Airborne Object Tracking (AOT) challenge's metrics: EDR, HFAR, FPPI, AFDR.

The challenge (Amazon Prime Air / AIcrowd, 2021) scores airborne detectors with
its published scorer (the starter kit's ``core/metrics``: ``calculate_encounters``,
``match_groundtruth_results``, ``calculate_airborne_metrics``). airprox computes the
same quantities from its own tables; the definitions below were inferred by
reading that scorer (no code taken from it), and where airprox's tables differ
from the challenge's the choice is stated.

Matching (scorer: ``match_groundtruth_results``): every (target, detection) pair of
a frame is compared by extended IoU (`metrics.boxes.extended_iou`, boxes under
100 px^2 dilated). A pair with extended IoU >= 0.2 is a match; a detection whose
extended IoU with *every* target of the frame is < 0.02 is a false detection
(a detection in a frame without targets is false). This is not one-to-one: a
target is detected in a frame if any detection matches it, and a second
detection of a target is not false.

Encounters (scorer: ``calculate_encounters``): the truth rows of *planned* targets
(range known, here: ``range_m`` not NaN) within ``max_range_m`` = 700 m, per
sequence and target in frame order, split where consecutive frame indices differ
by more than ``max_gap_frames`` = 3. An encounter is valid when it has at least
``min_frames`` = 30 such rows and comes closer than ``min_closest_m`` = 330 m
(1.1 x 300 m).

EDR, encounter detection rate (scorer: ``calculate_airborne_metrics``): along the
rows of a valid encounter, the detection rate over a moving window of the last
``window_frames`` = 30 rows (complete windows only) is the fraction of rows in which
the target was detected — with ``same_track`` (the scorer's ranking setting,
``--use-track-fl-dr``) the fraction of rows detected *by one and the same track*,
the most frequent one of the window. The encounter is detected at the first row
where that rate reaches ``min_window_rate`` = 0.5, if the range there is at least
``detect_range_m`` = 300 m or the time since the encounter's first row is under
``fast_s`` = 3 s (scorer: latency under 30 frames at its 10 fps; airprox uses
seconds so that other frame rates mean the same). EDR = detected / valid
encounters.

HFAR, high-frame-rate false alarms per hour: the number of distinct tracks
(sequence, ``track``) with at least one false detection, divided by the hours of
footage (the scorer assumes 2 min per flight; airprox measures the frames table,
`metrics.footage`). A detection without a track id is its own track (the scorer
falls back to the detection id).

FPPI: false detections per processed frame.

AFDR, average frame-level detection rate: the fraction of planned target-frames with
``range_m`` up to the largest range of any valid encounter's rows in which the
target is detected (scorer: ``fl_dr_in_range``).

All rates are NaN when their denominator is zero (the scorer reports 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from metrics.footage import SECONDS_PER_HOUR, footage_seconds
from metrics.matching import MatchParams, Prepared, candidate_pairs, prepare
from metrics.validation import validate_frames, validate_truth
from plumbing.params import param, validate


@dataclass(frozen=True)
class AotMetricsParams:
    """Parameters of the AOT metrics; defaults are the challenge scorer's.

    Attributes
    ----------
    max_range_m : float
        Planned targets farther than this are not part of encounters (700).
    max_gap_frames : int
        Consecutive rows of one encounter may be at most this many frame indices
        apart (3).
    min_frames : int
        A valid encounter has at least this many rows (30).
    min_closest_m : float
        A valid encounter comes at least this close (330 m = 1.1 x 300 m).
    detect_range_m : float
        Detected at this range or farther is in time (300).
    fast_s : float
        Detected less than this many seconds after the encounter's first row is in
        time, whatever the range (3 s = the scorer's 30 frames at 10 fps).
    window_frames : int
        Length of the moving window, in encounter rows (30).
    min_window_rate : float
        Detection rate in the window that makes the encounter detected (0.5).
    same_track : bool
        Count, in a window, only the rows detected by its most frequent track (True,
        the scorer's ranking setting). Use False for detectors without tracks.
    iou_match, iou_no_match, min_area_px : float
        Extended-IoU matching (0.2, 0.02, 100 px^2), see `metrics.boxes`.
    """

    max_range_m: float = param(700.0, ge=0, finite=True)
    max_gap_frames: int = param(3, integer=True, ge=1)
    min_frames: int = param(30, integer=True, ge=1)
    min_closest_m: float = param(330.0, ge=0, finite=True)
    detect_range_m: float = param(300.0, ge=0, finite=True)
    fast_s: float = param(3.0, ge=0, finite=True)
    window_frames: int = param(30, integer=True, ge=1)
    min_window_rate: float = param(0.5, gt=0, le=1)
    same_track: bool = True
    # The extended-IoU rule's own bounds (`MatchParams`), named here.
    iou_match: float = param(0.2, gt=0, le=1)
    iou_no_match: float = param(0.02, gt=0, le=1)
    min_area_px: float = param(100.0, gt=0, finite=True)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "iou_no_match",
                    lambda: self.iou_no_match <= self.iou_match,
                    f"<= iou_match ({self.iou_match!r})",
                )
            ],
        )

    def match_params(self) -> MatchParams:
        """The extended-IoU rule these metrics match with."""
        return MatchParams(
            rule="aot",
            iou_match=self.iou_match,
            iou_no_match=self.iou_no_match,
            min_area_px=self.min_area_px,
        )


ENCOUNTER_COLUMNS: tuple[str, ...] = (
    "encounter", "sequence", "target", "first_frame", "last_frame", "frames",
    "length_with_gaps", "start_t", "min_range_m", "max_range_m", "valid",
)  # fmt: skip


def _empty_encounters() -> pd.DataFrame:
    dtypes = {c: "int64" for c in ENCOUNTER_COLUMNS}
    dtypes.update(sequence=object, start_t=float, min_range_m=float, max_range_m=float, valid=bool)
    return pd.DataFrame({c: pd.Series(dtype=d) for c, d in dtypes.items()})


def _encounter_rows(
    truth: pd.DataFrame, params: AotMetricsParams
) -> tuple[np.ndarray, pd.DataFrame]:
    """Encounter id of each truth row (-1 outside encounters) and the encounter table."""
    rng = truth["range_m"].to_numpy(dtype=float)
    planned = np.flatnonzero(np.isfinite(rng) & (rng <= params.max_range_m))
    enc = np.full(len(truth), -1, dtype=np.int64)
    if len(planned) == 0:
        return enc, _empty_encounters()
    seq = truth["sequence"].to_numpy()[planned]
    target = truth["target"].to_numpy()[planned]
    frame = truth["frame"].to_numpy()[planned]
    order = np.lexsort((frame, target, seq))
    rows = planned[order]
    seq, target, frame = seq[order], target[order], frame[order]
    new = np.ones(len(rows), dtype=bool)
    new[1:] = (
        (seq[1:] != seq[:-1])
        | (target[1:] != target[:-1])
        | (np.diff(frame) > params.max_gap_frames)
    )
    ids = np.cumsum(new) - 1
    enc[rows] = ids
    sub = truth.iloc[rows].assign(encounter=ids)
    table = sub.groupby("encounter", sort=True).agg(
        sequence=("sequence", "first"),
        target=("target", "first"),
        first_frame=("frame", "min"),
        last_frame=("frame", "max"),
        frames=("frame", "size"),
        start_t=("t", "min"),
        min_range_m=("range_m", "min"),
        max_range_m=("range_m", "max"),
    )
    table["length_with_gaps"] = table["last_frame"] - table["first_frame"] + 1
    table["valid"] = (table["frames"] >= params.min_frames) & (
        table["min_range_m"] <= params.min_closest_m
    )
    return enc, table.reset_index()[list(ENCOUNTER_COLUMNS)]


def encounters(
    truth: pd.DataFrame, frames: pd.DataFrame, params: AotMetricsParams | None = None
) -> pd.DataFrame:
    """The AOT encounters of a truth table (module docstring).

    Returns
    -------
    pandas.DataFrame
        One row per encounter: ``encounter`` (id), ``sequence, target, first_frame,
        last_frame, frames`` (rows), ``length_with_gaps`` (frame span), ``start_t``,
        ``min_range_m, max_range_m, valid``.
    """
    params = params or AotMetricsParams()
    f, index = validate_frames(frames)
    t, _ = validate_truth(truth, f, index)
    return _encounter_rows(t, params)[1]


def _track_codes(detections: pd.DataFrame) -> np.ndarray:
    """One int64 code per detection: its track, or a code of its own without one."""
    track = detections["track"]
    codes, _ = pd.factorize(track, use_na_sentinel=True)
    codes = codes.astype(np.int64)
    missing = codes < 0
    codes[missing] = codes.max(initial=-1) + 1 + np.arange(int(missing.sum()))
    return codes


def _window_rate(hits: np.ndarray, window: int) -> np.ndarray:
    """Mean of ``hits`` (rows x columns) over complete windows of rows, max over columns.

    Returns an array of length ``rows`` with NaN before the first complete window.
    """
    n = hits.shape[0]
    out = np.full(n, np.nan)
    if n < window:
        return out
    cs = np.concatenate([np.zeros((1, hits.shape[1])), np.cumsum(hits, axis=0)])
    sums = cs[window:] - cs[:-window]
    out[window - 1 :] = sums.max(axis=1) / window if hits.shape[1] else 0.0
    return out


@dataclass(frozen=True)
class _DetectorAot:
    encounters: pd.DataFrame
    false_detections: int
    false_tracks: int
    afdr_targets: int
    afdr_hits: int


def _score_detector(
    prep: Prepared,
    rows: np.ndarray,
    enc: np.ndarray,
    table: pd.DataFrame,
    params: AotMetricsParams,
) -> _DetectorAot:
    truth = prep.truth
    dets = prep.detections.iloc[rows]
    tboxes = truth[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    dboxes = dets[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    pairs = candidate_pairs(
        tboxes, prep.truth_fid, dboxes, prep.det_fid[rows], params.match_params()
    )
    near = np.zeros(len(rows), dtype=bool)
    near[pairs.d[pairs.near]] = True
    false = ~near
    tracks = _track_codes(dets)
    seqs = dets["sequence"].to_numpy()
    false_tracks = len(set(zip(seqs[false].tolist(), tracks[false].tolist())))
    hit = np.zeros(len(truth), dtype=bool)
    hit[pairs.t[pairs.valid]] = True
    # (truth row, track) of every match, one per track and row.
    match_t = pairs.t[pairs.valid]
    match_k = tracks[pairs.d[pairs.valid]]
    enc_rows = []
    rng = truth["range_m"].to_numpy(dtype=float)
    tt = truth["t"].to_numpy(dtype=float)
    valid_enc = table.loc[table["valid"].to_numpy(dtype=bool)]
    for e in valid_enc["encounter"].to_numpy():
        members = np.flatnonzero(enc == e)
        members = members[np.argsort(truth["frame"].to_numpy()[members], kind="stable")]
        if params.same_track:
            pos_of = {int(r): i for i, r in enumerate(members)}
            sel = np.isin(match_t, members)
            pos = np.array([pos_of[int(r)] for r in match_t[sel]], dtype=np.int64)
            ks, kcode = np.unique(match_k[sel], return_inverse=True)
            grid = np.zeros((len(members), len(ks)))
            grid[pos, kcode] = 1.0
            rate = _window_rate(grid, params.window_frames)
        else:
            rate = _window_rate(hit[members].astype(float)[:, None], params.window_frames)
        reached = np.flatnonzero(rate >= params.min_window_rate)
        row = {
            "encounter": int(e),
            "max_rate": float(np.nanmax(rate)) if np.isfinite(rate).any() else np.nan,
        }
        if len(reached):
            at = members[reached[0]]
            latency = float(tt[at] - tt[members[0]])
            row.update(
                detect_frame=int(truth["frame"].iloc[at]),
                detect_range_m=float(rng[at]),
                latency_s=latency,
                detected=bool(rng[at] >= params.detect_range_m or latency < params.fast_s),
            )
        else:
            row.update(detect_frame=pd.NA, detect_range_m=np.nan, latency_s=np.nan, detected=False)
        enc_rows.append(row)
    enc_det = pd.DataFrame(
        enc_rows,
        columns=[
            "encounter",
            "max_rate",
            "detect_frame",
            "detect_range_m",
            "latency_s",
            "detected",
        ],
    ).astype({"detect_frame": "Int64", "detected": bool, "encounter": "int64"})
    enc_det = valid_enc.merge(enc_det, on="encounter", how="left")
    if len(valid_enc):
        max_range = float(rng[np.isin(enc, valid_enc["encounter"].to_numpy())].max())
        in_range = np.isfinite(rng) & (rng >= 0) & (rng <= max_range)
    else:
        in_range = np.zeros(len(truth), dtype=bool)
    return _DetectorAot(
        encounters=enc_det,
        false_detections=int(false.sum()),
        false_tracks=false_tracks,
        afdr_targets=int(in_range.sum()),
        afdr_hits=int((in_range & hit).sum()),
    )


def _run(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    params: AotMetricsParams | None,
    score_threshold: float | None,
    detectors: list[str] | tuple[str, ...] | None,
) -> tuple[Prepared, dict[str, _DetectorAot]]:
    params = params or AotMetricsParams()
    prep = prepare(truth, detections, frames, detectors, score_threshold)
    enc, table = _encounter_rows(prep.truth, params)
    names = prep.detections["detector"].to_numpy()
    out = {
        name: _score_detector(prep, np.flatnonzero(names == name), enc, table, params)
        for name in prep.detectors
    }
    return prep, out


def encounter_detections(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    params: AotMetricsParams | None = None,
    score_threshold: float | None = None,
    detectors: list[str] | tuple[str, ...] | None = None,
) -> pd.DataFrame:
    """Per detector and valid encounter: whether, when and at what range it was detected.

    Returns
    -------
    pandas.DataFrame
        ``detector`` and the columns of `encounters`, plus ``max_rate`` (largest
        window detection rate), ``detect_frame`` (Int64, first row reaching
        ``min_window_rate``), ``detect_range_m, latency_s`` and ``detected`` (bool,
        in time by the EDR rule).
    """
    _, per = _run(truth, detections, frames, params, score_threshold, detectors)
    parts = [r.encounters.assign(detector=name) for name, r in per.items()]
    if not parts:
        return pd.DataFrame(columns=["detector", *ENCOUNTER_COLUMNS])
    out = pd.concat(parts, ignore_index=True)
    return out[["detector", *[c for c in out.columns if c != "detector"]]]


def scores(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    params: AotMetricsParams | None = None,
    score_threshold: float | None = None,
    detectors: list[str] | tuple[str, ...] | None = None,
    fps: float | None = None,
) -> pd.DataFrame:
    """EDR, HFAR, FPPI and AFDR per detector (module docstring).

    Parameters
    ----------
    truth, detections, frames : pandas.DataFrame
        The tables of `metrics.validation`.
    params : AotMetricsParams, optional
    score_threshold : float, optional
        Keep only detections with ``score >= score_threshold`` (the scorer's
        working point).
    detectors : list of str, optional
        Detectors to score (one without detections is silent).
    fps : float, optional
        Frame rate for the hours of footage if the frames table cannot tell.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``detector``: ``encounters, detected, edr, false_detections,
        false_tracks, hours, hfar, frames, fppi, afdr_targets, afdr_hits, afdr``.
    """
    prep, per = _run(truth, detections, frames, params, score_threshold, detectors)
    hours = float(footage_seconds(prep.frames, fps).sum()) / SECONDS_PER_HOUR
    n_frames = len(prep.frames)
    rows = []
    for name, r in per.items():
        n_enc = len(r.encounters)
        n_det = int(r.encounters["detected"].sum()) if n_enc else 0
        rows.append(
            {
                "detector": name,
                "encounters": n_enc,
                "detected": n_det,
                "edr": n_det / n_enc if n_enc else np.nan,
                "false_detections": r.false_detections,
                "false_tracks": r.false_tracks,
                "hours": hours,
                "hfar": r.false_tracks / hours if hours > 0 else np.nan,
                "frames": n_frames,
                "fppi": r.false_detections / n_frames,
                "afdr_targets": r.afdr_targets,
                "afdr_hits": r.afdr_hits,
                "afdr": r.afdr_hits / r.afdr_targets if r.afdr_targets else np.nan,
            }
        )
    columns = [
        "detector", "encounters", "detected", "edr", "false_detections", "false_tracks",
        "hours", "hfar", "frames", "fppi", "afdr_targets", "afdr_hits", "afdr",
    ]  # fmt: skip
    return pd.DataFrame(rows, columns=columns).set_index("detector")
