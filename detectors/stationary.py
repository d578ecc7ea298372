"""Stationary-feature stage: is a candidate fixed to the background it sits on?

A small blob on the ground (a bush on rocks, an object on an airfield, a sign on a
building) passes a detector's spatial filter in every frame, so a
track-before-detect filter accumulates it and reports it for the whole clip. What
tells it from an aircraft is that it moves *with* the textured background around
it, whatever the camera does: still when the camera is still, panned when it pans.
An aircraft moves against that background; so does an intruder on a collision
course, which holds a constant bearing and is nearly still in the image of a
flying camera while the ground flows past it.

The test, per candidate box in the current frame and the frame ``baseline``
frames earlier:

1. the candidate's own displacement ``d_c``: the box's patch found in the earlier
   frame by normalised cross-correlation (``cv2.matchTemplate``) within
   ``search_px``;
2. the background's displacement ``d_b`` around it: pyramidal Lucas-Kanade
   (``cv2.calcOpticalFlowPyrLK``, with its minimum-eigenvalue texture test and a
   forward-backward check, as `detectors.registration`) of ``ring_points`` points
   on an ellipse ``margin`` pixels outside the box, their median displacement;
3. the ground's displacement ``d_g`` at the candidate: the background homography
   between the two frames (`detectors.registration.estimate_homography`, RANSAC
   over the whole frame, so the dominant background rather than what surrounds
   the candidate);
4. *attached* when at least ``min_textured`` of the ring points were measured (the
   background is textured: sky and smooth cloud are not, so the test never
   suppresses a candidate whose surroundings cannot be measured), a homography
   was found, ``|d_c - d_b| <= tolerance_px`` (the candidate moves with what
   surrounds it) and ``|d_b - d_g| <= tolerance_px`` (and that moves with the
   ground: a small bright part of a large aircraft moves with the aircraft's
   textured body around it, but the body moves against the ground).

Limit (physics, not the method): with a still camera, a hovering object in front
of a textured background is indistinguishable from a fixed one and is attached.

Detectors opt in through a parameter (``stationary = true`` of the CMO
track-before-detect detectors, which zero the CMO response of attached
candidates before the filter bank's update, so the filter's state does not lock
onto them).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np

from detectors.registration import RegistrationParams, estimate_homography
from plumbing.params import param, validate


@dataclass(frozen=True)
class StationaryParams:
    """Parameters of `StationaryFilter`.

    Attributes
    ----------
    baseline : int
        Frames between the two images compared (10: 1/3 s at 30 fps, long enough
        for a slowly panned background to move a few pixels).
    margin : float
        Distance of the background ring outside the candidate's box, pixels (12: more
        than half the Lucas-Kanade window, so a ring window does not reach the box).
    ring_points : int
        Points on the ring (16).
    lk_window : int
        Lucas-Kanade window side, pixels (15).
    lk_levels : int
        Lucas-Kanade pyramid levels (3).
    min_eigen : float
        Lucas-Kanade ``minEigThreshold``: a ring point whose window has less
        texture is not measured (OpenCV's scale: the smaller eigenvalue of the
        window's gradient matrix divided by its pixel count; default 1e-3).
    fb_max_error : float
        Largest forward-backward error of a measured ring point, pixels (1).
    min_textured : float
        Fraction of the ring points inside the image that must be measured for the
        test to decide, in (0, 1]; at least half the ring must be inside. 0.5: on
        the validation clips a sign on a corrugated wall (whose stripes Lucas-Kanade
        rejects, the aperture problem) is measured in 121 of 303 frames at 0.5, in
        none at 0.75; the labelled targets, on sky, in none at either.
    tolerance_px : float
        Largest difference between candidate and background displacement over the
        baseline, pixels, of an attached candidate (1.5).
    search_px : int
        Largest displacement of the candidate over the baseline searched for,
        pixels (32).
    registration : RegistrationParams
        Corner tracking and RANSAC of the ground homography (the defaults of
        `detectors.registration`).
    """

    baseline: int = param(10, integer=True, ge=1)
    margin: float = param(12.0, ge=0)
    ring_points: int = param(16, integer=True, ge=4)
    lk_window: int = param(15, integer=True, ge=3)
    lk_levels: int = param(3, integer=True, ge=0)
    min_eigen: float = param(1e-3, ge=0)
    fb_max_error: float = param(1.0, gt=0)
    min_textured: float = param(0.5, gt=0, le=1)
    tolerance_px: float = param(1.5, ge=0)
    search_px: int = param(32, integer=True, ge=1)
    registration: RegistrationParams = field(default_factory=RegistrationParams)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Attachment:
    """Outcome of `StationaryFilter.test` for ``N`` boxes.

    Attributes
    ----------
    attached : (N,) ndarray of bool
        Fixed to the background (to be suppressed).
    measured : (N,) ndarray of bool
        The test could decide (a history frame exists, the ring is textured and
        the candidate's patch has contrast).
    candidate : (N, 2) ndarray of float
        Candidate displacement (dx, dy) from the current to the earlier frame,
        pixels (NaN where not measured).
    background : (N, 2) ndarray of float
        Median ring displacement, same convention.
    ground : (N, 2) ndarray of float
        Displacement the ground homography predicts at the box's centre, same
        convention (NaN without a homography).
    """

    attached: np.ndarray
    measured: np.ndarray
    candidate: np.ndarray
    background: np.ndarray
    ground: np.ndarray


class StationaryFilter:
    """Keeps the last ``baseline`` gray frames and tests boxes of the newest one."""

    def __init__(self, params: StationaryParams | None = None) -> None:
        self.params = params if params is not None else StationaryParams()
        self.history: deque[np.ndarray] = deque(maxlen=self.params.baseline + 1)

    def reset(self) -> None:
        """Forget every frame (a new sequence)."""
        self.history.clear()

    def push(self, gray: np.ndarray) -> None:
        """Add the current frame, (H, W) uint8."""
        if gray.ndim != 2 or gray.dtype != np.uint8:
            raise ValueError(
                f"StationaryFilter.push: expected an (H, W) uint8 gray frame, got shape "
                f"{gray.shape} {gray.dtype}"
            )
        self.history.append(gray)

    def test(self, boxes: np.ndarray) -> Attachment:
        """Which of ``boxes`` ((N, 4) x0, y0, x1, y1 in the newest frame) are attached."""
        boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
        n = len(boxes)
        nan2 = np.full((n, 2), np.nan)
        out = Attachment(
            np.zeros(n, bool), np.zeros(n, bool), nan2.copy(), nan2.copy(), nan2.copy()
        )
        if n == 0 or len(self.history) <= self.params.baseline:
            return out
        current, earlier = self.history[-1], self.history[0]
        found = estimate_homography(current, earlier, self.params.registration)
        if found.homography is None:
            return out  # the ground's motion is unknown: nothing can be called fixed
        centres = np.stack([(boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2], 1)
        moved = cv2.perspectiveTransform(centres.reshape(-1, 1, 2), found.homography)
        out.ground[:] = moved.reshape(-1, 2) - centres
        background, textured = self._ring_motion(current, earlier, boxes)
        out.background[:] = background
        tol = self.params.tolerance_px
        for i, box in enumerate(boxes):
            if not textured[i]:
                continue
            d = self._patch_motion(current, earlier, box)
            if d is None:
                continue
            out.candidate[i] = d
            out.measured[i] = True
            out.attached[i] = bool(
                np.hypot(*(d - background[i])) <= tol
                and np.hypot(*(background[i] - out.ground[i])) <= tol
            )
        return out

    def _ring_motion(
        self, current: np.ndarray, earlier: np.ndarray, boxes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Median LK displacement of each box's ring, and whether enough was measured."""
        p = self.params
        height, width = current.shape
        angles = np.linspace(0.0, 2 * np.pi, p.ring_points, endpoint=False)
        cx, cy = (boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2
        rx = (boxes[:, 2] - boxes[:, 0]) / 2 + p.margin
        ry = (boxes[:, 3] - boxes[:, 1]) / 2 + p.margin
        px = cx[:, None] + rx[:, None] * np.cos(angles)[None, :]
        py = cy[:, None] + ry[:, None] * np.sin(angles)[None, :]
        points = np.stack([px, py], axis=-1).reshape(-1, 1, 2).astype(np.float32)
        inside = (
            (points[:, 0, 0] >= 0)
            & (points[:, 0, 0] <= width - 1)
            & (points[:, 0, 1] >= 0)
            & (points[:, 0, 1] <= height - 1)
        )
        window = (p.lk_window, p.lk_window)
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01)
        back, st_b, _ = cv2.calcOpticalFlowPyrLK(
            current, earlier, points, None, winSize=window, maxLevel=p.lk_levels,
            criteria=criteria, minEigThreshold=p.min_eigen,
        )  # fmt: skip
        again, st_a, _ = cv2.calcOpticalFlowPyrLK(
            earlier, current, back, None, winSize=window, maxLevel=p.lk_levels,
            criteria=criteria, minEigThreshold=p.min_eigen,
        )  # fmt: skip
        fb = np.linalg.norm((again - points).reshape(-1, 2), axis=1)
        good = inside & (st_b.ravel() == 1) & (st_a.ravel() == 1) & (fb < p.fb_max_error)
        shift = (back - points).reshape(len(boxes), p.ring_points, 2).astype(float)
        good = good.reshape(len(boxes), p.ring_points)
        shift[~good] = np.nan
        # Ring points off the image do not count against the texture: a sign at
        # the frame's edge has half a ring, which must be enough.
        n_inside = inside.reshape(len(boxes), p.ring_points).sum(axis=1)
        textured = (2 * n_inside >= p.ring_points) & (
            good.sum(axis=1) >= p.min_textured * np.maximum(n_inside, 1)
        )
        median = np.full((len(boxes), 2), np.nan)
        if textured.any():
            median[textured] = np.nanmedian(shift[textured], axis=1)
        return median, textured

    def _patch_motion(
        self, current: np.ndarray, earlier: np.ndarray, box: np.ndarray
    ) -> np.ndarray | None:
        """Displacement of the box's patch into the earlier frame (NCC peak), or None."""
        p = self.params
        height, width = current.shape
        x0, y0 = max(int(np.floor(box[0])), 0), max(int(np.floor(box[1])), 0)
        x1, y1 = min(int(np.ceil(box[2])), width), min(int(np.ceil(box[3])), height)
        if x1 - x0 < 3 or y1 - y0 < 3:
            return None
        template = current[y0:y1, x0:x1]
        if float(template.std()) < 1.0:
            return None  # no contrast: the correlation peak would be arbitrary
        s = p.search_px
        sx0, sy0 = max(x0 - s, 0), max(y0 - s, 0)
        sx1, sy1 = min(x1 + s, width), min(y1 + s, height)
        region = earlier[sy0:sy1, sx0:sx1]
        score = cv2.matchTemplate(region, template, cv2.TM_CCOEFF_NORMED)
        _, _, _, (bx, by) = cv2.minMaxLoc(score)
        dx, dy = float(bx + sx0 - x0), float(by + sy0 - y0)
        # Sub-pixel peak by a parabola through the neighbours, where they exist.
        if 0 < bx < score.shape[1] - 1:
            left, mid, right = score[by, bx - 1], score[by, bx], score[by, bx + 1]
            den = left - 2 * mid + right
            dx += float(0.5 * (left - right) / den) if den < 0 else 0.0
        if 0 < by < score.shape[0] - 1:
            up, mid, down = score[by - 1, bx], score[by, bx], score[by + 1, bx]
            den = up - 2 * mid + down
            dy += float(0.5 * (up - down) / den) if den < 0 else 0.0
        return np.array([dx, dy])
