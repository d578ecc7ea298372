"""The frame types every detector consumes: `Camera`, `Ownship`, `Frame`, `Sequence`.

Conventions (shared with the whole project):

- Images are ``H x W x 3`` ``uint8`` arrays in OpenCV's BGR order and read-only.
- Pixel coordinates: ``x`` is the column, ``y`` the row, origin at the top-left
  corner of the top-left pixel (so the centre of pixel ``(0, 0)`` is ``(0.5, 0.5)``).
- World frame: right-handed, ``z`` up, metres. Camera frame: ``x`` right, ``y`` down,
  ``z`` forward.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from plumbing.params import ParamError, param, validate

if TYPE_CHECKING:
    import pandas as pd


def _vector3(where: str, field: str, value: object) -> tuple[float, float, float]:
    """``value`` as a tuple of 3 floats (a record's normalised form), or ParamError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(0, np.nan)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParamError(f"{where}.{field}: must be 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class Camera:
    """Pinhole camera intrinsics and frame rate.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels (same origin as all pixel coordinates: the
        top-left corner of the image).
    fps : float
        Frames per second of the sequence.

    Examples
    --------
    >>> cam = Camera.from_fov(640, 480, hfov_deg=50.0, fps=15.0)
    >>> round(cam.fx, 1), cam.cx, cam.cy
    (686.2, 320.0, 240.0)
    """

    width: int = param(integer=True, gt=0)
    height: int = param(integer=True, gt=0)
    fx: float = param(gt=0, finite=True)
    fy: float = param(gt=0, finite=True)
    cx: float = param(finite=True)
    cy: float = param(finite=True)
    fps: float = param(gt=0, finite=True)

    def __post_init__(self) -> None:
        validate(self)

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, fps: float) -> Camera:
        """Square-pixel camera with the given horizontal field of view (degrees)."""
        if isinstance(hfov_deg, bool) or not (
            isinstance(hfov_deg, int | float) and 0.0 < hfov_deg < 180.0
        ):
            raise ParamError(f"Camera.hfov_deg: must be in (0, 180) degrees, got {hfov_deg!r}")
        f = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, f, f, width / 2.0, height / 2.0, float(fps))

    @property
    def K(self) -> np.ndarray:
        """The 3x3 intrinsic matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels, OpenCV's order."""
        return (self.width, self.height)

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(height, width, 3)``: the shape of this camera's images."""
        return (self.height, self.width, 3)


@dataclass(frozen=True)
class Ownship:
    """Navigation state of the camera-carrying aircraft at one instant.

    Parameters
    ----------
    t : float
        Time in seconds since the start of the sequence.
    position : (3,) tuple of float
        Position in the world frame (m; ``z`` up, height above the surface datum).
    velocity : (3,) tuple of float
        Velocity in the world frame (m/s).
    attitude : (3,) tuple of float
        ``(roll, pitch, yaw)`` in radians, aerospace Z-Y-X order. ``yaw`` is the
        heading measured counter-clockwise about world ``+z`` from world ``+x``;
        ``pitch`` is positive nose up; ``roll`` positive right wing down.
    angular_rate : (3,) tuple of float or None
        Rate-gyro reading, body axes (x forward, y left, z up), rad/s: the mean
        rate over the last frame interval, with the gyro's noise and bias
        (`datasets.sim.jitter`). None where no gyro was logged (real footage).
    """

    t: float = param(finite=True)
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    attitude: tuple[float, float, float]
    angular_rate: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        validate(self)
        # The vectors are normalised to tuples of floats (any 3-sequence is taken).
        for name in ("position", "velocity", "attitude"):
            object.__setattr__(self, name, _vector3("Ownship", name, getattr(self, name)))
        if self.angular_rate is not None:
            object.__setattr__(
                self, "angular_rate", _vector3("Ownship", "angular_rate", self.angular_rate)
            )


@dataclass(frozen=True)
class Frame:
    """One camera image with its time and, where known, the ownship state.

    Parameters
    ----------
    index : int
        Frame number within its sequence, from 0.
    t : float
        Time in seconds since the start of the sequence.
    image : (H, W, 3) ndarray of uint8
        BGR image. Stored as a read-only view: detectors must not write to it.
    ownship : Ownship or None
        Navigation data, where the dataset has it.
    """

    index: int = param(integer=True, ge=0)
    t: float = param(finite=True)
    image: np.ndarray
    ownship: Ownship | None = None

    def __post_init__(self) -> None:
        validate(self)
        # The image is data, not a parameter: its message names the frame.
        image = self.image
        if not isinstance(image, np.ndarray):
            raise ValueError(f"Frame {self.index}: field 'image' must be a numpy array")
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(
                f"Frame {self.index}: field 'image' must be an H x W x 3 uint8 BGR array, "
                f"got dtype {image.dtype} and shape {image.shape}"
            )
        if image.flags.writeable:
            image = image.view()
            image.flags.writeable = False
            object.__setattr__(self, "image", image)
        object.__setattr__(self, "index", int(self.index))


class DataWarning(UserWarning):
    """A recoverable problem in the data (an unreadable frame, a label row for a
    frame the video does not have, ...).

    Datasets issue it with `warnings.warn` and go on with a documented behaviour
    (for example: skip the frame); the runner records every `DataWarning` of a job
    in the run manifest, so nothing is lost silently.
    """


class Sequence(abc.ABC):
    """A streamed camera sequence with its ground truth.

    Subclasses set the attributes and implement `frames` and `truth`. A sequence
    object must be cheap to create and picklable: the runner sends it to worker
    processes, which call `frames` there.

    Attributes
    ----------
    id : str
        Unique within its dataset; used in file names, so it must match
        ``[A-Za-z0-9._-]+``.
    meta : dict of str to str
        Flat descriptive fields (``environment``, ``scenario``, ``clip``, ...), used to
        group results.
    camera : Camera
        Intrinsics and frame rate of every frame.
    n_frames : int or None
        Number of frames, where known before decoding (for progress bars).
    """

    id: str
    meta: Mapping[str, str]
    camera: Camera
    n_frames: int | None = None

    @abc.abstractmethod
    def frames(self) -> Iterator[Frame]:
        """Yield the frames in order, one at a time (never all in memory)."""

    @abc.abstractmethod
    def truth(self) -> pd.DataFrame:
        """The ground-truth table of this sequence (see `datasets.truth`)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(id={self.id!r}, meta={dict(self.meta)!r})"


#: Largest frame index a reader accepts: 10**7 frames is 93 hours at 30 fps. A
#: larger number in a label file, AOT ground truth or image name is a typo or a
#: corrupted file, and taken at face value it would size arrays and ranges by it.
MAX_FRAME = 10_000_000


def validate_sequence_id(sequence_id: str) -> str:
    """Check that a sequence id is safe as a file name component."""
    import re

    # A leading '.' or '-' would allow '.' and '..' (paths outside the output
    # folder) and names a shell reads as options.
    if not isinstance(sequence_id, str) or not re.fullmatch(
        r"[A-Za-z0-9_][A-Za-z0-9._-]*", sequence_id
    ):
        raise ValueError(
            f"sequence id {sequence_id!r} must be a non-empty string of letters, digits, "
            "'.', '_' or '-', not starting with '.' or '-' (it names result files)"
        )
    return sequence_id
