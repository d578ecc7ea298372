"""Checking and normalising the input tables (truth, detections, frames, meta).

`metrics` trusts no input: the tables come from the runner's Parquet files, from
real-footage adapters and from users' own code. Every problem raises a
`ValueError` that names the table, the column and the row's sequence/frame (and
detector or target), never a bare ``KeyError`` deep inside pandas, and nothing
is dropped silently.

The tables (their layouts are `plumbing.schema`'s):

- frames: ``sequence, frame, t`` — every frame a detector processed; the authority
  on which (sequence, frame) pairs exist. Frames with neither truth nor detections
  exist only here (they are the true negatives and the hours of footage).
- truth: ``sequence, frame, t, target, x0, y0, x1, y1, range_m, visible, ttc_s,
  collision`` — one row per visible or partly visible target per frame.
- detections: ``detector, sequence, frame, x0, y0, x1, y1, score, track``.
- meta: one row per sequence, ``sequence`` plus the dataset's meta columns.

The normalised tables are sorted canonically (frames by sequence and frame, truth
by frame and target, detections by detector, frame, descending score and box), so
that results never depend on the order of the input rows.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from plumbing.schema import BOX_COLUMNS, DETECTION_COLUMNS, FRAME_COLUMNS, TRUTH_COLUMNS

COUNT_COLUMNS: tuple[str, ...] = ("detector", "sequence", "frame", "tp", "fp", "fn", "tn")

#: Relative tolerance when comparing a truth row's ``t`` with the frames table's.
T_TOLERANCE = 1e-6


def require_dataframe(df: object, table: str) -> pd.DataFrame:
    """Raise unless ``df`` is a DataFrame."""
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"{table}: expected a pandas DataFrame, got {type(df).__name__}")
    return df


def require_columns(df: object, columns: Iterable[str], table: str) -> pd.DataFrame:
    """Raise a `ValueError` listing the columns of ``columns`` that ``df`` misses."""
    df = require_dataframe(df, table)
    columns = list(columns)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(
            f"{table} table misses the column(s) {missing}; it needs {columns} "
            f"(has {list(df.columns)})"
        )
    return df


def _plain(value: object) -> object:
    """A numpy scalar as the Python value (for readable messages)."""
    return value.item() if isinstance(value, np.generic) else value


def _where(df: pd.DataFrame, i: int, keys: Sequence[str]) -> str:
    """``row 3 (sequence 'a', frame 7)`` for error messages."""
    parts = [f"{k} {_plain(df[k].iloc[i])!r}" for k in keys if k in df.columns]
    return f"row {i} ({', '.join(parts)})" if parts else f"row {i}"


def _labels(df: pd.DataFrame, column: str, table: str, keys: Sequence[str]) -> np.ndarray:
    """A column of non-empty string labels (sequence, detector ids) as an object array."""
    values = df[column]
    missing = values.isna().to_numpy()
    if missing.any():
        i = int(np.flatnonzero(missing)[0])
        raise ValueError(f"{table}: {_where(df, i, keys)} has no '{column}' (missing value)")
    out = values.astype(str).to_numpy(dtype=object)
    empty = out == ""
    if empty.any():
        i = int(np.flatnonzero(empty)[0])
        raise ValueError(f"{table}: {_where(df, i, keys)} has an empty '{column}'")
    return out


def _floats(
    df: pd.DataFrame, column: str, table: str, keys: Sequence[str], *, allow_nan: bool = False
) -> np.ndarray:
    try:
        values = pd.to_numeric(df[column], errors="raise")
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{table}: column '{column}' must be numeric ({exc})") from None
    arr = np.asarray(values.to_numpy(dtype=float, na_value=np.nan), dtype=float)
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        what = "infinite" if allow_nan else "missing (NaN) or infinite"
        raise ValueError(f"{table}: {_where(df, i, keys)}: '{column}' is {what}: {arr[i]}")
    return arr


def _integers(df: pd.DataFrame, column: str, table: str, keys: Sequence[str]) -> np.ndarray:
    arr = _floats(df, column, table, keys)
    bad = arr != np.round(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{table}: {_where(df, i, keys)}: '{column}' must be an integer, got {arr[i]}"
        )
    return arr.astype(np.int64)


def _boxes(df: pd.DataFrame, table: str, keys: Sequence[str]) -> np.ndarray:
    """The ``(n, 4)`` float array of boxes; NaN or inverted boxes raise."""
    boxes = np.stack([_floats(df, c, table, keys) for c in BOX_COLUMNS], axis=1)
    inverted = (boxes[:, 2] <= boxes[:, 0]) | (boxes[:, 3] <= boxes[:, 1])
    if inverted.any():
        i = int(np.flatnonzero(inverted)[0])
        raise ValueError(
            f"{table}: {_where(df, i, keys)} has an empty or inverted box "
            f"{tuple(float(v) for v in boxes[i])}: need x1 > x0 and y1 > y0"
        )
    return boxes.reshape(-1, 4)


@dataclass(frozen=True)
class FrameIndex:
    """Maps (sequence, frame) to the row of the canonical frames table.

    Attributes
    ----------
    sequences : pandas.Index
        The sequence ids, sorted.
    keys : numpy.ndarray of int64, shape (F,)
        ``code(sequence) * stride + frame`` of each frame row, sorted ascending.
    stride : int
        One more than the largest frame index.
    """

    sequences: pd.Index
    keys: np.ndarray
    stride: int

    def lookup(
        self, df: pd.DataFrame, seq: np.ndarray, frame: np.ndarray, table: str
    ) -> np.ndarray:
        """Row of the frames table of each (sequence, frame); unknown ones raise."""
        keys = ("detector", "sequence", "frame", "target")
        codes = self.sequences.get_indexer(pd.Index(seq))
        unknown = codes < 0
        if unknown.any():
            i = int(np.flatnonzero(unknown)[0])
            known = ", ".join(repr(s) for s in self.sequences[:10])
            more = ", ..." if len(self.sequences) > 10 else ""
            raise ValueError(
                f"{table}: {_where(df, i, keys)} names sequence {seq[i]!r}, which the frames "
                f"table does not have (its sequences: {known}{more}); tables of different "
                "runs or sequences mixed?"
            )
        key = codes.astype(np.int64) * self.stride + frame
        pos = np.searchsorted(self.keys, key)
        pos_c = np.minimum(pos, len(self.keys) - 1)
        missing = (frame < 0) | (frame >= self.stride) | (self.keys[pos_c] != key)
        if missing.any():
            i = int(np.flatnonzero(missing)[0])
            raise ValueError(
                f"{table}: {_where(df, i, keys)}: sequence {seq[i]!r} has no frame {frame[i]} "
                "in the frames table (which lists every frame a detector processed)"
            )
        return pos_c


def validate_frames(frames: pd.DataFrame) -> tuple[pd.DataFrame, FrameIndex]:
    """Check the frames table; return it sorted by (sequence, frame) and its index.

    Raises
    ------
    ValueError
        Missing columns, a missing sequence id, a non-integer or negative frame, a NaN
        ``t``, a (sequence, frame) listed twice, or ``t`` not increasing with the frame
        index within a sequence.
    """
    table = "frames"
    keys = ("sequence", "frame")
    require_columns(frames, FRAME_COLUMNS, table)
    if frames.empty:
        raise ValueError("frames table is empty: it must list every frame a detector processed")
    seq = _labels(frames, "sequence", table, keys)
    frame = _integers(frames, "frame", table, keys)
    t = _floats(frames, "t", table, keys)
    negative = frame < 0
    if negative.any():
        i = int(np.flatnonzero(negative)[0])
        raise ValueError(f"{table}: {_where(frames, i, keys)}: frame indices must be >= 0")
    out = pd.DataFrame({"sequence": seq, "frame": frame, "t": t})
    out = out.sort_values(["sequence", "frame"], kind="stable").reset_index(drop=True)
    dup = out.duplicated(["sequence", "frame"]).to_numpy()
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        raise ValueError(
            f"{table}: sequence {out['sequence'].iloc[i]!r} lists frame "
            f"{out['frame'].iloc[i]} twice"
        )
    same = out["sequence"].to_numpy()[1:] == out["sequence"].to_numpy()[:-1]
    not_increasing = same & (np.diff(out["t"].to_numpy()) <= 0)
    if not_increasing.any():
        i = int(np.flatnonzero(not_increasing)[0]) + 1
        raise ValueError(
            f"{table}: sequence {out['sequence'].iloc[i]!r}: t must increase with the frame "
            f"index, but frame {out['frame'].iloc[i]} has t = {out['t'].iloc[i]} after "
            f"frame {out['frame'].iloc[i - 1]} with t = {out['t'].iloc[i - 1]}"
        )
    sequences = pd.Index(np.unique(out["sequence"].to_numpy().astype(str)), dtype=object)
    stride = int(out["frame"].max()) + 1
    codes = sequences.get_indexer(out["sequence"])
    index = FrameIndex(sequences, codes.astype(np.int64) * stride + out["frame"].to_numpy(), stride)
    return out, index


def validate_truth(
    truth: pd.DataFrame, frames: pd.DataFrame, index: FrameIndex
) -> tuple[pd.DataFrame, np.ndarray]:
    """Check the truth table against the (validated) frames table.

    Returns
    -------
    truth : pandas.DataFrame
        The truth columns with clean dtypes, sorted by (sequence, frame, target).
    frame_id : numpy.ndarray of int64
        Row of the frames table of each truth row.

    Raises
    ------
    ValueError
        Missing columns; NaN, infinite or inverted boxes; ``visible`` outside [0, 1];
        a negative ``range_m``; a missing ``collision``; a (sequence, frame, target)
        listed twice; a (sequence, frame) the frames table does not have; or a ``t``
        that disagrees with the frames table's ``t`` for that frame (tables of
        different sequences or runs mixed).
    """
    table = "truth"
    keys = ("sequence", "frame", "target")
    require_columns(truth, TRUTH_COLUMNS, table)
    seq = _labels(truth, "sequence", table, keys)
    frame = _integers(truth, "frame", table, keys)
    target = _integers(truth, "target", table, keys)
    t = _floats(truth, "t", table, keys)
    boxes = _boxes(truth, table, keys)
    range_m = _floats(truth, "range_m", table, keys, allow_nan=True)
    visible = _floats(truth, "visible", table, keys)
    ttc_s = _floats(truth, "ttc_s", table, keys, allow_nan=True)
    bad = (visible < 0) | (visible > 1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{table}: {_where(truth, i, keys)}: 'visible' must be in [0, 1], got {visible[i]}"
        )
    bad = range_m < 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{table}: {_where(truth, i, keys)}: 'range_m' must be >= 0 or NaN, got {range_m[i]}"
        )
    collision = truth["collision"]
    if collision.isna().any():
        i = int(np.flatnonzero(collision.isna().to_numpy())[0])
        raise ValueError(f"{table}: {_where(truth, i, keys)}: 'collision' is missing")
    # A string "False" would be truthy: accept only booleans and 0/1.
    not_bool = ~collision.isin([True, False]).to_numpy()
    if not_bool.any():
        i = int(np.flatnonzero(not_bool)[0])
        raise ValueError(
            f"{table}: {_where(truth, i, keys)}: 'collision' must be a boolean, "
            f"got {_plain(collision.iloc[i])!r}"
        )
    fid = index.lookup(truth, seq, frame, table) if len(truth) else np.zeros(0, np.int64)
    frame_t = frames["t"].to_numpy()[fid]
    off = np.abs(t - frame_t) > T_TOLERANCE * np.maximum(1.0, np.abs(frame_t))
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise ValueError(
            f"{table}: {_where(truth, i, keys)} has t = {t[i]}, but the frames table has "
            f"t = {frame_t[i]} for that frame: truth and frames of different sequences or "
            "runs mixed?"
        )
    out = pd.DataFrame(
        {
            "sequence": seq,
            "frame": frame,
            "t": t,
            "target": target,
            "x0": boxes[:, 0],
            "y0": boxes[:, 1],
            "x1": boxes[:, 2],
            "y1": boxes[:, 3],
            "range_m": range_m,
            "visible": visible,
            "ttc_s": ttc_s,
            "collision": collision.astype(bool).to_numpy(),
        }
    )
    order = np.lexsort((target, fid))
    out = out.iloc[order].reset_index(drop=True)
    fid = fid[order]
    dup = (np.diff(fid) == 0) & (np.diff(out["target"].to_numpy()) == 0)
    if dup.any():
        i = int(np.flatnonzero(dup)[0]) + 1
        raise ValueError(
            f"{table}: sequence {out['sequence'].iloc[i]!r}, frame {out['frame'].iloc[i]}: "
            f"target {out['target'].iloc[i]} is listed twice"
        )
    return out, fid


def validate_detections(
    detections: pd.DataFrame,
    index: FrameIndex,
    detectors: Sequence[str] | None = None,
) -> tuple[pd.DataFrame, np.ndarray, tuple[str, ...]]:
    """Check the detections table against the (validated) frames table.

    Parameters
    ----------
    detections : pandas.DataFrame
        The detections table.
    index : FrameIndex
        From `validate_frames`.
    detectors : sequence of str, optional
        The detectors to score. A detector listed here but absent from the table is
        a silent detector (zero detections); a detector in the table but not listed
        is an error (nothing is dropped silently). Default: the detectors present.

    Returns
    -------
    detections : pandas.DataFrame
        Clean dtypes (``track`` nullable ``Int64``), sorted by detector, frame,
        descending score and box.
    frame_id : numpy.ndarray of int64
        Row of the frames table of each detection.
    detectors : tuple of str
        The detectors to score, sorted (or in the given order).
    """
    table = "detections"
    keys = ("detector", "sequence", "frame")
    require_columns(detections, DETECTION_COLUMNS, table)
    det = _labels(detections, "detector", table, keys)
    seq = _labels(detections, "sequence", table, keys)
    frame = _integers(detections, "frame", table, keys)
    boxes = _boxes(detections, table, keys)
    score = _floats(detections, "score", table, keys)
    try:
        track = pd.array(detections["track"].to_numpy(), dtype="Int64")
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{table}: column 'track' must hold integers or missing values ({exc})"
        ) from None
    present = tuple(sorted(set(det.tolist())))
    if detectors is None:
        chosen = present
    else:
        if isinstance(detectors, str):
            raise ValueError(f"detectors must be a list of names, got the string {detectors!r}")
        chosen = tuple(str(d) for d in detectors)
        if len(set(chosen)) != len(chosen):
            raise ValueError(f"detectors lists a name twice: {list(chosen)}")
        extra = sorted(set(present) - set(chosen))
        if extra:
            raise ValueError(
                f"{table}: detections of detector(s) {extra} are not in detectors={list(chosen)}; "
                "list them or filter the table first (nothing is dropped silently)"
            )
    fid = index.lookup(detections, seq, frame, table) if len(det) else np.zeros(0, np.int64)
    out = pd.DataFrame(
        {
            "detector": det,
            "sequence": seq,
            "frame": frame,
            "x0": boxes[:, 0],
            "y0": boxes[:, 1],
            "x1": boxes[:, 2],
            "y1": boxes[:, 3],
            "score": score,
            "track": track,
        }
    )
    det_code = pd.Index(chosen).get_indexer(det)
    order = np.lexsort((boxes[:, 3], boxes[:, 2], boxes[:, 1], boxes[:, 0], -score, fid, det_code))
    return out.iloc[order].reset_index(drop=True), fid[order], chosen


def validate_counts(counts: pd.DataFrame) -> pd.DataFrame:
    """Check a per-frame counts table (from `metrics.counting.count_frames`)."""
    table = "counts"
    keys = ("detector", "sequence", "frame")
    require_columns(counts, COUNT_COLUMNS, table)
    out = counts.copy()
    for column in ("tp", "fp", "fn", "tn"):
        values = _integers(counts, column, table, keys)
        negative = values < 0
        if negative.any():
            i = int(np.flatnonzero(negative)[0])
            raise ValueError(f"{table}: {_where(counts, i, keys)}: '{column}' is negative")
        out[column] = values
    bad_tn = ~np.isin(out["tn"].to_numpy(), (0, 1))
    if bad_tn.any():
        i = int(np.flatnonzero(bad_tn)[0])
        raise ValueError(f"{table}: {_where(counts, i, keys)}: 'tn' must be 0 or 1 per frame")
    return out


def validate_meta(
    meta: pd.DataFrame, sequences: Iterable[str], columns: Iterable[str]
) -> pd.DataFrame:
    """Check the meta table: one row per sequence, covering ``sequences``, with ``columns``.

    Returns the meta table indexed by sequence (as strings).
    """
    table = "meta"
    columns = list(columns)
    require_columns(meta, ["sequence", *columns], table)
    seq = _labels(meta, "sequence", table, ("sequence",))
    dup = pd.Index(seq).duplicated()
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        raise ValueError(f"{table}: sequence {seq[i]!r} has more than one row")
    out = meta.assign(sequence=seq).set_index("sequence")
    missing = sorted(set(sequences) - set(out.index))
    if missing:
        raise ValueError(f"{table}: no row for the sequence(s) {missing[:10]}")
    return out
