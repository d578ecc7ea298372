"""`frame-diff`: the reference baseline, a frame-difference blob detector.

The simplest motion detector there is, kept as a documented baseline: it marks
the pixels whose gray level changed by more than a threshold since the previous
frame, merges them into blobs and reports each large enough blob. It does not
compensate the camera's own motion, so on a moving camera every textured part of
the background "moves" too; the gap between it and the ego-motion-aware detectors
is what their extra machinery buys. On a still camera (a ground-based mount, as in
the Halmstad footage) it is a fair motion detector.

Stages, per frame:

1. gray conversion and an optional Gaussian blur against sensor noise;
2. ``|I_t - I_{t-1}| > threshold`` (first frame: nothing to compare, no detections);
3. a 3x3 opening removes isolated noisy pixels, a dilation by ``merge_px`` joins
   the fragments of one object;
4. connected components (8-connectivity) with an area of at least ``min_area``
   pixels become detections; the score is the blob's mean absolute difference
   divided by 255, and at most ``max_detections`` of the highest-scoring are kept.

The defaults are hand-tuned (seed 1) until an equal-budget tune (``python -m
experiments tune frame-diff``, README "Tuning") replaces them; the search space is
declared on the fields of `FrameDifferenceParams`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.changes import changed_components
from detectors.registry import register
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class FrameDifferenceParams:
    """Parameters of `FrameDifferenceDetector`.

    Attributes
    ----------
    threshold : float
        Gray-level change (0-255) that marks a pixel as moving. 25 sits well
        above the sensor noise of an 8-bit camera (a few levels RMS).
    blur_sigma : float
        Gaussian blur in pixels before differencing; 0 disables it.
    merge_px : int
        Dilation radius in pixels that merges nearby moving pixels into one blob.
    min_area : int
        Smallest blob area in pixels (after dilation) that is reported.
    max_detections : int
        At most this many detections per frame, the highest scores first.
    """

    threshold: float = param(25.0, ge=0, le=255, search=search(8.0, 60.0))
    blur_sigma: float = param(1.0, ge=0, search=search(0.0, 3.0))
    merge_px: int = param(2, integer=True, ge=0, search=search(0, 6))
    min_area: int = param(16, integer=True, ge=1, search=search(4, 64, log=True))
    max_detections: int = param(20, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


@register("frame-diff")
class FrameDifferenceDetector:
    """Frame-difference blob detector (the reference baseline).

    Parameters
    ----------
    params : FrameDifferenceParams, optional
        Defaults to ``FrameDifferenceParams()``.
    seed : int
        Unused (the detector is deterministic); kept for the plugin contract.
    """

    Params = FrameDifferenceParams

    def __init__(self, params: FrameDifferenceParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else FrameDifferenceParams()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        self._previous: np.ndarray | None = None

    def process(self, frame: Frame) -> list[Detection]:
        p = self.params
        gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        if p.blur_sigma > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), p.blur_sigma)
        previous, self._previous = self._previous, gray
        if previous is None or previous.shape != gray.shape:
            return []
        diff = cv2.absdiff(gray, previous)
        # A 3x3 opening (stage 3) against isolated noisy pixels.
        stats, mean = changed_components(diff, p.threshold, 3, p.merge_px)
        count = len(stats)
        if count <= 1:
            return []
        areas = stats[:, cv2.CC_STAT_AREA]
        scores = mean / 255.0
        keep = [i for i in range(1, count) if areas[i] >= p.min_area]
        keep.sort(key=lambda i: (-scores[i], i))
        detections = []
        for i in keep[: p.max_detections]:
            x, y, w, h = (int(v) for v in stats[i, :4])
            detections.append(Detection(x, y, x + w, y + h, score=float(scores[i])))
        return detections
