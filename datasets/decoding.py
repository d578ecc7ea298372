"""Frame decoding for real footage: video files and image files, one frame at a time.

Everything here streams: `read_video` holds one decoded frame at a time (a
10-minute 1080p video is never in memory) and `read_images` reads each file when
its frame is asked for.

Problems are handled in two classes (see `datasets.model.DataWarning`):

- unrecoverable, raised as `ValueError` naming the file: a missing file, a file
  OpenCV cannot open as a video (unknown format; an MP4 whose ``moov`` index is
  missing, which is what truncating an ordinary MP4 produces), no readable image
  at all;
- recoverable, issued as `DataWarning` with a defined behaviour: an unreadable
  frame in the middle of a stream is skipped (its index is not reused, so the
  later frames keep their numbers and their labels), and a video whose decoding
  stops before the frame count its container reports is ended there, with one
  warning naming the first lost frame.

Behaviour of OpenCV 5.1's FFmpeg backend that this module relies on (measured on
the bundled Halmstad clips and on damaged copies, see ``tests/datasets``):

- ``CAP_PROP_FRAME_COUNT`` equals the number of decoded frames for the MP4 clips
  (327, 319, 312 at 30 fps), and ``CAP_PROP_FPS`` is 30.0;
- an MP4 truncated anywhere before the end of its ``moov`` atom (at the end of the
  file for these clips) does not open at all (``isOpened()`` is false,
  FFmpeg logs "moov atom not found");
- in an MJPG AVI a corrupt frame makes one ``read()`` return false and the next
  ``read()`` returns the following frame; a truncated AVI opens, reports the
  original count and stops decoding where the data ends;
- ``CAP_PROP_POS_FRAMES`` counts successful reads, not stream positions, so frame
  indices are counted here, one per ``read()`` call.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from datasets.model import MAX_FRAME, DataWarning

#: Image file extensions read as frames (all decoded by ``cv2.imread``).
IMAGE_EXTENSIONS: tuple[str, ...] = (
    ".png",
    ".jpg",
    ".jpeg",
    ".bmp",
    ".tif",
    ".tiff",
    ".webp",
    ".pgm",
    ".ppm",
)


@dataclass(frozen=True)
class VideoInfo:
    """What a video container says about its stream.

    Attributes
    ----------
    width, height : int
        Frame size in pixels.
    fps : float
        Frames per second (0.0 where the container does not say).
    n_frames : int or None
        Frame count reported by the container; None where it reports none. It can
        be larger than the number of frames that decode (a damaged file).
    """

    width: int
    height: int
    fps: float
    n_frames: int | None


def _open(path: Path) -> cv2.VideoCapture:
    if not path.is_file():
        raise ValueError(f"video file {str(path)!r} does not exist")
    # The FFmpeg backend explicitly: the default probe order would also try the
    # image-sequence backend, which reads names with '%' as printf patterns.
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not cap.isOpened():
        cap.release()
        raise ValueError(
            f"video file {str(path)!r} cannot be opened: not a video OpenCV/FFmpeg can read, "
            "or damaged (an MP4 truncated before its index ('moov' atom) cannot be opened)"
        )
    return cap


def probe_video(path: str | Path) -> VideoInfo:
    """Open a video and read its size, frame rate and reported frame count.

    Raises
    ------
    ValueError
        The file is missing or cannot be opened as a video.
    """
    path = Path(path)
    cap = _open(path)
    try:
        width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    finally:
        cap.release()
    if width <= 0 or height <= 0:
        raise ValueError(f"video file {str(path)!r} reports no frame size ({width}x{height})")
    return VideoInfo(
        width=width,
        height=height,
        fps=fps if np.isfinite(fps) and fps > 0 else 0.0,
        n_frames=count if count > 0 else None,
    )


def as_bgr(image: np.ndarray) -> np.ndarray:
    """Return an ``H x W x 3`` uint8 BGR version of a decoded image."""
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


def _ranges(indices: list[int]) -> str:
    """``[3, 4, 5, 9]`` -> ``"3-5, 9"`` for warning texts."""
    parts: list[str] = []
    start = prev = None
    for i in indices:
        if start is None:
            start = prev = i
        elif i == prev + 1:
            prev = i
        else:
            parts.append(f"{start}" if start == prev else f"{start}-{prev}")
            start = prev = i
    if start is not None:
        parts.append(f"{start}" if start == prev else f"{start}-{prev}")
    return ", ".join(parts)


def _span(start: int, stop: int) -> str:
    """``(3, 6)`` -> ``"3-5"``: the frames ``start <= i < stop``, in constant memory."""
    return f"{start}" if stop - start == 1 else f"{start}-{stop - 1}"


def read_video(
    path: str | Path,
    *,
    size: tuple[int, int],
    n_frames: int | None,
    max_bad_frames: int = 5,
) -> Iterator[tuple[int, np.ndarray]]:
    """Decode a video one frame at a time.

    Parameters
    ----------
    path : str or Path
        The video file.
    size : (int, int)
        Expected ``(width, height)``; a frame of another size counts as unreadable.
    n_frames : int or None
        Frame count the container reported (`probe_video`); decoding failures
        before it are damaged frames, a failure at or after it is the normal end.
    max_bad_frames : int
        This many consecutive unreadable frames end the video (with a
        `DataWarning`): decoding does not resynchronise after that.

    Yields
    ------
    (index, image) : (int, (H, W, 3) ndarray of uint8)
        Frame index from 0 (one per decode attempt, so an unreadable frame leaves
        a gap) and the BGR image.

    Warns
    -----
    DataWarning
        For each run of unreadable frames that is skipped, and once when decoding
        stops before ``n_frames``.
    """
    path = Path(path)
    cap = _open(path)
    bad: list[int] = []
    index = 0
    try:
        while True:
            ok, image = cap.read()
            if ok and image is not None:
                image = as_bgr(image)
                if image.shape[1::-1] != tuple(size):
                    ok = False
            if ok:
                if bad:
                    warnings.warn(
                        f"video {str(path)!r}: frames {_ranges(bad)} could not be decoded and "
                        "are skipped",
                        DataWarning,
                        stacklevel=2,
                    )
                    bad = []
                yield index, image
            else:
                if n_frames is None or index >= n_frames:
                    break
                bad.append(index)
                if len(bad) >= max_bad_frames or index + 1 >= n_frames:
                    first = bad[0]
                    warnings.warn(
                        f"video {str(path)!r}: decoding stopped at frame {first}; the container "
                        f"reports {n_frames} frames, so frames {first}-{n_frames - 1} "
                        f"({n_frames - first} frames) are missing (truncated or damaged file)",
                        DataWarning,
                        stacklevel=2,
                    )
                    break
            index += 1
    finally:
        cap.release()


def natural_key(name: str) -> tuple:
    """Sort key that orders ``img2`` before ``img10``."""
    return tuple(int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name))


def list_image_files(
    folder: str | Path, start_number: int | None = None
) -> tuple[list[tuple[int, Path]], int]:
    """The image files of a folder with their frame indices.

    If every file name (without extension) ends in a number, the frame index is
    that number minus ``start_number`` (default: the smallest number found), so a
    file missing from the numbering leaves a gap at its index. Otherwise the files
    are numbered 0, 1, ... in natural name order.

    Returns
    -------
    files : list of (int, Path)
        Sorted by index.
    n_frames : int
        Largest index + 1: the number of frames the folder should hold.

    Raises
    ------
    ValueError
        The folder is missing, holds no image files, two files have the same
        number, or a number is below ``start_number``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"image folder {str(folder)!r} does not exist")
    paths = sorted(
        (p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTENSIONS),
        key=lambda p: natural_key(p.name),
    )
    if not paths:
        raise ValueError(
            f"image folder {str(folder)!r} holds no image files ({', '.join(IMAGE_EXTENSIONS)})"
        )
    numbers = [re.search(r"(\d+)$", p.stem) for p in paths]
    if all(m is not None for m in numbers):
        values = [int(m.group(1)) for m in numbers]  # type: ignore[union-attr]
        base = min(values) if start_number is None else start_number
        seen: dict[int, Path] = {}
        for value, p in zip(values, paths):
            if value < base:
                raise ValueError(
                    f"image folder {str(folder)!r}: file {p.name!r} has number {value}, below "
                    f"start_number {base}"
                )
            if value - base > MAX_FRAME:
                raise ValueError(
                    f"image folder {str(folder)!r}: file {p.name!r} has number {value}, "
                    f"{value - base} frames after the first ({base}); at most {MAX_FRAME} "
                    "are accepted (rename the files, or set start_number)"
                )
            if value in seen:
                raise ValueError(
                    f"image folder {str(folder)!r}: files {seen[value].name!r} and {p.name!r} "
                    f"both have frame number {value}"
                )
            seen[value] = p
        files = sorted((v - base, p) for v, p in seen.items())
    else:
        files = list(enumerate(paths))
    return files, files[-1][0] + 1


def read_image(path: str | Path) -> np.ndarray | None:
    """Read one image file as ``H x W x 3`` uint8 BGR; None if it cannot be decoded."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None or image.size == 0:
        return None
    return as_bgr(image)


def read_images(
    files: Iterable[tuple[int, Path]],
    *,
    size: tuple[int, int],
    n_frames: int,
    where: str,
    first_index: int = 0,
) -> Iterator[tuple[int, np.ndarray]]:
    """Read numbered image files one at a time.

    Parameters
    ----------
    files : iterable of (int, Path)
        Frame index and file, in increasing index order.
    size : (int, int)
        Expected ``(width, height)``.
    n_frames : int
        Number of frames the sequence should have: indices from ``first_index`` to
        ``first_index + n_frames - 1`` missing from ``files`` are reported as
        missing frames.
    where : str
        Names the folder or dataset in warnings.
    first_index : int
        Index of the first frame (default 0).

    Yields
    ------
    (index, image)

    Warns
    -----
    DataWarning
        For each gap in the numbering (missing files) and for each file that
        cannot be decoded or has another size; those frames are skipped.
    """
    expected = first_index
    end = first_index + n_frames
    for index, path in files:
        if index > expected:
            warnings.warn(
                f"{where}: no image file for frames {_span(expected, index)}; "
                "those frames are skipped",
                DataWarning,
                stacklevel=2,
            )
        expected = index + 1
        image = read_image(path)
        if image is None:
            problem = "cannot be decoded" if path.is_file() else "is missing"
            warnings.warn(
                f"{where}: image file {str(path)!r} (frame {index}) {problem}; the frame "
                "is skipped",
                DataWarning,
                stacklevel=2,
            )
            continue
        if image.shape[1::-1] != tuple(size):
            warnings.warn(
                f"{where}: image file {str(path)!r} (frame {index}) is "
                f"{image.shape[1]}x{image.shape[0]}, the sequence is {size[0]}x{size[1]}; the "
                "frame is skipped",
                DataWarning,
                stacklevel=2,
            )
            continue
        yield index, image
    if expected < end:
        warnings.warn(
            f"{where}: no image file for frames {_span(expected, end)}; those frames are skipped",
            DataWarning,
            stacklevel=2,
        )
