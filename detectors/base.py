"""The detector plugin API: `Detection` and the `Detector` protocol.

A detector is a class with a frozen ``Params`` dataclass (every field defaulted)
that follows scikit-learn's estimator contract: the constructor only stores its
arguments, `reset` creates all per-sequence state, `process` consumes one frame at
a time::

    @register("frame-diff")
    class FrameDifferenceDetector:
        Params = FrameDifferenceParams
        def __init__(self, params: FrameDifferenceParams | None = None, *, seed: int = 0):
            self.params = params if params is not None else self.Params()
            self.seed = seed
        def reset(self, camera: Camera) -> None: ...
        def process(self, frame: Frame) -> list[Detection]: ...

A detector never sees ground truth. `detectors.testing.check_detector` checks the
contract.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from datasets.model import Camera, Frame
from plumbing.params import check_params_class


@dataclass(frozen=True)
class Detection:
    """One detected object in one frame.

    Parameters
    ----------
    x0, y0, x1, y1 : float
        Box in pixels (``x`` column, ``y`` row, origin at the image's top-left
        corner), with ``x1 > x0`` and ``y1 > y0``.
    score : float
        Confidence; larger is more confident. Threshold sweeps and
        precision-recall curves rank detections by it.
    track : int or None
        Track id, stable over frames for detectors that track.

    Raises
    ------
    ValueError
        For a non-finite coordinate or score, or an empty or inverted box; the
        message names the field.

    Examples
    --------
    >>> Detection(10, 20, 30, 40, score=0.9).width
    20.0
    >>> Detection(10, 20, 5, 40, score=0.9)
    Traceback (most recent call last):
    ...
    ValueError: Detection: field 'x1' (5.0) must be greater than 'x0' (10.0)
    """

    x0: float
    y0: float
    x1: float
    y1: float
    score: float = 1.0
    track: int | None = None

    def __post_init__(self) -> None:
        for name in ("x0", "y0", "x1", "y1", "score"):
            value = getattr(self, name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(
                    f"Detection: field '{name}' must be a number, got {value!r}"
                ) from None
            if not math.isfinite(number):
                raise ValueError(f"Detection: field '{name}' must be finite, got {value!r}")
            object.__setattr__(self, name, number)
        if self.x1 <= self.x0:
            raise ValueError(
                f"Detection: field 'x1' ({self.x1}) must be greater than 'x0' ({self.x0})"
            )
        if self.y1 <= self.y0:
            raise ValueError(
                f"Detection: field 'y1' ({self.y1}) must be greater than 'y0' ({self.y0})"
            )
        if self.track is not None:
            if isinstance(self.track, bool) or not isinstance(self.track, int | np.integer):
                raise ValueError(
                    f"Detection: field 'track' must be an int or None, got {self.track!r}"
                )
            object.__setattr__(self, "track", int(self.track))

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)


@runtime_checkable
class Detector(Protocol):
    """What the runner needs of a detector.

    Attributes
    ----------
    Params : type
        Frozen dataclass of parameters, every field defaulted.
    params : Params
        The instance's parameters, stored unchanged by the constructor.
    seed : int
        Seed of the detector's own `numpy.random.Generator` (created in `reset`).
        A detector without randomness may leave it out, and its constructor take
        no ``seed`` (`plumbing.plugins.construct` calls ``cls(params)`` then).
    """

    Params: type
    params: Any
    seed: int

    def reset(self, camera: Camera) -> None:
        """Start a new sequence seen by ``camera``: drop all state, reseed."""
        ...

    def process(self, frame: Frame) -> list[Detection]:
        """Detections in ``frame`` (which the detector must not modify)."""
        ...


def validate_detector_class(cls: type, where: str) -> None:
    """Raise `TypeError` if ``cls`` does not have the shape of a detector plugin."""
    if not isinstance(cls, type):
        raise TypeError(f"{where}: must be a class, got {cls!r}")
    check_params_class(getattr(cls, "Params", None), where)
    for method in ("reset", "process"):
        if not callable(getattr(cls, method, None)):
            raise TypeError(f"{where}: has no {method}() method")


def detections_problem(detections: Any, width: int, height: int) -> str:
    """What is wrong with what a detector's ``process()`` returned on a ``width``
    x ``height`` frame, or ``""`` if nothing: one check for the runner
    (`experiments.jobs`) and the conformance suite (`detectors.testing`).

    ``process()`` must return a list of `Detection` whose fields are finite
    numbers, whose boxes are non-empty and inside the image, and whose track ids
    are integers or None. The fields are read back, not trusted from the
    constructor: a plugin can set them after construction or subclass `Detection`.

    >>> detections_problem([Detection(0, 0, 4, 4)], 8, 8)
    ''
    >>> detections_problem((), 8, 8)
    'must return a list of Detection, got tuple'
    >>> detections_problem([Detection(0, 0, 9, 4)], 8, 8).endswith("lies outside the 8x8 image")
    True
    """
    if not isinstance(detections, list):
        return f"must return a list of Detection, got {type(detections).__name__}"
    for d in detections:
        if not isinstance(d, Detection):
            return f"expected Detection objects, got {type(d).__name__} {d!r}"
        box = (d.x0, d.y0, d.x1, d.y1, d.score)
        if not all(isinstance(v, int | float | np.number) and np.isfinite(v) for v in box):
            return f"box {d} has a field that is not a finite number"
        if not (d.x1 > d.x0 and d.y1 > d.y0):
            return f"box {d} is empty or inverted (needs x1 > x0 and y1 > y0)"
        if d.x0 < 0 or d.y0 < 0 or d.x1 > width or d.y1 > height:
            return f"box {d} lies outside the {width}x{height} image"
        if d.track is not None and not isinstance(d.track, int | np.integer):
            return f"box {d} has a track id that is not an integer"
    return ""
