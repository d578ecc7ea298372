"""Differencing evidence: blobs of the registered frame difference.

When the intruder grows past a few pixels it changes the image between frames
even after the background's motion is removed: its edges move (a crossing or
manoeuvring target) or spread (a looming one). Per frame:

1. the background homography from the previous frame to this one
   (`detectors.registration.estimate_homography`: Shi-Tomasi corners, pyramidal
   Lucas-Kanade, RANSAC), its corners taken outside the boxes of the objects
   already tracked (grown by half their size): over a featureless sky the
   intruder is the only texture, and a homography fitted to its own corners
   would absorb its growth and motion; where none can be estimated (a
   featureless sea or sky) the caller's fallback (`FusionDetector`: the
   rotation of the ownship's gyro rate, which camera jitter needs), else the
   identity;
2. the frame ``lag`` frames back warped into this frame by the product of the
   homographies in between (`detectors.registration.warp_previous`): a longer
   baseline than one frame, because a collision-course target hardly moves and
   grows by a fraction of a pixel per frame;
3. ``|I_t - warp(I_{t-lag})|`` above the larger of ``threshold`` gray levels
   and ``noise_sigmas`` robust standard deviations of the difference (1.4826
   times its median absolute value: registration residue on texture raises it);
4. as in `detectors.framediff`: an opening (``open_px`` square) against
   isolated pixels, a
   dilation by ``merge_px`` to join the fragments of one object, 8-connected
   components of at least ``min_area`` pixels, the ``max_blobs`` with the
   highest mean difference.

Each blob's evidence is its mean difference divided by the threshold used
(about 1 for a change just above it; the dilated rim lowers the mean).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import cv2
import numpy as np

from detectors.changes import changed_components
from detectors.noise import robust_sigma
from detectors.registration import (
    Registration,
    RegistrationParams,
    estimate_homography,
    warp_previous,
)
from plumbing.params import param, validate


@dataclass(frozen=True)
class DifferenceParams:
    """Parameters of `DifferenceEvidence`.

    Attributes
    ----------
    lag : int
        Frames between the two images differenced, in [1, 15] (4: at 15 fps a
        head-on intruder of 20 px, 2.5 s from contact, grows by about 2 px in
        4 frames, against 0.5 px in one).
    blur_sigma : float
        Gaussian blur of the gray frames, px, before registration and
        differencing (1.0; 0 disables it): sensor noise and resampling.
    threshold : float
        Least gray-level change (0-255) of a changed pixel (12: the growing
        edge of a 20 px head-on intruder changes by about 13 levels over 4
        frames on seed 1's clear ocean, where 99 % of the registered difference
        stays within 1-3 levels).
    noise_sigmas : float
        The change must also exceed this many robust standard deviations of the
        whole difference image (5).
    open_px : int
        Side of the opening's square, px, in [1, 5] (2: removes lone changed
        pixels but keeps the 2-3 px wide rim of a growing target, which a 3 px
        opening removed in the tests); 1 disables it.
    merge_px : int
        Dilation radius joining the changed pixels of one object, px (2).
    min_area : int
        Least blob area after the dilation, px (25: a 1 px change dilated by 2
        is 25 px; a lone change survives only if the opening keeps it).
    max_blobs : int
        At most this many blobs per frame, the strongest first (8).
    registration : RegistrationParams
        Feature tracking and RANSAC of the background homography.
    """

    lag: int = param(4, integer=True, ge=1, le=15)
    blur_sigma: float = param(1.0, ge=0, le=10)
    threshold: float = param(12.0, ge=0, le=255)
    noise_sigmas: float = param(5.0, ge=0, le=100)
    open_px: int = param(2, integer=True, ge=1, le=5)
    merge_px: int = param(2, integer=True, ge=0, le=20)
    min_area: int = param(25, integer=True, ge=1)
    max_blobs: int = param(8, integer=True, ge=1, le=100)
    registration: RegistrationParams = field(default_factory=RegistrationParams)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Blob:
    """One changed region: its box (px, corner origin) and evidence (mean
    difference over the threshold used)."""

    x0: float
    y0: float
    x1: float
    y1: float
    evidence: float

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)


class DifferenceEvidence:
    """The registered-difference stage (the module docstring), one frame at a time.

    Parameters
    ----------
    params : DifferenceParams
    """

    def __init__(self, params: DifferenceParams) -> None:
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Forget every previous frame."""
        #: The last ``lag`` blurred gray frames, oldest first.
        self._grays: deque[np.ndarray] = deque(maxlen=self.params.lag)
        #: Homographies between consecutive frames of ``_grays`` (and to the next).
        self._steps: deque[np.ndarray] = deque(maxlen=self.params.lag)
        #: The last difference image (uint8), for `FusionDetector.explain`.
        self.difference: np.ndarray | None = None
        #: The background homography from the previous frame to the last one
        #: (None: not estimated, or no previous frame), for the tracker.
        self.homography: np.ndarray | None = None
        #: The feature registration of the last frame (None for the first).
        self.registration: Registration | None = None
        self.n_registered = 0

    def step(
        self,
        gray: np.ndarray,
        exclude: list[tuple[float, float, float, float]] = (),
        fallback: np.ndarray | None = None,
    ) -> list[Blob]:
        """Blobs of ``gray`` (``(H, W)`` uint8) against the frame ``lag`` back; none
        until that frame exists. No registration corner is taken inside the
        ``exclude`` boxes ``(x0, y0, x1, y1)`` (px; the tracked objects).
        ``fallback`` (``(3, 3)``, previous frame to this one) stands in for the
        homography where the features give none (a featureless sea or sky; the
        gyro's rotation, `FusionDetector`); without it the identity."""
        p = self.params
        gray = self.register(gray, exclude, fallback)
        blobs: list[Blob] = []
        if len(self._grays) == p.lag:
            # H(t-lag -> t): the steps applied oldest first.
            total = np.eye(3)
            for h in list(self._steps)[-p.lag :]:
                total = h @ total
            warped = warp_previous(self._grays[0], total)
            blobs = self._blobs(cv2.absdiff(gray, warped))
        self._grays.append(gray)
        return blobs

    def register(
        self,
        gray: np.ndarray,
        exclude: list[tuple[float, float, float, float]] = (),
        fallback: np.ndarray | None = None,
    ) -> np.ndarray:
        """The registration half of `step`: the homography from the last frame to
        ``gray`` (kept in `homography` and for the difference), without the
        difference. Returns the blurred frame; `step` appends it, a caller that
        wants registration only calls `advance`.

        The tracker reuses this one-frame step (the difference chains ``lag`` of
        them), so registering the tracks costs nothing beyond the difference's
        own registration."""
        p = self.params
        self.homography = None
        self.registration = None
        if p.blur_sigma > 0:
            gray = cv2.GaussianBlur(gray, (0, 0), p.blur_sigma)
        if self._grays and self._grays[-1].shape != gray.shape:
            raise ValueError(
                f"DifferenceEvidence: frame of shape {gray.shape} after frames of shape "
                f"{self._grays[-1].shape}; call reset() between sequences"
            )
        if self._grays:
            mask = _corner_mask(gray.shape, exclude)
            found = estimate_homography(self._grays[-1], gray, p.registration, mask)
            self.registration = found
            self.homography = found.homography
            if found.homography is not None:
                self.n_registered += 1
            else:
                self.homography = fallback
            self._steps.append(np.eye(3) if self.homography is None else self.homography)
        return gray

    def advance(
        self,
        gray: np.ndarray,
        exclude: list[tuple[float, float, float, float]] = (),
        fallback: np.ndarray | None = None,
    ) -> None:
        """Register ``gray`` against the last frame and keep only it (no
        difference): the tracker's registration when the differencing source is
        off. One frame back is all the registration needs."""
        gray = self.register(gray, exclude, fallback)
        self._grays.clear()
        self._grays.append(gray)

    def _blobs(self, diff: np.ndarray) -> list[Blob]:
        p = self.params
        self.difference = diff
        # The median of |d| of a zero-mean difference is 0.6745 sigma.
        noise = robust_sigma(diff)
        level = max(p.threshold, p.noise_sigmas * noise)
        stats, mean = changed_components(diff, level, p.open_px, p.merge_px)
        if len(stats) <= 1:
            return []
        areas = stats[:, cv2.CC_STAT_AREA]
        evidence = mean / max(level, 1.0)
        keep = np.flatnonzero(areas >= p.min_area)
        keep = keep[keep > 0]
        keep = keep[np.argsort(-evidence[keep], kind="stable")][: p.max_blobs]
        blobs = []
        for i in keep:
            x, y, w, h = (int(v) for v in stats[i, :4])
            # The dilation grew the blob by merge_px on each side: take it back so
            # that the box is the changed region's (bounded to one pixel at least).
            m = p.merge_px
            x0, x1 = x + min(m, (w - 1) // 2), x + w - min(m, (w - 1) // 2)
            y0, y1 = y + min(m, (h - 1) // 2), y + h - min(m, (h - 1) // 2)
            blobs.append(Blob(float(x0), float(y0), float(x1), float(y1), float(evidence[i])))
        return blobs


def _corner_mask(
    shape: tuple[int, ...], exclude: list[tuple[float, float, float, float]]
) -> np.ndarray | None:
    """Non-zero where registration corners may be taken: outside the ``exclude``
    boxes grown by half their size; None (everywhere) without boxes."""
    if not exclude:
        return None
    height, width = shape[:2]
    mask = np.full((height, width), 255, np.uint8)
    for x0, y0, x1, y1 in exclude:  # a few tracked boxes, not pixels
        gx, gy = 0.5 * (x1 - x0) + 2, 0.5 * (y1 - y0) + 2
        c0, c1 = max(int(x0 - gx), 0), min(math.ceil(x1 + gx), width)
        r0, r1 = max(int(y0 - gy), 0), min(math.ceil(y1 + gy), height)
        mask[r0:r1, c0:c1] = 0
    return mask
