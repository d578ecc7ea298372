"""Intermediate products of a detector, for debugging overlays and the report.

A small protocol any detector may implement next to ``process``::

    class MyDetector:
        def process(self, frame: Frame) -> list[Detection]: ...
        def explain(self, frame: Frame) -> Explanation: ...

``explain(frame)`` does exactly what ``process(frame)`` does — the same state
update, the same detections — and also returns the intermediate products it
computed on the way. A sequence may be processed with any mix of ``process`` and
``explain`` calls and give the same detections. ``process`` pays nothing for the
products: whatever is only needed to show them (copies, upsampling, packing) is
done in ``explain`` alone. `check_explain` tests the contract; `draw_overlay`
draws an `Explanation` in the style of Figure 3 of Vera-Yanez et al. (2024): the
original frame with the FOE as a red dot and the detections as red frames, each
image product (the CMO image, ...) and the motion vectors; `overlay_frames`
yields those panels for every frame of a sequence (e.g. to write a video).

Every product is optional, so a detector fills the ones it has:

- ``images``: named single-channel or BGR images of the frame's size
  (``"cmo"``: the close-minus-open response, ...);
- ``flow``: the dense flow, ``(H, W, 2)`` float32 px/frame at full resolution;
- ``foe``: the focus of expansion ``(x, y)`` in pixels, or ``foe_direction``, the
  unit image direction of the flow when the FOE lies at infinity;
- ``field_vectors``: all motion vectors considered, ``(M, 4)`` of ``x, y, dx, dy``;
- ``vectors`` and ``labels``: the kept (candidate) vectors, ``(N, 4)``, and their
  cluster label, ``(N,)`` int (-1 = noise);
- ``info``: named numbers or short strings (why no FOE was found, counts, ...).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

from datasets.model import Frame, Sequence
from detectors.base import Detection
from plumbing.pixels import project_to_opencv

Box = tuple[float, float, float, float]

RED = (0, 0, 255)
GREEN = (0, 200, 0)
YELLOW = (0, 220, 255)
CYAN = (220, 200, 0)


@dataclass(frozen=True)
class Explanation:
    """What a detector found in one frame and how (the module docstring).

    Attributes
    ----------
    detections : tuple of Detection
        Exactly what ``process`` returns for the frame.
    images : mapping of str to ndarray
        Named ``(H, W)`` or ``(H, W, 3)`` uint8 images.
    flow : (H, W, 2) ndarray of float32 or None
        Dense flow, px/frame.
    foe : (float, float) or None
        Focus of expansion in pixels (may lie outside the image).
    foe_direction : (float, float) or None
        Unit direction of the image flow when the FOE lies at infinity.
    vectors : (N, 4) ndarray or None
        Kept vectors ``x, y, dx, dy``.
    labels : (N,) ndarray of int or None
        Cluster label of each kept vector, -1 for noise.
    field_vectors : (M, 4) ndarray or None
        All vectors the detector looked at.
    info : mapping of str to number or str
        Named scalars.

    Raises
    ------
    ValueError
        For a product of the wrong shape, naming the field.
    """

    detections: tuple[Detection, ...]
    images: Mapping[str, np.ndarray] = field(default_factory=dict)
    flow: np.ndarray | None = None
    foe: tuple[float, float] | None = None
    foe_direction: tuple[float, float] | None = None
    vectors: np.ndarray | None = None
    labels: np.ndarray | None = None
    field_vectors: np.ndarray | None = None
    info: Mapping[str, float | int | str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        detections = tuple(self.detections)
        for det in detections:
            if not isinstance(det, Detection):
                raise ValueError(f"Explanation: field 'detections' holds {det!r}, not a Detection")
        object.__setattr__(self, "detections", detections)
        for name, image in self.images.items():
            if not (isinstance(image, np.ndarray) and image.dtype == np.uint8) or not (
                image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)
            ):
                raise ValueError(
                    f"Explanation: image {name!r} must be an (H, W) or (H, W, 3) uint8 array"
                )
        if self.flow is not None and (self.flow.ndim != 3 or self.flow.shape[2] != 2):
            raise ValueError(
                f"Explanation: field 'flow' must have shape (H, W, 2), got {self.flow.shape}"
            )
        for name in ("vectors", "field_vectors"):
            value = getattr(self, name)
            if value is not None and (value.ndim != 2 or value.shape[1] != 4):
                raise ValueError(
                    f"Explanation: field '{name}' must have shape (N, 4) (x, y, dx, dy), "
                    f"got {value.shape}"
                )
        if self.labels is not None and (
            self.vectors is None or self.labels.shape != (len(self.vectors),)
        ):
            raise ValueError(
                "Explanation: field 'labels' must have shape (N,), one per row of 'vectors'"
            )


@runtime_checkable
class Explainable(Protocol):
    """A detector that can return its intermediate products (the module docstring)."""

    def explain(self, frame: Frame) -> Explanation:
        """Process ``frame`` exactly as ``process`` does and return its products."""
        ...


def check_explain(cls: type, sequence: Sequence, *, seed: int = 0) -> None:
    """Check that ``explain`` is ``process`` plus products, on ``sequence``.

    Three fresh instances of ``cls`` run over the sequence: one with ``process``
    only, one with ``explain`` only, one alternating; all must give the same
    detections on every frame.

    Raises
    ------
    AssertionError
        Naming the first frame where they differ.
    """
    runs = []
    for mode in ("process", "explain", "alternate"):
        detector = cls(seed=seed)
        if not isinstance(detector, Explainable):
            raise AssertionError(f"{cls.__qualname__} has no explain() method")
        detector.reset(sequence.camera)
        out = []
        for frame in sequence.frames():
            use_explain = mode == "explain" or (mode == "alternate" and frame.index % 2 == 1)
            if use_explain:
                explanation = detector.explain(frame)
                assert isinstance(explanation, Explanation), (
                    f"{cls.__qualname__}.explain() returned {type(explanation).__name__}, "
                    "not an Explanation"
                )
                out.append(list(explanation.detections))
            else:
                out.append(detector.process(frame))
        runs.append(out)
    for mode, run in zip(("explain", "alternate"), runs[1:]):
        for index, (expected, got) in enumerate(zip(runs[0], run)):
            assert expected == got, (
                f"{cls.__qualname__}: {mode} mode differs from process() at frame {index}: "
                f"{got} != {expected}"
            )


def overlay_frames(
    detector: Explainable, sequence: Sequence, **draw_kw: object
) -> Iterator[np.ndarray]:
    """The `draw_overlay` panels of every frame of ``sequence``, one at a time.

    Resets ``detector`` for the sequence and calls its ``explain`` on each frame
    (so its detections are those of a ``process`` run); the truth boxes of the
    sequence are drawn. Frames are rendered or decoded one by one, never all in
    memory. ``draw_kw`` goes to `draw_overlay` (``arrow_scale``, ...).

    Yields
    ------
    (H, n * W, 3) ndarray of uint8
        One overlay per frame, of one size for the whole sequence when the
        detector always fills the same products.
    """
    if not isinstance(detector, Explainable):
        raise TypeError(f"{type(detector).__name__} has no explain() method")
    truth = sequence.truth()
    boxes = {
        int(k): group[["x0", "y0", "x1", "y1"]].to_numpy() for k, group in truth.groupby("frame")
    }
    empty = np.zeros((0, 4))
    detector.reset(sequence.camera)
    for frame in sequence.frames():
        explanation = detector.explain(frame)
        yield draw_overlay(frame.image, explanation, boxes.get(int(frame.index), empty), **draw_kw)


def draw_overlay(
    image: np.ndarray,
    explanation: Explanation,
    truth_boxes: Iterable[Box] | None = None,
    *,
    arrow_scale: float = 3.0,
    max_field_arrows: int = 1200,
) -> np.ndarray:
    """Figure-3-style panels of one frame, side by side.

    Panels, left to right: (a) the frame with the truth boxes (green), the
    detections (red frames with their score) and the FOE (red dot, or a red arrow
    at the border pointing towards an FOE outside the image or at infinity); (b)
    one panel per image product (contrast-stretched); (c) when the explanation has
    vectors, the motion vectors on the darkened frame: all vectors in cyan, the
    kept ones in yellow (noise) or red (clustered), with the FOE and detections.
    The layout depends only on which products are present, so a detector that
    always fills the same products gives frames of one size (a video).

    Parameters
    ----------
    image : (H, W, 3) ndarray of uint8
        The BGR frame (not modified).
    explanation : Explanation
        The detector's explanation of this frame.
    truth_boxes : iterable of (x0, y0, x1, y1), optional
        Ground-truth boxes in pixels.
    arrow_scale : float
        Arrows are drawn this many times longer than the motion (px/frame).
    max_field_arrows : int
        At most this many of ``field_vectors`` are drawn (an even subsample).

    Returns
    -------
    (H, n * W, 3) ndarray of uint8
        The panels.
    """
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"image must be an (H, W, 3) BGR uint8 array, got {image.shape}")
    height, width = image.shape[:2]
    truth = [] if truth_boxes is None else [tuple(float(v) for v in box) for box in truth_boxes]
    panels = [_frame_panel(image.copy(), explanation, truth)]
    _title(panels[0], "frame")
    for name, product in explanation.images.items():
        if product.shape[:2] != (height, width):
            raise ValueError(
                f"image product {name!r} has shape {product.shape[:2]}, the frame {(height, width)}"
            )
        panel = _stretch(product)
        _title(panel, name)
        panels.append(panel)
    if explanation.vectors is not None or explanation.field_vectors is not None:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) // 2
        panel = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        if explanation.field_vectors is not None and len(explanation.field_vectors):
            stride = max(1, int(np.ceil(len(explanation.field_vectors) / max_field_arrows)))
            _arrows(panel, explanation.field_vectors[::stride], CYAN, arrow_scale, 1)
        if explanation.vectors is not None and len(explanation.vectors):
            labels = (
                explanation.labels
                if explanation.labels is not None
                else np.full(len(explanation.vectors), -1)
            )
            _arrows(panel, explanation.vectors[labels < 0], YELLOW, arrow_scale, 1)
            _arrows(panel, explanation.vectors[labels >= 0], RED, arrow_scale, 2)
        _draw_foe(panel, explanation)
        for det in explanation.detections:
            _rect(panel, (det.x0, det.y0, det.x1, det.y1), RED, 1)
        _title(panel, "vectors")
        panels.append(panel)
    return np.hstack(panels)


def _frame_panel(panel: np.ndarray, explanation: Explanation, truth: list[Box]) -> np.ndarray:
    for box in truth:
        _rect(panel, box, GREEN, 1)
    for det in explanation.detections:
        _rect(panel, (det.x0, det.y0, det.x1, det.y1), RED, 2)
        org = (int(det.x0), max(10, int(det.y0) - 3))
        cv2.putText(panel, f"{det.score:.3g}", org, cv2.FONT_HERSHEY_SIMPLEX, 0.4, RED, 1)
    _draw_foe(panel, explanation)
    return panel


def _stretch(product: np.ndarray) -> np.ndarray:
    top = int(product.max())
    scaled = product if top == 0 else cv2.convertScaleAbs(product, alpha=255.0 / top)
    return scaled.copy() if scaled.ndim == 3 else cv2.cvtColor(scaled, cv2.COLOR_GRAY2BGR)


def _to_px(x: float, y: float) -> tuple[int, int]:
    # Corner-origin coordinates to OpenCV's integer pixel centres.
    return (int(np.floor(x)), int(np.floor(y)))


def _rect(panel: np.ndarray, box: Box, colour: tuple[int, int, int], thickness: int) -> None:
    x0, y0, x1, y1 = box
    top_left = _to_px(x0, y0)
    bottom_right = (int(np.ceil(x1)) - 1, int(np.ceil(y1)) - 1)
    cv2.rectangle(panel, top_left, bottom_right, colour, thickness)


def _arrows(
    panel: np.ndarray,
    vectors: np.ndarray,
    colour: tuple[int, int, int],
    scale: float,
    thickness: int,
) -> None:
    if len(vectors) == 0:
        return
    starts = project_to_opencv(vectors[:, :2])
    ends = starts + scale * vectors[:, 2:]
    lines = np.round(np.stack([starts, ends], axis=1)).astype(np.int32)
    cv2.polylines(panel, list(lines), False, colour, thickness, cv2.LINE_AA)
    # Arrow heads would clutter a dense field: a white pixel marks each tip instead.
    tips = np.round(ends).astype(np.int64)
    ys = np.clip(tips[:, 1], 0, panel.shape[0] - 1)
    xs = np.clip(tips[:, 0], 0, panel.shape[1] - 1)
    panel[ys, xs] = (255, 255, 255)


def _draw_foe(panel: np.ndarray, explanation: Explanation) -> None:
    height, width = panel.shape[:2]
    centre = np.array([width / 2.0, height / 2.0])
    if explanation.foe is not None:
        point = np.asarray(explanation.foe, dtype=float)
        if 0 <= point[0] < width and 0 <= point[1] < height:
            cv2.circle(panel, _to_px(*point), 5, RED, -1, cv2.LINE_AA)
            return
        direction = point - centre
    elif explanation.foe_direction is not None:
        # The FOE at infinity lies opposite to the flow it causes.
        direction = -np.asarray(explanation.foe_direction, dtype=float)
    else:
        return
    norm = float(np.hypot(*direction))
    if norm == 0:
        return
    direction = direction / norm
    # Where the ray from the centre leaves the image, slightly inside.
    reach = min(
        (0.48 * width) / abs(direction[0]) if direction[0] else np.inf,
        (0.48 * height) / abs(direction[1]) if direction[1] else np.inf,
    )
    tip = centre + reach * direction
    tail = tip - 30.0 * direction
    cv2.arrowedLine(panel, _to_px(*tail), _to_px(*tip), RED, 2, cv2.LINE_AA, tipLength=0.4)


def _title(panel: np.ndarray, text: str) -> None:
    cv2.putText(panel, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(panel, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1)
