"""`video`: bring your own footage — one video file or one folder of images, with
optional box labels.

The labels are a simple CSV ``frame,x,y,width,height[,label]`` (frame from 0) or a
MOTChallenge file (frame from 1); `datasets.labels` describes both. Without labels
the sequence has an empty truth table: the detectors still run and their
detections and timings are recorded, but every detection scores as a false alarm.

The camera's intrinsics are not known for such footage: the `Camera` is square
pixels with the principal point at the image centre and the horizontal field of
view ``hfov_deg`` (a nominal value, not a calibration; set it if you know it).

Recoverable problems (see `datasets.decoding` and `datasets.labels`) issue a
`DataWarning` and skip what cannot be used: an unreadable frame, a missing image
in a numbered folder, labels for frames the footage does not have, boxes entirely
outside the image. A video that does not open, a missing label file or a label
file with a malformed row raises `ValueError` naming the file (and line).

Example config::

    [dataset]
    name = "video"
    [dataset.params]
    path = "footage/approach.mp4"
    labels = "footage/approach.csv"
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pandas as pd

from datasets.decoding import list_image_files, probe_video, read_image, read_images, read_video
from datasets.labels import labels_to_truth, read_labels
from datasets.model import Camera, Frame, Sequence, validate_sequence_id
from datasets.registry import register
from datasets.truth import empty_truth
from plumbing.params import param, validate


def sequence_id_from_name(name: str) -> str:
    """A valid sequence id from a file or folder name (other characters become ``_``)."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_")
    return cleaned or "sequence"


class FootageSequence(Sequence):
    """Base of the file-backed sequences: label loading and truth.

    Subclasses set ``self._where`` (names the footage in messages) and implement
    `frames`. ``label_path`` empty means no labels.
    """

    label_path: str
    label_format: str
    _where: str

    def load_labels(self) -> pd.DataFrame | None:
        """The labels table (`datasets.labels.LABEL_COLUMNS`), or None without labels."""
        if not self.label_path:
            return None
        return read_labels(self.label_path, self.label_format)

    def truth(self) -> pd.DataFrame:
        labels = self.load_labels()
        if labels is None:
            return empty_truth()
        where = f"{self._where} with labels {self.label_path!r}"
        return labels_to_truth(
            labels, sequence=self.id, camera=self.camera, n_frames=self.n_frames, where=where
        )


class VideoFileSequence(FootageSequence):
    """A sequence decoded lazily from a video file (any format FFmpeg reads).

    Parameters
    ----------
    id : str
        Sequence id.
    path : str
        The video file.
    camera : Camera
        Size and frame rate of the video (see `datasets.decoding.probe_video`).
    n_frames : int or None
        Frame count reported by the container.
    meta : mapping of str to str
        Descriptive fields.
    label_path, label_format : str
        Label file and its form (`datasets.labels.read_labels`); ``""`` for none.
    max_bad_frames : int
        Consecutive unreadable frames that end the video.
    """

    def __init__(
        self,
        id: str,
        path: str,
        camera: Camera,
        n_frames: int | None,
        meta: Mapping[str, str],
        label_path: str = "",
        label_format: str = "auto",
        max_bad_frames: int = 5,
    ) -> None:
        self.id = validate_sequence_id(id)
        self.path = str(path)
        self.camera = camera
        self.n_frames = n_frames
        self.meta = {str(k): str(v) for k, v in meta.items()}
        self.label_path = str(label_path)
        self.label_format = label_format
        self.max_bad_frames = max_bad_frames
        self._where = f"video {self.path!r}"

    def frames(self) -> Iterator[Frame]:
        for index, image in read_video(
            self.path,
            size=self.camera.size,
            n_frames=self.n_frames,
            max_bad_frames=self.max_bad_frames,
        ):
            yield Frame(index=index, t=index / self.camera.fps, image=image)


class ImageFilesSequence(FootageSequence):
    """A sequence read lazily from numbered image files.

    Parameters
    ----------
    id : str
        Sequence id.
    files : tuple of (int, str)
        Frame index and image file, by increasing index.
    camera : Camera
        Size and frame rate.
    n_frames : int
        Number of frames (largest index + 1): gaps below it are missing frames.
    meta : mapping of str to str
        Descriptive fields.
    label_path, label_format : str
        Label file and its form; ``""`` for none.
    times : tuple of float, optional
        Time of each file in seconds (same order as ``files``); by default
        ``index / fps``.
    where : str, optional
        Names the footage in messages.
    """

    def __init__(
        self,
        id: str,
        files: tuple[tuple[int, str], ...],
        camera: Camera,
        n_frames: int,
        meta: Mapping[str, str],
        label_path: str = "",
        label_format: str = "auto",
        times: tuple[float, ...] | None = None,
        where: str | None = None,
    ) -> None:
        self.id = validate_sequence_id(id)
        self.files = tuple((int(i), str(p)) for i, p in files)
        self.camera = camera
        self.n_frames = n_frames
        self.meta = {str(k): str(v) for k, v in meta.items()}
        self.label_path = str(label_path)
        self.label_format = label_format
        if times is not None and len(times) != len(self.files):
            raise ValueError(f"sequence {id!r}: {len(times)} times for {len(self.files)} files")
        self.times = tuple(float(t) for t in times) if times is not None else None
        self._where = where or f"image sequence {self.id!r}"

    def frames(self) -> Iterator[Frame]:
        t_of = dict(zip((i for i, _ in self.files), self.times)) if self.times is not None else None
        files = ((i, Path(p)) for i, p in self.files)
        for index, image in read_images(
            files, size=self.camera.size, n_frames=self.n_frames, where=self._where
        ):
            t = t_of[index] if t_of is not None else index / self.camera.fps
            yield Frame(index=index, t=t, image=image)


@dataclass(frozen=True)
class VideoParams:
    """Parameters of the `video` dataset.

    Attributes
    ----------
    path : str
        A video file, or a folder of image files (one frame each; see
        `datasets.decoding.list_image_files` for the numbering). Required. Relative
        paths are relative to the working directory.
    labels : str
        Optional label file (`datasets.labels`); ``""`` for none.
    labels_format : {"auto", "csv", "mot", "halmstad"}
        Form of the label file; ``"auto"`` (default) takes a first line starting
        with ``frame`` as the simple CSV form, anything else as MOTChallenge;
        ``"halmstad"`` is the Halmstad dataset's CSV (`datasets.labels`).
    sequence_id : str
        Id of the sequence; ``""`` (default) derives it from the file or folder name.
    fps : float
        Frame rate; 0 (default) takes it from the video container. An image folder
        has none, so it needs this set.
    hfov_deg : float
        Horizontal field of view in degrees for the nominal camera (default 60, a
        typical wide camera; it only matters to detectors that use the focal length).
    start_number : int
        Number of the first frame's file in a numbered image folder; -1 (default)
        takes the smallest number found.
    max_bad_frames : int
        Consecutive unreadable video frames that end the video (default 5: one or
        two damaged frames are skipped, a truncated file ends).
    """

    path: str = ""
    labels: str = ""
    labels_format: Literal["auto", "csv", "mot", "halmstad"] = param(
        "auto", choices=("auto", "csv", "mot", "halmstad")
    )
    sequence_id: str = ""
    fps: float = param(0.0, ge=0)
    hfov_deg: float = param(60.0, gt=0, lt=180)
    start_number: int = param(-1, integer=True, ge=-1)
    max_bad_frames: int = param(5, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)
        # The id's own rule (`validate_sequence_id`) says what it may hold.
        if self.sequence_id:
            validate_sequence_id(self.sequence_id)


def open_footage(
    path: str | Path,
    *,
    sequence_id: str,
    meta: Mapping[str, str],
    labels: str = "",
    labels_format: str = "auto",
    fps: float = 0.0,
    hfov_deg: float = 60.0,
    start_number: int = -1,
    max_bad_frames: int = 5,
) -> FootageSequence:
    """A sequence over a video file or an image folder (reads only headers / one image).

    Raises
    ------
    ValueError
        The path or the label file does not exist, the video cannot be opened, an
        image folder has no readable first image, or no frame rate is known.
    """
    path = Path(path)
    if labels and not Path(labels).is_file():
        raise ValueError(f"label file {labels!r} does not exist")
    if path.is_dir():
        files, n_frames = list_image_files(path, None if start_number < 0 else start_number)
        if fps <= 0:
            raise ValueError(
                f"image folder {str(path)!r}: set the frame rate (parameter 'fps'); image files "
                "do not carry one"
            )
        first = next((img for _, p in files if (img := read_image(p)) is not None), None)
        if first is None:
            raise ValueError(f"image folder {str(path)!r}: no image file can be read")
        height, width = first.shape[:2]
        camera = Camera.from_fov(width, height, hfov_deg, fps)
        return ImageFilesSequence(
            sequence_id,
            tuple((i, str(p)) for i, p in files),
            camera,
            n_frames,
            meta,
            label_path=labels,
            label_format=labels_format,
            where=f"image folder {str(path)!r}",
        )
    info = probe_video(path)
    rate = fps if fps > 0 else info.fps
    if rate <= 0:
        raise ValueError(f"video {str(path)!r} reports no frame rate: set the parameter 'fps'")
    camera = Camera.from_fov(info.width, info.height, hfov_deg, rate)
    return VideoFileSequence(
        sequence_id,
        str(path),
        camera,
        info.n_frames,
        meta,
        label_path=labels,
        label_format=labels_format,
        max_bad_frames=max_bad_frames,
    )


@register("video")
class VideoDataset:
    """One video file or image folder, with optional labels (module docstring)."""

    Params = VideoParams
    group_columns = ("clip",)

    # No ``seed``: recorded footage is the same whatever the seed, and saying so
    # lets `tune` refuse validation and test splits that would share clips.
    def __init__(self, params: VideoParams | None = None) -> None:
        self.params = params if params is not None else VideoParams()
        if not self.params.path:
            raise ValueError(
                "dataset 'video': parameter 'path' is required (a video file or a folder of "
                "image files)"
            )

    def sequences(self) -> list[Sequence]:
        p = self.params
        path = Path(p.path)
        sequence_id = p.sequence_id or sequence_id_from_name(
            path.name if path.is_dir() else path.stem
        )
        seq = open_footage(
            path,
            sequence_id=sequence_id,
            meta={"source": "video", "clip": sequence_id},
            labels=p.labels,
            labels_format=p.labels_format,
            fps=p.fps,
            hfov_deg=p.hfov_deg,
            start_number=p.start_number,
            max_bad_frames=p.max_bad_frames,
        )
        return [seq]
