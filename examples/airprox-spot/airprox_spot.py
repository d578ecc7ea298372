"""A minimal airprox detector plugin: the strongest close-minus-open spot."""

from dataclasses import dataclass

import cv2

from detectors import Detection
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class SpotParams:
    # CMO keeps features up to this size (px); tuned over 3-21 px.
    kernel_px: int = param(9, integer=True, ge=1, search=search(3, 21))
    # Weakest CMO response reported (gray levels).
    min_contrast: float = param(40.0, ge=0, le=255)

    def __post_init__(self):
        # Every declared constraint, then the rules across fields (a lambda runs
        # only once the constraints hold).
        validate(self, [("kernel_px", lambda: self.kernel_px % 2 == 1, "odd")])


class SpotDetector:
    Params = SpotParams

    def __init__(self, params: SpotParams | None = None, *, seed: int = 0):
        self.params = params if params is not None else SpotParams()
        self.seed = seed

    def reset(self, camera):
        pass  # no state across frames

    def process(self, frame):
        gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (self.params.kernel_px,) * 2)
        closed = cv2.morphologyEx(gray, cv2.MORPH_CLOSE, kernel)
        opened = cv2.morphologyEx(gray, cv2.MORPH_OPEN, kernel)
        _, peak, _, (x, y) = cv2.minMaxLoc(cv2.subtract(closed, opened))
        if peak < self.params.min_contrast:
            return []
        half, (height, width) = self.params.kernel_px / 2, gray.shape
        cx, cy = x + 0.5, y + 0.5  # OpenCV's pixel (x, y) has its centre at +0.5
        return [
            Detection(
                max(cx - half, 0),
                max(cy - half, 0),
                min(cx + half, width),
                min(cy + half, height),
                score=peak / 255,
            )
        ]
