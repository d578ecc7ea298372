"""Per-frame TP/FP/FN/TN counts: the reference paper's protocol (its Eqs. 5-8).

Per frame and detector (Vera-Yanez et al. 2024, Sec. 4.2: "TP and TN correspond
to correctly classified hits and misses ... FP is a false detection (non-obstacle)
and FN is a failure to detect a present obstacle"):

- TP = detections matched one-to-one to a counted target;
- FP = detections that are neither matched nor excused ("don't care", see
  `metrics.matching`);
- FN = counted targets left unmatched;
- TN = 1 for a frame with no counted target and no detection at all, else 0.

TP, FP and FN count objects, TN counts frames, as in the paper.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from metrics.matching import (
    FP,
    TP,
    MatchParams,
    MatchResult,
    Prepared,
    candidate_pairs,
    counted_targets,
    match_detector,
    prepare,
)

COUNT_DTYPES: dict[str, str] = {"tp": "int64", "fp": "int64", "fn": "int64", "tn": "int64"}


def frame_counts(
    n_frames: int,
    truth_fid: np.ndarray,
    counted: np.ndarray,
    det_fid: np.ndarray,
    status: np.ndarray,
    keep: np.ndarray,
) -> dict[str, np.ndarray]:
    """TP, FP, FN, TN per frame row from the matching outcome of one detector.

    Parameters
    ----------
    n_frames : int
        Number of rows of the frames table.
    truth_fid : numpy.ndarray of int64, shape (T,)
        Frame row of each truth row.
    counted : numpy.ndarray of bool, shape (T,)
        Which truth rows count.
    det_fid : numpy.ndarray of int64, shape (D,)
        Frame row of each detection of the detector.
    status : numpy.ndarray of str, shape (D,)
        ``"tp"``, ``"fp"`` or ``"ignored"`` per detection.
    keep : numpy.ndarray of bool, shape (D,)
        Which detections take part (the others are treated as absent).

    Returns
    -------
    dict of str to numpy.ndarray of int64, each shape (n_frames,)
    """
    tp = np.bincount(det_fid[status == TP], minlength=n_frames)
    fp = np.bincount(det_fid[status == FP], minlength=n_frames)
    n_counted = np.bincount(truth_fid[counted], minlength=n_frames)
    n_det = np.bincount(det_fid[keep], minlength=n_frames)
    return {
        "tp": tp,
        "fp": fp,
        "fn": n_counted - tp,
        "tn": ((n_counted == 0) & (n_det == 0)).astype(np.int64),
    }


def count_prepared(prep: Prepared, params: MatchParams) -> pd.DataFrame:
    """`count_frames` on already validated tables."""
    return count_detectors(prep, params, counted_targets(prep.truth, params))[0]


def count_detectors(
    prep: Prepared, params: MatchParams, counted: np.ndarray
) -> tuple[pd.DataFrame, np.ndarray]:
    """Match each detector of ``prep`` on its own and count its frames.

    Parameters
    ----------
    prep : Prepared
        Validated tables (`metrics.matching.prepare`).
    params : MatchParams
    counted : (T,) ndarray of bool
        Which truth rows are counted targets (the others are don't care:
        `metrics.matching.counted_targets`, minus ignored classes in
        `metrics.classes`).

    Returns
    -------
    counts : pandas.DataFrame
        ``detector, sequence, frame, tp, fp, fn, tn``, one row per frame per
        detector (`empty_counts` without detectors).
    status : (D,) ndarray of object
        Each detection row's status (``"tp"``, ``"fp"``, ``"ignored"``, ...).
    """
    n_frames = len(prep.frames)
    tboxes = prep.truth[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    names = prep.detections["detector"].to_numpy()
    dboxes = prep.detections[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float).reshape(-1, 4)
    status = np.full(len(prep.detections), "", dtype=object)
    parts = []
    for name in prep.detectors:
        rows = np.flatnonzero(names == name)
        fid = prep.det_fid[rows]
        keep = np.ones(len(rows), dtype=bool)
        pairs = candidate_pairs(tboxes, prep.truth_fid, dboxes[rows], fid, params)
        dm = match_detector(pairs, counted, len(rows), params, keep)
        status[rows] = dm.status
        counts = frame_counts(n_frames, prep.truth_fid, counted, fid, dm.status, keep)
        parts.append(
            pd.DataFrame(
                {
                    "detector": name,
                    "sequence": prep.frames["sequence"].to_numpy(),
                    "frame": prep.frames["frame"].to_numpy(),
                    **counts,
                }
            )
        )
    if not parts:
        return empty_counts(), status
    return pd.concat(parts, ignore_index=True).astype(COUNT_DTYPES), status


def empty_counts() -> pd.DataFrame:
    """A counts table with the right columns and no rows."""
    return pd.DataFrame(
        {
            "detector": pd.Series(dtype=object),
            "sequence": pd.Series(dtype=object),
            "frame": pd.Series(dtype="int64"),
            **{c: pd.Series(dtype=d) for c, d in COUNT_DTYPES.items()},
        }
    )


def count_frames(
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    params: MatchParams | None = None,
    score_threshold: float | None = None,
    detectors: list[str] | tuple[str, ...] | None = None,
) -> pd.DataFrame:
    """Count TP, FP, FN and TN per frame and detector.

    Parameters
    ----------
    truth : pandas.DataFrame
        ``sequence, frame, t, target, x0, y0, x1, y1, range_m, visible, ttc_s,
        collision``.
    detections : pandas.DataFrame
        ``detector, sequence, frame, x0, y0, x1, y1, score, track``.
    frames : pandas.DataFrame
        ``sequence, frame, t``: every frame the detectors processed. A truth or
        detection row for a (sequence, frame) not listed here is an error.
    params : MatchParams, optional
        The matching rule; default ``MatchParams()`` (``paper``).
    score_threshold : float, optional
        Keep only detections with ``score >= score_threshold``; default all.
    detectors : list of str, optional
        The detectors to count; default those present in ``detections``. A detector
        listed here with no detections gets its rows (TP = FP = 0).

    Returns
    -------
    pandas.DataFrame
        ``detector, sequence, frame, tp, fp, fn, tn`` (int64): one row per frame of
        ``frames`` per detector, sorted by detector (in the order of ``detectors``),
        sequence and frame.

    Raises
    ------
    ValueError
        For bad tables (see `metrics.validation`), naming table, column, sequence
        and frame.
    """
    params = params or MatchParams()
    return count_prepared(prepare(truth, detections, frames, detectors, score_threshold), params)


def count_matches(result: MatchResult) -> pd.DataFrame:
    """The counts table of an existing `MatchResult` (same as `count_frames`)."""
    frames = result.frames
    key = pd.MultiIndex.from_frame(frames[["sequence", "frame"]])
    n = len(frames)
    parts = []
    for name in result.detectors:
        dets = result.detections[result.detections["detector"] == name]
        targets = result.targets[result.targets["detector"] == name]
        det_fid = key.get_indexer(pd.MultiIndex.from_frame(dets[["sequence", "frame"]]))
        t_fid = key.get_indexer(pd.MultiIndex.from_frame(targets[["sequence", "frame"]]))
        counts = frame_counts(
            n,
            t_fid,
            targets["counted"].to_numpy(dtype=bool),
            det_fid,
            dets["status"].to_numpy(),
            np.ones(len(dets), dtype=bool),
        )
        parts.append(
            pd.DataFrame(
                {
                    "detector": name,
                    "sequence": frames["sequence"].to_numpy(),
                    "frame": frames["frame"].to_numpy(),
                    **counts,
                }
            )
        )
    if not parts:
        return empty_counts()
    return pd.concat(parts, ignore_index=True).astype(COUNT_DTYPES)
