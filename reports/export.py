"""Export the detections (and truth) tables to the formats of external scorers.

Two targets, so results can be checked against the reference implementations:

MOTChallenge / TrackEval
    `write_trackeval` writes the layout TrackEval's ``scripts/run_mot_challenge.py``
    reads, for the benchmark name ``benchmark`` and split ``split``::

        out/gt/mot_challenge/seqmaps/<benchmark>-<split>.txt
        out/gt/mot_challenge/<benchmark>-<split>/<sequence>/gt/gt.txt
        out/gt/mot_challenge/<benchmark>-<split>/<sequence>/seqinfo.ini
        out/trackers/mot_challenge/<benchmark>-<split>/<detector>/data/<sequence>.txt

    and is scored with ``python scripts/run_mot_challenge.py --GT_FOLDER
    out/gt/mot_challenge --TRACKERS_FOLDER out/trackers/mot_challenge --BENCHMARK
    <benchmark> --SPLIT_TO_EVAL <split> --DO_PREPROC False``. Lines are
    ``frame, id, bb_left, bb_top, bb_width, bb_height, conf, -1, -1, -1`` for
    results and ``frame, id, bb_left, bb_top, bb_width, bb_height, 1, 1,
    visibility`` for ground truth (class 1, "pedestrian", the class TrackEval's
    MOTChallenge reader evaluates). MOTChallenge counts frames from 1 and pixels
    from 1, so ``frame = frame + 1``, ``bb_left = x0 + 1``, ``bb_top = y0 + 1``
    (`datasets.labels.read_mot` undoes exactly this). Detections without a track
    id (``track`` NaN or negative) get ids of their own, one per detection, above
    the largest track id of that detector and sequence: TrackEval then scores
    their detection quality (DetA, MOTA's FP/FN) while identity scores mean
    nothing for them.

AOT (the Airborne Object Tracking challenge's ``run_airborne_metrics.py``)
    `aot_results` / `write_aot_results` write one JSON file per detector: a list of
    ``{"img_name": ..., "detections": [{"n", "x", "y", "w", "h", "s",
    "track_id"}]}`` with ``x, y`` the box *centre* (the scorer's
    ``augment_with_detection_top_bottom_left_right`` takes them so) and ``s`` the
    detector's score unchanged. ``img_name`` must be the ground truth's image
    name: for AOT data pass `datasets.aot.image_names`; for any other dataset
    `write_aot_groundtruth` writes a ``groundtruth.json`` in AOT's layout whose
    image names are `default_img_name` (the same default the results use).

Inputs are the project's tables (`plumbing.schema`): detections ``detector,
sequence, frame, x0, y0, x1, y1, score, track``; truth ``sequence, frame, t,
target, x0, y0, x1, y1, range_m, visible, ...``; and a *seqinfo* table ``sequence,
n_frames, fps, width, height`` (`seqinfo_from_sequences` builds it).
"""

from __future__ import annotations

import configparser
import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from plumbing.schema import DETECTION_COLUMNS

SEQINFO_COLUMNS = ("sequence", "n_frames", "fps", "width", "height")


def _require(df: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"{what} table misses the columns {missing}; has {list(df.columns)}")


def seqinfo_from_sequences(sequences: Iterable[Any]) -> pd.DataFrame:
    """The seqinfo table of `datasets.model.Sequence` objects (``id``, ``camera``,
    ``n_frames``; a sequence of unknown length gets ``n_frames`` 0)."""
    rows = [
        {
            "sequence": s.id,
            "n_frames": int(s.n_frames or 0),
            "fps": float(s.camera.fps),
            "width": int(s.camera.width),
            "height": int(s.camera.height),
        }
        for s in sequences
    ]
    return pd.DataFrame(rows, columns=list(SEQINFO_COLUMNS))


def _track_ids(track: pd.Series) -> np.ndarray:
    """Track ids, with a fresh id for each untracked detection (NaN or < 0)."""
    values = pd.to_numeric(track, errors="coerce").to_numpy(dtype=float)
    untracked = ~np.isfinite(values) | (values < 0)
    ids = np.where(untracked, 0, values).astype(np.int64)
    start = int(ids[~untracked].max()) + 1 if (~untracked).any() else 1
    ids[untracked] = start + np.arange(int(untracked.sum()))
    return ids


def mot_lines(detections: pd.DataFrame) -> pd.DataFrame:
    """MOTChallenge result rows of the detections of one detector on one sequence.

    Returns
    -------
    DataFrame
        ``frame, id, bb_left, bb_top, bb_width, bb_height, conf, x, y, z`` sorted
        by frame and id (``x, y, z`` are -1: no world coordinates).
    """
    _require(detections, DETECTION_COLUMNS, "detections")
    d = detections
    out = pd.DataFrame(
        {
            "frame": d["frame"].to_numpy(np.int64) + 1,
            "id": _track_ids(d["track"]),
            "bb_left": d["x0"].to_numpy(float) + 1.0,
            "bb_top": d["y0"].to_numpy(float) + 1.0,
            "bb_width": (d["x1"] - d["x0"]).to_numpy(float),
            "bb_height": (d["y1"] - d["y0"]).to_numpy(float),
            "conf": d["score"].to_numpy(float),
            "x": -1,
            "y": -1,
            "z": -1,
        }
    )
    return out.sort_values(["frame", "id"], kind="stable").reset_index(drop=True)


def mot_gt_lines(truth: pd.DataFrame) -> pd.DataFrame:
    """MOTChallenge ground-truth rows of one sequence's truth table.

    Returns
    -------
    DataFrame
        ``frame, id, bb_left, bb_top, bb_width, bb_height, active, class,
        visibility`` (``active`` 1, ``class`` 1).
    """
    _require(truth, ("frame", "target", "x0", "y0", "x1", "y1", "visible"), "truth")
    out = pd.DataFrame(
        {
            "frame": truth["frame"].to_numpy(np.int64) + 1,
            "id": truth["target"].to_numpy(np.int64),
            "bb_left": truth["x0"].to_numpy(float) + 1.0,
            "bb_top": truth["y0"].to_numpy(float) + 1.0,
            "bb_width": (truth["x1"] - truth["x0"]).to_numpy(float),
            "bb_height": (truth["y1"] - truth["y0"]).to_numpy(float),
            "active": 1,
            "class": 1,
            "visibility": truth["visible"].to_numpy(float),
        }
    )
    return out.sort_values(["frame", "id"], kind="stable").reset_index(drop=True)


def _write_csv(df: pd.DataFrame, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    # repr-exact floats: '%.6g' would round 1234.5678 px to 1234.57.
    df.to_csv(path, header=False, index=False, lineterminator="\n")
    return path


def _seqinfo_rows(seqinfo: pd.DataFrame) -> dict[str, dict]:
    _require(seqinfo, SEQINFO_COLUMNS, "seqinfo")
    if seqinfo["sequence"].duplicated().any():
        dup = seqinfo.loc[seqinfo["sequence"].duplicated(), "sequence"].iloc[0]
        raise ValueError(f"seqinfo table lists sequence {dup!r} twice")
    return {str(r["sequence"]): r for r in seqinfo.to_dict("records")}


def write_trackeval(
    detections: pd.DataFrame,
    truth: pd.DataFrame,
    seqinfo: pd.DataFrame,
    out_dir: str | Path,
    *,
    benchmark: str = "AIRPROX",
    split: str = "test",
    detectors: Iterable[str] = (),
) -> Path:
    """Write detections and truth in TrackEval's MOTChallenge layout (module docstring).

    Every sequence of ``seqinfo`` gets a ground-truth folder and, for every
    detector in ``detections`` or ``detectors``, a result file (empty where the
    detector found nothing there). ``seqLength`` is the larger of ``n_frames`` and the last frame
    present in the tables (AOT flights number their frames from 1).

    Returns
    -------
    Path
        ``out_dir``.

    Raises
    ------
    ValueError
        A table misses columns, or a detection or truth row names a sequence that
        ``seqinfo`` does not list.
    """
    _require(detections, DETECTION_COLUMNS, "detections")
    info = _seqinfo_rows(seqinfo)
    for name, table in (("detections", detections), ("truth", truth)):
        unknown = sorted(set(table["sequence"]) - set(info))
        if unknown:
            raise ValueError(f"{name} name sequences not in the seqinfo table: {unknown}")
    out = Path(out_dir)
    bench = f"{benchmark}-{split}"
    gt_root = out / "gt" / "mot_challenge"
    seqmap = gt_root / "seqmaps" / f"{bench}.txt"
    seqmap.parent.mkdir(parents=True, exist_ok=True)
    seqmap.write_text("name\n" + "".join(f"{s}\n" for s in info))
    truth_by = dict(tuple(truth.groupby("sequence", sort=False)))
    dets_by = dict(tuple(detections.groupby(["detector", "sequence"], sort=False)))
    # A detector that ran but found nothing still gets (empty) result files.
    detectors = sorted(set(detections["detector"]) | set(detectors))
    for seq, row in info.items():
        seq_truth = truth_by.get(seq, truth.iloc[0:0])
        last = [int(row["n_frames"])]
        last += [int(seq_truth["frame"].max()) + 1] if len(seq_truth) else []
        for det in detectors:
            d = dets_by.get((det, seq))
            if d is not None and len(d):
                last.append(int(d["frame"].max()) + 1)
        folder = gt_root / bench / seq
        _write_csv(mot_gt_lines(seq_truth), folder / "gt" / "gt.txt")
        ini = configparser.ConfigParser()
        ini.optionxform = str  # keep TrackEval's camelCase keys
        ini["Sequence"] = {
            "name": seq,
            "imDir": "img1",
            "frameRate": f"{float(row['fps']):g}",
            "seqLength": str(max(last)),
            "imWidth": str(int(row["width"])),
            "imHeight": str(int(row["height"])),
            "imExt": ".png",
        }
        with (folder / "seqinfo.ini").open("w") as fh:
            ini.write(fh, space_around_delimiters=False)
        for det in detectors:
            d = dets_by.get((det, seq), detections.iloc[0:0])
            path = out / "trackers" / "mot_challenge" / bench / det / "data" / f"{seq}.txt"
            _write_csv(mot_lines(d), path)
    return out


def default_img_name(sequence: str, frame: int) -> str:
    """The image name `write_aot_groundtruth` and `aot_results` use for non-AOT data."""
    return f"{sequence}_{int(frame):06d}.png"


def _name_lookup(img_names: pd.DataFrame | None):
    if img_names is None:
        return default_img_name
    _require(img_names, ("sequence", "frame", "img_name"), "img_names")
    table = {
        (str(s), int(f)): str(n)
        for s, f, n in zip(img_names["sequence"], img_names["frame"], img_names["img_name"])
    }

    def lookup(sequence: str, frame: int) -> str:
        try:
            return table[(sequence, int(frame))]
        except KeyError:
            raise ValueError(
                f"img_names has no image for sequence {sequence!r} frame {int(frame)}"
            ) from None

    return lookup


def aot_results(
    detections: pd.DataFrame,
    img_names: pd.DataFrame | None = None,
    *,
    class_name: str = "airborne",
) -> dict[str, list[dict]]:
    """The AOT results records of each detector (module docstring).

    Parameters
    ----------
    detections : DataFrame
        The detections table.
    img_names : DataFrame, optional
        ``sequence, frame, img_name``; by default `default_img_name`.
    class_name : str
        The ``n`` field of every detection.

    Returns
    -------
    dict of str to list of dict
        Detector name to its records, one per image with detections, in sequence
        and frame order.
    """
    _require(detections, DETECTION_COLUMNS, "detections")
    name_of = _name_lookup(img_names)
    out: dict[str, list[dict]] = {}
    for (det, seq), d in detections.groupby(["detector", "sequence"], sort=True):
        d = d.sort_values("frame", kind="stable")
        ids = _track_ids(d["track"])
        x0, y0 = d["x0"].to_numpy(float), d["y0"].to_numpy(float)
        x1, y1 = d["x1"].to_numpy(float), d["y1"].to_numpy(float)
        frames, scores = d["frame"].to_numpy(np.int64), d["score"].to_numpy(float)
        records = out.setdefault(str(det), [])
        for frame in np.unique(frames):
            rows = np.flatnonzero(frames == frame)
            records.append(
                {
                    "img_name": name_of(str(seq), int(frame)),
                    "detections": [
                        {
                            "n": class_name,
                            "x": (x0[i] + x1[i]) / 2.0,
                            "y": (y0[i] + y1[i]) / 2.0,
                            "w": x1[i] - x0[i],
                            "h": y1[i] - y0[i],
                            "s": scores[i],
                            "track_id": int(ids[i]),
                        }
                        for i in rows
                    ],
                }
            )
    return out


def _dump(obj: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, allow_nan=True))
    tmp.replace(path)
    return path


def write_aot_results(
    detections: pd.DataFrame,
    out_dir: str | Path,
    img_names: pd.DataFrame | None = None,
) -> list[Path]:
    """Write `aot_results` as ``out_dir/<detector>.json`` (a results folder of the
    AOT scorer: it evaluates every file in it). Returns the paths written."""
    return [
        _dump(records, Path(out_dir) / f"{det}.json")
        for det, records in aot_results(detections, img_names).items()
    ]


def aot_groundtruth(truth: pd.DataFrame, seqinfo: pd.DataFrame) -> dict:
    """A truth table as AOT's ``groundtruth.json`` object.

    Every frame ``0 .. n_frames - 1`` of each seqinfo sequence gets an entity (so
    the scorer knows the frames without objects); each truth row becomes an
    object entity with ``id`` ``"Target<target>"``, ``bb = [x0, y0, w, h]``,
    ``blob.range_distance_m`` (null where unknown, so the object counts as
    unplanned), ``time`` in ns from ``frame / fps`` and ``labels.is_above_horizon``
    0 ("unclear": airprox does not know it). Image names are `default_img_name`.
    """
    _require(truth, ("sequence", "frame", "target", "x0", "y0", "x1", "y1", "range_m"), "truth")
    info = _seqinfo_rows(seqinfo)
    by_seq = dict(tuple(truth.groupby("sequence", sort=False)))
    samples: dict[str, dict] = {}
    for seq, row in info.items():
        fps = float(row["fps"])
        t = by_seq.get(seq, truth.iloc[0:0])
        frames = set(range(int(row["n_frames"]))) | set(t["frame"].astype(int))
        objects: dict[int, list[dict]] = {}
        for r in t.itertuples(index=False):
            rng = float(r.range_m)
            objects.setdefault(int(r.frame), []).append(
                {
                    "id": f"Target{int(r.target)}",
                    "bb": [float(r.x0), float(r.y0), float(r.x1 - r.x0), float(r.y1 - r.y0)],
                    "blob_range": None if math.isnan(rng) else rng,
                }
            )
        entities = []
        for frame in sorted(frames):
            base = {
                "time": round(frame / fps * 1e9),
                "flight_id": seq,
                "img_name": default_img_name(seq, frame),
            }
            if frame not in objects:
                entities.append({**base, "blob": {"frame": frame}})
            for obj in objects.get(frame, []):
                entities.append(
                    {
                        **base,
                        "blob": {"frame": frame, "range_distance_m": obj["blob_range"]},
                        "id": obj["id"],
                        "bb": obj["bb"],
                        "labels": {"is_above_horizon": 0},
                    }
                )
        samples[seq] = {
            "metadata": {
                "data_path": f"{seq}/",
                "fps": fps,
                "number_of_frames": len(frames),
                "resolution": {"width": int(row["width"]), "height": int(row["height"])},
            },
            "entities": entities,
        }
    return {"metadata": {"source": "airprox"}, "samples": samples}


def write_aot_groundtruth(truth: pd.DataFrame, seqinfo: pd.DataFrame, out_dir: str | Path) -> Path:
    """Write `aot_groundtruth` as ``out_dir/groundtruth.json`` and return its path."""
    return _dump(aot_groundtruth(truth, seqinfo), Path(out_dir) / "groundtruth.json")


def records_to_frame(records: Mapping[str, list[dict]]) -> pd.DataFrame:
    """Flatten `aot_results` back to ``detector, img_name, n, x, y, w, h, s, track_id``
    (the scorer's own flattening; for checks and tests)."""
    rows = [
        {"detector": det, "img_name": rec["img_name"], **d}
        for det, recs in records.items()
        for rec in recs
        for d in rec["detections"]
    ]
    cols = ["detector", "img_name", "n", "x", "y", "w", "h", "s", "track_id"]
    return pd.DataFrame(rows, columns=cols)
