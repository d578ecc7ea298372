"""False tracks: what a pilot would be warned about on footage with nothing to find.

On intruder-free footage every detection is false, and what costs a pilot
attention is not each false box but each distinct false object, so false alarms
are counted in **false tracks**. airprox defines a false track as

- for detections that carry a ``track`` id: a maximal run of detections of one
  detector in one sequence sharing that id, with no gap of more than
  ``max_gap_frames`` frames between consecutive detections (the id comes back
  after a longer gap: a new alarm);
- for detections without a ``track`` id: a connected group of detections linked
  frame to frame by overlap: two detections of one detector and sequence, at
  most ``max_gap_frames`` frames apart, are linked when their boxes, each grown
  by ``link_margin_px`` on every side, overlap; a track is a connected component
  of these links (scipy's ``connected_components``; a blob that splits or merges
  stays one track).

Tracks are formed once, from every stored detection (at no threshold). A score
threshold then keeps a track whole when its **peak score** reaches it
(``peak >= threshold``) and drops it otherwise, so that the number of false tracks
is a non-increasing step function of the threshold that changes only at peak
scores, and the threshold search of `metrics.operating_point` is a sort.
(Thresholding could also split a track whose scores dip in the middle; counting
it once is the choice of this definition and is stated in every table header.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from plumbing.params import param, validate

#: Columns of `false_tracks`.
TRACK_COLUMNS: tuple[str, ...] = (
    "detector", "sequence", "track", "linked_by", "first_frame", "last_frame",
    "detections", "peak_score",
)  # fmt: skip


@dataclass(frozen=True)
class TrackParams:
    """How detections are linked into false tracks (module docstring).

    Attributes
    ----------
    max_gap_frames : int
        Consecutive detections of one track may be at most this many frames
        apart; default 1 (consecutive frames only: a detector that loses a blob
        for a frame raises a new alarm when it comes back).
    link_margin_px : float
        Without track ids: boxes are grown by this many pixels on every side
        before the overlap test; default 2 px, so that a 2-3 px blob that moves
        by a pixel or two per frame is one track, not one per frame.
    """

    max_gap_frames: int = param(1, integer=True, ge=1)
    link_margin_px: float = param(2.0, ge=0, finite=True)

    def __post_init__(self) -> None:
        validate(self)

    def describe(self) -> str:
        """One sentence for table headers."""
        gap = (
            "consecutive frames"
            if self.max_gap_frames == 1
            else (f"frames at most {self.max_gap_frames} apart")
        )
        return (
            "false track = a maximal run of detections sharing a track id over "
            f"{gap}, or (no track id) detections linked over {gap} by overlapping boxes "
            f"(grown by {self.link_margin_px:g} px); a track counts at a threshold when its "
            "peak score reaches it"
        )


def link_tracks(detections: pd.DataFrame, params: TrackParams | None = None) -> np.ndarray:
    """False-track label of every detection (module docstring).

    Parameters
    ----------
    detections : pandas.DataFrame
        ``detector, sequence, frame, x0, y0, x1, y1, track`` (``track`` may be NA).
    params : TrackParams, optional

    Returns
    -------
    (N,) int64 ndarray
        Labels, equal for detections of one track, distinct across detectors and
        sequences; id-linked tracks come first, then overlap-linked ones.
    """
    params = params or TrackParams()
    n = len(detections)
    labels = np.full(n, -1, dtype=np.int64)
    if n == 0:
        return labels
    det = pd.factorize(detections["detector"])[0].astype(np.int64)
    seq = pd.factorize(detections["sequence"])[0].astype(np.int64)
    group = det * (int(seq.max()) + 1) + seq
    frame = detections["frame"].to_numpy(dtype=np.int64)
    track = detections["track"]
    has_id = track.notna().to_numpy()

    with_id = np.flatnonzero(has_id)
    next_label = 0
    if len(with_id):
        tid = pd.factorize(track[has_id])[0].astype(np.int64)
        g, f = group[with_id], frame[with_id]
        order = np.lexsort((f, tid, g))
        g, f, tid = g[order], f[order], tid[order]
        new = np.ones(len(order), dtype=bool)
        new[1:] = (g[1:] != g[:-1]) | (tid[1:] != tid[:-1]) | (np.diff(f) > params.max_gap_frames)
        labels[with_id[order]] = np.cumsum(new) - 1
        next_label = int(new.sum())

    without = np.flatnonzero(~has_id)
    if len(without):
        labels[without] = next_label + _overlap_components(
            group[without],
            frame[without],
            detections[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float)[without],
            params,
        )
    return labels


def _overlap_components(
    group: np.ndarray, frame: np.ndarray, boxes: np.ndarray, params: TrackParams
) -> np.ndarray:
    """Connected components of the frame-to-frame overlap links (0-based labels)."""
    n = len(group)
    span = int(frame.max() - frame.min()) + params.max_gap_frames + 2
    key = group * span + (frame - frame.min())
    left = pd.DataFrame({"key": key, "a": np.arange(n)})
    src, dst = [], []
    for gap in range(1, params.max_gap_frames + 1):
        right = pd.DataFrame({"key": key - gap, "b": np.arange(n)})
        pairs = left.merge(right, on="key", how="inner", sort=False)
        a, b = pairs["a"].to_numpy(), pairs["b"].to_numpy()
        m2 = 2.0 * params.link_margin_px
        ba, bb = boxes[a], boxes[b]
        overlap = (np.maximum(ba[:, 0], bb[:, 0]) < np.minimum(ba[:, 2], bb[:, 2]) + m2) & (
            np.maximum(ba[:, 1], bb[:, 1]) < np.minimum(ba[:, 3], bb[:, 3]) + m2
        )
        src.append(a[overlap])
        dst.append(b[overlap])
    src_a, dst_a = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(len(src_a), dtype=np.int8), (src_a, dst_a)), shape=(n, n))
    _, comp = connected_components(graph, directed=False)
    # Number components in order of their first detection (deterministic, readable).
    _, first = np.unique(comp, return_index=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[comp]


def false_tracks(detections: pd.DataFrame, params: TrackParams | None = None) -> pd.DataFrame:
    """The false tracks of detections that are all false (intruder-free footage).

    Parameters
    ----------
    detections : pandas.DataFrame
        ``detector, sequence, frame, x0, y0, x1, y1, score, track``.
    params : TrackParams, optional

    Returns
    -------
    pandas.DataFrame
        One row per track: ``detector, sequence, track`` (label of `link_tracks`),
        ``linked_by`` (``"track id"`` or ``"overlap"``), ``first_frame,
        last_frame, detections, peak_score`` (largest score of its detections).
    """
    labels = link_tracks(detections, params)
    if len(detections) == 0:
        return pd.DataFrame({c: pd.Series(dtype=object) for c in TRACK_COLUMNS}).astype(
            {
                "track": "int64",
                "first_frame": "int64",
                "last_frame": "int64",
                "detections": "int64",
                "peak_score": float,
            }
        )
    frame = detections["frame"].to_numpy(dtype=np.int64)
    score = detections["score"].to_numpy(dtype=float)
    order = np.argsort(labels, kind="stable")
    lab = labels[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    first_row = order[starts]
    out = pd.DataFrame(
        {
            "detector": detections["detector"].to_numpy()[first_row],
            "sequence": detections["sequence"].to_numpy()[first_row],
            "track": lab[starts],
            "linked_by": np.where(
                detections["track"].notna().to_numpy()[first_row], "track id", "overlap"
            ),
            "first_frame": np.minimum.reduceat(frame[order], starts),
            "last_frame": np.maximum.reduceat(frame[order], starts),
            "detections": np.diff(np.r_[starts, len(lab)]),
            "peak_score": np.maximum.reduceat(score[order], starts),
        }
    )
    return out[list(TRACK_COLUMNS)]
