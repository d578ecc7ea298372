"""`aot`: the Airborne Object Tracking dataset (Amazon Prime Air / AIcrowd, 2021).

About 5,000 flights of ~120 s at 10 Hz, 2448x2048 grayscale PNG frames from a
camera on an aircraft, with boxes of the other airborne objects. The planned
intruder has a range (``blob.range_distance_m``); unplanned objects (birds, other
traffic) do not.

Layout read (one "part" of the dataset, e.g. ``part1/``)::

    root/ImageSets/groundtruth.json
    root/Images/<flight_id>/<img_name>      (PNG frames)

``groundtruth.json`` is ``{"samples": {flight_id: {"metadata": {...}, "entities":
[...]}}}``. ``metadata`` has ``resolution: {width, height}`` and ``fps``. Each
entity is one frame, or one object in one frame: ``blob.frame`` (the frame number),
``img_name``, optionally ``time`` (ns timestamp); an object also has ``id``
(``"Airplane1"``, ``"Bird2"``, ...), ``bb = [x_left, y_top, w, h]`` in pixels and
``blob.range_distance_m`` (NaN or null when unknown).

Mapping to airprox
    one sequence per flight, its id the flight id; frame indices are AOT's frame
    numbers; ``t`` from ``time`` (seconds since the flight's first frame) where
    every frame has one, else ``(frame - first) / fps``; ``target`` numbers the
    object ids of a flight in sorted order; ``range_m`` from
    ``blob.range_distance_m``; ``visible`` 1.0; ``ttc_s`` NaN and ``collision``
    False (AOT gives neither). `AotSequence.image_names` maps frames back to AOT
    image names for `reports.export.aot_results`. AOT's boxes use the project's
    pixel convention (left/top edge), so they are taken as they are.
    ``meta``: ``source = "aot"``, ``part`` (the name of ``root``), ``flight``.

Problems
    ``groundtruth.json`` missing, not valid JSON, or missing a field above raises
    `ValueError` naming the file, the flight and the entity. A flight whose
    ``Images/<flight_id>/`` folder is absent (a partial download: the full dataset
    is ~11 TB) is skipped with a `DataWarning`; a missing or undecodable frame file
    is skipped with a `DataWarning` when the frames are read.

The whole JSON is parsed with `json.load` (the standard library has no streaming
parser): a part's full ``groundtruth.json`` needs several GB of memory, the
frames themselves are read one at a time.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from datasets.decoding import read_images
from datasets.model import (
    MAX_FRAME,
    Camera,
    DataWarning,
    Frame,
    Sequence,
    validate_sequence_id,
)
from datasets.registry import register
from datasets.truth import truth_frame
from plumbing.params import param, validate

GROUNDTRUTH = Path("ImageSets") / "groundtruth.json"


@dataclass(frozen=True)
class FlightTruth:
    """The parsed ground truth of one flight (compact arrays, cheap to pickle).

    Attributes
    ----------
    frames : (N,) int64 ndarray
        Frame numbers, increasing.
    img_names : tuple of str
        Image file name of each frame.
    times : (N,) float64 ndarray
        Seconds since the first frame.
    boxes : (M, 4) float64 ndarray
        ``x0, y0, x1, y1`` of each object row.
    box_frames, box_targets : (M,) int64 ndarray
        Frame number and target number of each object row.
    ranges : (M,) float64 ndarray
        Range in metres of each object row (NaN where unknown).
    object_ids : tuple of str
        AOT object id of each target number.
    """

    frames: np.ndarray
    img_names: tuple[str, ...]
    times: np.ndarray
    boxes: np.ndarray
    box_frames: np.ndarray
    box_targets: np.ndarray
    ranges: np.ndarray
    object_ids: tuple[str, ...]


class AotSequence(Sequence):
    """One AOT flight: frames read lazily from ``Images/<flight_id>/``."""

    def __init__(
        self,
        flight_id: str,
        folder: str,
        camera: Camera,
        truth: FlightTruth,
        meta: Mapping[str, str],
    ) -> None:
        self.id = validate_sequence_id(flight_id)
        self.folder = str(folder)
        self.camera = camera
        self._truth = truth
        self.meta = {str(k): str(v) for k, v in meta.items()}
        frames = truth.frames
        self.n_frames = int(frames[-1] - frames[0] + 1) if len(frames) else 0

    def frames(self) -> Iterator[Frame]:
        tr = self._truth
        if not len(tr.frames):
            return
        folder = Path(self.folder)
        t_of = dict(zip(tr.frames.tolist(), tr.times.tolist()))
        files = ((int(k), folder / name) for k, name in zip(tr.frames, tr.img_names))
        for index, image in read_images(
            files,
            size=self.camera.size,
            n_frames=self.n_frames,
            where=f"AOT flight {self.id!r}",
            first_index=int(tr.frames[0]),
        ):
            yield Frame(index=index, t=t_of[index], image=image)

    def truth(self) -> pd.DataFrame:
        tr = self._truth
        t_of = dict(zip(tr.frames.tolist(), tr.times.tolist()))
        table = pd.DataFrame(
            {
                "sequence": self.id,
                "frame": tr.box_frames,
                "t": [t_of[k] for k in tr.box_frames.tolist()],
                "target": tr.box_targets,
                "x0": tr.boxes[:, 0],
                "y0": tr.boxes[:, 1],
                "x1": tr.boxes[:, 2],
                "y1": tr.boxes[:, 3],
                "range_m": tr.ranges,
                "visible": 1.0,
                "ttc_s": np.nan,
                "collision": False,
            }
        )
        return truth_frame(table.to_dict("records"), f"AOT flight {self.id!r}")

    def image_names(self) -> pd.DataFrame:
        """``sequence, frame, img_name`` of every frame (for `reports.export`)."""
        tr = self._truth
        return pd.DataFrame(
            {"sequence": self.id, "frame": tr.frames, "img_name": list(tr.img_names)}
        )

    @property
    def object_ids(self) -> tuple[str, ...]:
        """AOT object id of each ``target`` number of the truth table."""
        return self._truth.object_ids


def _field(obj: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(obj, dict) or key not in obj:
        raise ValueError(f"{where}: missing field '{key}'")
    value = obj[key]
    if not isinstance(value, kind) or isinstance(value, bool):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise ValueError(f"{where}: field '{key}' must be {names}, got {value!r}")
    return value


def _positive_int(obj: Any, key: str, where: str) -> int:
    value = _field(obj, key, (int, float), where)
    if value <= 0 or value != int(value):
        raise ValueError(f"{where}: field '{key}' must be a whole number > 0, got {value!r}")
    return int(value)


def parse_flight(
    flight_id: str, sample: Any, where: str, hfov_deg: float = 60.0
) -> tuple[Camera, FlightTruth]:
    """Check and convert one ``samples`` entry of ``groundtruth.json``.

    Returns the nominal camera (size and fps from ``metadata``, ``hfov_deg``) and
    the flight truth. Boxes are clipped to the image; a box entirely outside it is
    dropped with a `DataWarning`.

    Raises
    ------
    ValueError
        Naming ``where``, the flight and the entity index of the first problem.
    """
    here = f"{where}: flight {flight_id!r}"
    metadata = _field(sample, "metadata", dict, here)
    resolution = _field(metadata, "resolution", dict, f"{here} metadata")
    width = _positive_int(resolution, "width", f"{here} metadata.resolution")
    height = _positive_int(resolution, "height", f"{here} metadata.resolution")
    fps = float(_field(metadata, "fps", (int, float), f"{here} metadata"))
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"{here} metadata: field 'fps' must be > 0, got {fps!r}")
    entities = _field(sample, "entities", list, here)

    frame_names: dict[int, str] = {}
    frame_times: dict[int, int | None] = {}
    rows: list[tuple[int, str, float, float, float, float, float]] = []
    for i, entity in enumerate(entities):
        at = f"{here} entity {i}"
        blob = _field(entity, "blob", dict, at)
        frame = _field(blob, "frame", (int, float), f"{at} blob")
        # isfinite first: int() of NaN or inf raises without the file's name.
        if not math.isfinite(frame) or frame < 0 or frame != int(frame):
            raise ValueError(f"{at} blob: field 'frame' must be a whole number >= 0, got {frame}")
        if frame > MAX_FRAME:
            raise ValueError(
                f"{at} blob: field 'frame' is {frame}, beyond the largest accepted frame "
                f"number {MAX_FRAME}"
            )
        frame = int(frame)
        name = _field(entity, "img_name", str, at)
        if not name or name in (".", "..") or "/" in name or "\\" in name:
            raise ValueError(
                f"{at}: field 'img_name' must be a file name inside the flight's folder, "
                f"got {name!r}"
            )
        if frame_names.setdefault(frame, name) != name:
            raise ValueError(
                f"{at}: frame {frame} has two image names, {frame_names[frame]!r} and {name!r}"
            )
        time = entity.get("time") if isinstance(entity, dict) else None
        if time is not None and (
            not isinstance(time, int | float) or isinstance(time, bool) or not math.isfinite(time)
        ):
            raise ValueError(f"{at}: field 'time' must be a number (ns), got {time!r}")
        frame_times.setdefault(frame, time)
        if "id" not in entity:
            continue  # a frame without objects
        object_id = _field(entity, "id", str, at)
        bb = _field(entity, "bb", list, at)
        if len(bb) != 4 or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in bb
        ):
            raise ValueError(f"{at}: field 'bb' must be 4 finite numbers [x, y, w, h], got {bb!r}")
        if bb[2] <= 0 or bb[3] <= 0:
            raise ValueError(f"{at}: field 'bb' must have w > 0 and h > 0, got {bb!r}")
        rng = blob.get("range_distance_m")
        if rng is not None and not isinstance(rng, int | float):
            raise ValueError(f"{at} blob: field 'range_distance_m' must be a number, got {rng!r}")
        rows.append(
            (
                frame,
                object_id,
                float(bb[0]),
                float(bb[1]),
                float(bb[2]),
                float(bb[3]),
                float("nan") if rng is None else float(rng),
            )
        )

    frames = np.array(sorted(frame_names), dtype=np.int64)
    if frames.size and all(frame_times[k] is not None for k in frames.tolist()):
        stamps = np.array([frame_times[k] for k in frames.tolist()], dtype=np.float64)
        times = (stamps - stamps[0]) / 1e9
    else:
        times = (frames - (frames[0] if frames.size else 0)) / fps
    object_ids = tuple(sorted({r[1] for r in rows}))
    number = {oid: k for k, oid in enumerate(object_ids)}
    arr = np.array([r[2:6] for r in rows], dtype=np.float64).reshape(-1, 4)
    boxes = np.column_stack([arr[:, 0], arr[:, 1], arr[:, 0] + arr[:, 2], arr[:, 1] + arr[:, 3]])
    boxes[:, [0, 2]] = np.clip(boxes[:, [0, 2]], 0.0, width)
    boxes[:, [1, 3]] = np.clip(boxes[:, [1, 3]], 0.0, height)
    inside = (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
    if not inside.all():
        first = rows[int(np.flatnonzero(~inside)[0])]
        warnings.warn(
            f"{here}: {int((~inside).sum())} boxes lie entirely outside the {width}x{height} "
            f"image (first: object {first[1]!r} in frame {first[0]}); they are dropped",
            DataWarning,
            stacklevel=2,
        )
        rows = [r for r, ok in zip(rows, inside) if ok]
        boxes = boxes[inside]
    truth = FlightTruth(
        frames=frames,
        img_names=tuple(frame_names[k] for k in frames.tolist()),
        times=times.astype(np.float64),
        boxes=boxes,
        box_frames=np.array([r[0] for r in rows], dtype=np.int64),
        box_targets=np.array([number[r[1]] for r in rows], dtype=np.int64),
        ranges=np.array([r[6] for r in rows], dtype=np.float64),
        object_ids=object_ids,
    )
    return Camera.from_fov(width, height, hfov_deg, fps), truth


def load_groundtruth(root: str | Path) -> dict[str, Any]:
    """Read ``root/ImageSets/groundtruth.json`` and return its ``samples`` mapping.

    Raises
    ------
    ValueError
        The file is missing, not valid JSON, or has no ``samples`` object.
    """
    path = Path(root) / GROUNDTRUTH
    if not path.is_file():
        raise ValueError(
            f"AOT ground truth {str(path)!r} does not exist (expected "
            f"<root>/{GROUNDTRUTH.as_posix()})"
        )
    try:
        with path.open(encoding="utf-8") as fh:
            data = json.load(fh)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"AOT ground truth {str(path)!r} is not valid JSON: {exc.msg} at line {exc.lineno} "
            f"column {exc.colno}"
        ) from exc
    except UnicodeDecodeError as exc:
        raise ValueError(f"AOT ground truth {str(path)!r} is not UTF-8 text: {exc}") from exc
    except RecursionError:
        raise ValueError(
            f"AOT ground truth {str(path)!r} is nested too deeply to parse (the layout is "
            "samples -> flight -> entities -> entity -> blob)"
        ) from None
    samples = _field(data, "samples", dict, f"AOT ground truth {str(path)!r}")
    return samples


@dataclass(frozen=True)
class AotDatasetParams:
    """Parameters of the `aot` dataset.

    Attributes
    ----------
    root : str
        Folder of one AOT part, holding ``ImageSets/groundtruth.json`` and
        ``Images/`` (default ``data/aot/part1``, relative to the working directory;
        airprox ships no AOT data).
    flights : tuple of str
        Flight ids to read; empty (default) reads every flight whose image folder
        is present.
    max_flights : int
        Read at most this many flights, in flight-id order (0, the default: all).
    hfov_deg : float
        Horizontal field of view of the nominal camera, degrees (default 60, not a
        calibration: AOT gives none in ``groundtruth.json``).
    """

    root: str = "data/aot/part1"
    flights: tuple[str, ...] = ()
    max_flights: int = param(0, integer=True, ge=0)
    hfov_deg: float = param(60.0, gt=0, lt=180)

    def __post_init__(self) -> None:
        validate(self)


@register("aot")
class AotDataset:
    """The flights of one AOT part (module docstring)."""

    Params = AotDatasetParams
    group_columns = ("part", "flight")

    # No ``seed``: recorded footage is the same whatever the seed, and saying so
    # lets `tune` refuse validation and test splits that would share clips.
    def __init__(self, params: AotDatasetParams | None = None) -> None:
        self.params = params if params is not None else AotDatasetParams()

    def sequences(self) -> list[Sequence]:
        """One sequence per flight with images, in flight-id order.

        Raises
        ------
        ValueError
            ``groundtruth.json`` is missing or invalid (see `parse_flight`), a
            listed flight is not in it, or no flight has an image folder.
        """
        p = self.params
        root = Path(p.root)
        samples = load_groundtruth(root)
        where = f"AOT ground truth {str(root / GROUNDTRUTH)!r}"
        unknown = [f for f in p.flights if f not in samples]
        if unknown:
            raise ValueError(f"{where}: flights {unknown} are not in it")
        chosen = sorted(p.flights) if p.flights else sorted(samples)
        part = root.resolve().name
        sequences: list[Sequence] = []
        for flight_id in chosen:
            folder = root / "Images" / flight_id
            camera, truth = parse_flight(flight_id, samples[flight_id], where, p.hfov_deg)
            if not folder.is_dir():
                warnings.warn(
                    f"AOT flight {flight_id!r}: image folder {str(folder)!r} is missing; the "
                    "flight is skipped",
                    DataWarning,
                    stacklevel=2,
                )
                continue
            meta = {"source": "aot", "part": part, "flight": flight_id}
            sequences.append(AotSequence(flight_id, str(folder), camera, truth, meta))
            if p.max_flights and len(sequences) >= p.max_flights:
                break
        if not sequences:
            raise ValueError(
                f"{where}: none of its {len(chosen)} selected flights has an image folder "
                f"under {str(root / 'Images')!r}"
            )
        return sequences


def image_names(sequences: list[Sequence]) -> pd.DataFrame:
    """``sequence, frame, img_name`` for every frame of the AOT sequences given."""
    tables = [s.image_names() for s in sequences if isinstance(s, AotSequence)]
    if not tables:
        return pd.DataFrame({"sequence": [], "frame": [], "img_name": []})
    return pd.concat(tables, ignore_index=True)
