"""Box label files of real footage, read into one table, and turned into truth tables.

Three text forms are read, each into a *labels table* with the columns
``frame, target, x0, y0, x1, y1, visible, label`` (`LABEL_COLUMNS`; boxes in the
project's pixel convention: origin at the top-left corner of the image, ``x`` the
column):

``csv`` (the simple form)
    A header line ``frame,x,y,width,height`` with an optional sixth column
    ``label``; ``frame`` counted from 0; ``x, y`` the top-left corner of the box in
    the project's convention (so a box covering pixel columns 10..19 has ``x = 10``,
    ``width = 10``). Several rows of one frame are several targets, numbered 0, 1,
    ... in file order (the form has no identities).
``mot`` (MOTChallenge)
    No header; ``frame, id, bb_left, bb_top, bb_width, bb_height, conf[, ...]`` with
    ``frame`` counted from 1 and ``bb_left, bb_top`` 1-based pixel indices (the
    top-left pixel is (1, 1)), so ``x0 = bb_left - 1``. In ground truth, rows with
    ``conf == 0`` are MOTChallenge's "ignore" marker and are dropped; a 9th column
    is the visibility ratio, kept as ``visible``. `reports.export` writes the same convention, so a
    round trip is exact.
``halmstad``
    The Halmstad dataset's labels converted from MATLAB (``frame,label,x,y,width,height``,
    ``frame`` from 0). MATLAB's Video Labeler gives boxes in MATLAB's spatial
    coordinates, where the centre of the top-left pixel is (1, 1) and its corner
    (0.5, 0.5); the project puts that corner at (0, 0), so ``x0 = x - 0.5``.

A malformed row (wrong number of fields, a field that is not a number, a frame
that is not a whole number >= 0, a width or height <= 0) is unrecoverable: the
readers raise `ValueError` naming the file, the line and the column.

`labels_to_truth` turns a labels table into the truth table of `datasets.truth`,
clipping boxes to the image; its recoverable cases (labels for frames the video
does not have, boxes entirely outside the image) are dropped with a `DataWarning`.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd

from datasets.model import MAX_FRAME, Camera, DataWarning
from datasets.truth import truth_frame

LABEL_COLUMNS: tuple[str, ...] = ("frame", "target", "x0", "y0", "x1", "y1", "visible", "label")

LabelFormat = Literal["csv", "mot", "halmstad"]

SIMPLE_HEADER = ("frame", "x", "y", "width", "height")
HALMSTAD_HEADER = ("frame", "label", "x", "y", "width", "height")


def _rows(path: Path) -> list[tuple[int, list[str]]]:
    """Non-blank rows of a CSV file with their 1-based line numbers."""
    if not path.is_file():
        raise ValueError(f"label file {str(path)!r} does not exist")
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            rows = []
            for fields in reader:
                if any(f.strip() for f in fields):
                    rows.append((reader.line_num, [f.strip() for f in fields]))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(
            f"label file {str(path)!r} is not a readable CSV text file: {exc}"
        ) from exc
    return rows


def _numbers(
    path: Path, rows: list[tuple[int, list[str]]], columns: dict[str, int]
) -> dict[str, np.ndarray]:
    """Parse the named columns as floats; raise naming the first bad line."""
    out = {}
    for name, col in columns.items():
        text = pd.Series([fields[col] for _, fields in rows], dtype=object)
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"label file {str(path)!r}, line {rows[i][0]}: column '{name}' must be a finite "
                f"number, got {rows[i][1][col]!r}"
            )
        out[name] = values
    return out


def _check_counts(path: Path, rows: list[tuple[int, list[str]]], allowed: tuple[int, ...]) -> None:
    for line, fields in rows:
        if len(fields) not in allowed:
            want = " or ".join(str(n) for n in allowed)
            raise ValueError(
                f"label file {str(path)!r}, line {line}: expected {want} fields, got "
                f"{len(fields)}: {','.join(fields)!r}"
            )


def _check_frames_and_sizes(
    path: Path, rows: list[tuple[int, list[str]]], frame: np.ndarray, w: np.ndarray, h: np.ndarray
) -> None:
    bad = (frame < 0) | (frame != np.round(frame))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"label file {str(path)!r}, line {rows[i][0]}: frame must be a whole number >= 0 "
            f"(counted from 0; MOTChallenge files count from 1), got {rows[i][1][0]!r}"
        )
    # Checked before the cast to int64, which would wrap a value like 1e20.
    bad = frame > MAX_FRAME
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"label file {str(path)!r}, line {rows[i][0]}: frame {rows[i][1][0]!r} is beyond "
            f"the largest accepted frame number {MAX_FRAME}"
        )
    bad = (w <= 0) | (h <= 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"label file {str(path)!r}, line {rows[i][0]}: width and height must be > 0, got "
            f"{w[i]:g} x {h[i]:g}"
        )


def _table(
    frame: np.ndarray,
    target: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    w: np.ndarray,
    h: np.ndarray,
    visible: np.ndarray,
    label: list[str],
) -> pd.DataFrame:
    df = pd.DataFrame(
        {
            "frame": frame.astype(np.int64),
            "target": target.astype(np.int64),
            "x0": x,
            "y0": y,
            "x1": x + w,
            "y1": y + h,
            "visible": visible.astype(float),
            "label": pd.Series(label, dtype=object),
        }
    )
    return df.sort_values(["frame", "target"], kind="stable").reset_index(drop=True)


def _rank_in_frame(frame: np.ndarray) -> np.ndarray:
    """0, 1, ... for the rows of each frame, in file order."""
    return pd.Series(frame).groupby(frame).cumcount().to_numpy()


def empty_labels() -> pd.DataFrame:
    """A labels table with no rows."""
    z = np.zeros(0)
    return _table(z, z, z, z, z, z, z, [])


def read_simple_csv(path: str | Path) -> pd.DataFrame:
    """Read the simple ``frame,x,y,width,height[,label]`` form (see the module docstring)."""
    path = Path(path)
    rows = _rows(path)
    if not rows:
        raise ValueError(f"label file {str(path)!r} is empty (expected a header line)")
    header_line, header = rows[0]
    names = tuple(h.lower() for h in header)
    if names not in (SIMPLE_HEADER, (*SIMPLE_HEADER, "label")):
        hint = (
            ' (that is the Halmstad form: labels_format = "halmstad" reads it)'
            if names == HALMSTAD_HEADER
            else ""
        )
        raise ValueError(
            f"label file {str(path)!r}, line {header_line}: header must be "
            f"'{','.join(SIMPLE_HEADER)}' with an optional ',label', got "
            f"{','.join(header)!r}{hint}"
        )
    rows = rows[1:]
    if not rows:
        return empty_labels()
    _check_counts(path, rows, (len(names),))
    v = _numbers(path, rows, {n: i for i, n in enumerate(SIMPLE_HEADER)})
    _check_frames_and_sizes(path, rows, v["frame"], v["width"], v["height"])
    label = [f[5] for _, f in rows] if len(names) == 6 else [""] * len(rows)
    return _table(
        v["frame"],
        _rank_in_frame(v["frame"]),
        v["x"],
        v["y"],
        v["width"],
        v["height"],
        np.ones(len(rows)),
        label,
    )


def read_mot(path: str | Path, *, ignore_zero_conf: bool = True) -> pd.DataFrame:
    """Read a MOTChallenge box file (see the module docstring).

    ``ignore_zero_conf`` drops rows whose 7th column is 0: in a ground-truth file
    that column is the "consider this box" flag; in a results file it is the
    detector's score, so pass False to read one.
    """
    path = Path(path)
    rows = _rows(path)
    if not rows:
        return empty_labels()
    _check_counts(path, rows, (6, 7, 8, 9, 10))
    cols = {"frame": 0, "id": 1, "bb_left": 2, "bb_top": 3, "bb_width": 4, "bb_height": 5}
    v = _numbers(path, rows, cols)
    frame = v["frame"] - 1
    _check_frames_and_sizes(path, rows, frame, v["bb_width"], v["bb_height"])
    has_conf = np.array([len(f) >= 7 for _, f in rows])
    conf = np.ones(len(rows))
    if has_conf.any():
        sub = [r for r, keep in zip(rows, has_conf) if keep]
        conf[has_conf] = _numbers(path, sub, {"conf": 6})["conf"]
    visible = np.ones(len(rows))
    has_vis = np.array([len(f) == 9 for _, f in rows])
    if has_vis.any():
        sub = [r for r, keep in zip(rows, has_vis) if keep]
        vis = _numbers(path, sub, {"visibility": 8})["visibility"]
        if ((vis < 0) | (vis > 1)).any():
            i = int(np.flatnonzero((vis < 0) | (vis > 1))[0])
            raise ValueError(
                f"label file {str(path)!r}, line {sub[i][0]}: visibility must be in [0, 1], "
                f"got {vis[i]:g}"
            )
        visible[has_vis] = vis
    ids = v["id"]
    # 2**53: every whole number up to it is exact in a float and fits an int64.
    bad = (ids != np.round(ids)) | (np.abs(ids) > 2**53)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"label file {str(path)!r}, line {rows[i][0]}: id must be a whole number of at "
            f"most 2**53 in size, got {rows[i][1][1]!r}"
        )
    keep = conf != 0 if ignore_zero_conf else np.ones(len(rows), dtype=bool)
    dup = pd.DataFrame({"frame": frame, "id": ids})[keep].duplicated()
    if dup.any():
        i = int(np.flatnonzero(keep)[np.flatnonzero(dup.to_numpy())[0]])
        raise ValueError(
            f"label file {str(path)!r}, line {rows[i][0]}: id {int(ids[i])} appears twice in "
            f"frame {int(frame[i]) + 1}"
        )
    return _table(
        frame[keep],
        ids[keep],
        v["bb_left"][keep] - 1.0,
        v["bb_top"][keep] - 1.0,
        v["bb_width"][keep],
        v["bb_height"][keep],
        visible[keep],
        [""] * int(keep.sum()),
    )


def read_halmstad_csv(path: str | Path) -> pd.DataFrame:
    """Read a Halmstad ``*_LABELS.csv`` file (see the module docstring)."""
    path = Path(path)
    rows = _rows(path)
    if not rows:
        raise ValueError(f"label file {str(path)!r} is empty (expected a header line)")
    header_line, header = rows[0]
    if tuple(h.lower() for h in header) != HALMSTAD_HEADER:
        raise ValueError(
            f"label file {str(path)!r}, line {header_line}: header must be "
            f"'{','.join(HALMSTAD_HEADER)}', got {','.join(header)!r}"
        )
    rows = rows[1:]
    if not rows:
        return empty_labels()
    _check_counts(path, rows, (6,))
    v = _numbers(path, rows, {"frame": 0, "x": 2, "y": 3, "width": 4, "height": 5})
    _check_frames_and_sizes(path, rows, v["frame"], v["width"], v["height"])
    return _table(
        v["frame"],
        _rank_in_frame(v["frame"]),
        v["x"] - 0.5,
        v["y"] - 0.5,
        v["width"],
        v["height"],
        np.ones(len(rows)),
        [f[1].upper() for _, f in rows],
    )


def sniff_format(path: str | Path) -> Literal["csv", "mot"]:
    """``"csv"`` if the first non-blank line starts with the word ``frame``, else ``"mot"``."""
    rows = _rows(Path(path))
    if rows and rows[0][1] and rows[0][1][0].lower() == "frame":
        return "csv"
    return "mot"


def read_labels(path: str | Path, fmt: str) -> pd.DataFrame:
    """Read a label file in the form ``fmt`` (``"csv"``, ``"mot"``, ``"halmstad"``, or
    ``"auto"``: `sniff_format`)."""
    if fmt == "auto":
        fmt = sniff_format(path)
    readers = {"csv": read_simple_csv, "mot": read_mot, "halmstad": read_halmstad_csv}
    if fmt not in readers:
        raise ValueError(f"label format {fmt!r} is not one of auto, {', '.join(readers)}")
    return readers[fmt](path)


def labels_to_truth(
    labels: pd.DataFrame,
    *,
    sequence: str,
    camera: Camera,
    n_frames: int | None,
    where: str,
    range_m: np.ndarray | None = None,
) -> pd.DataFrame:
    """The truth table (`datasets.truth`) of one sequence from its labels table.

    Boxes are clipped to the image. Rows for frames ``>= n_frames`` (the video
    does not have them) and rows whose box lies entirely outside the image are
    dropped, each kind with one `DataWarning` naming ``where`` and the frames.
    ``t = frame / fps``; ``range_m`` NaN unless given (one value per label row);
    ``ttc_s`` NaN; ``collision`` False (a single camera on the ground or a video
    without navigation data says nothing about closest approach).
    """
    labels = labels.reset_index(drop=True)
    ranges = np.full(len(labels), np.nan) if range_m is None else np.asarray(range_m, float)
    keep = np.ones(len(labels), dtype=bool)
    frames = labels["frame"].to_numpy()
    if n_frames is not None:
        beyond = frames >= n_frames
        if beyond.any():
            lost = np.unique(frames[beyond])
            warnings.warn(
                f"{where}: {int(beyond.sum())} label rows are for frames the video does not have "
                f"(it has {n_frames} frames, labels go up to frame {int(lost.max())}); those "
                "rows are dropped",
                DataWarning,
                stacklevel=2,
            )
            keep &= ~beyond
    x0 = np.clip(labels["x0"].to_numpy(float), 0.0, camera.width)
    x1 = np.clip(labels["x1"].to_numpy(float), 0.0, camera.width)
    y0 = np.clip(labels["y0"].to_numpy(float), 0.0, camera.height)
    y1 = np.clip(labels["y1"].to_numpy(float), 0.0, camera.height)
    outside = keep & ((x1 <= x0) | (y1 <= y0))
    if outside.any():
        warnings.warn(
            f"{where}: {int(outside.sum())} label boxes lie entirely outside the "
            f"{camera.width}x{camera.height} image (first in frame "
            f"{int(frames[outside][0])}); they are dropped",
            DataWarning,
            stacklevel=2,
        )
        keep &= ~outside
    idx = np.flatnonzero(keep)
    table = pd.DataFrame(
        {
            "sequence": sequence,
            "frame": frames[idx],
            "t": frames[idx] / camera.fps,
            "target": labels["target"].to_numpy()[idx],
            "x0": x0[idx],
            "y0": y0[idx],
            "x1": x1[idx],
            "y1": y1[idx],
            "range_m": ranges[idx],
            "visible": labels["visible"].to_numpy(float)[idx],
            "ttc_s": np.nan,
            "collision": False,
        }
    )
    return truth_frame(table.to_dict("records"), where)
