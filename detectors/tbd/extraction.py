"""Target extraction: from a filter's state map to boxes with track ids.

The paper declares a target at the arg-max of the winning filter's state
probabilities. Inferred, for several targets: further local maxima of the same
map, at least ``min_separation`` pixels from the stronger ones and no weaker
than ``min_relative`` times the peak. The box comes from the CMO blob around
the estimate (the connected region where the response is at least ``fraction``
of its local peak), grown to a minimum size, since a state is one pixel but the
target may cover several. Track ids link an estimate to a track of the previous
frames: by a constant-velocity Kalman filter per track, gated on the predicted
position by the Mahalanobis distance of the innovation (`KalmanTrackAssigner`), or
by the nearest last position within a fixed gate (`TrackAssigner`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

from detectors.silhouette import SilhouetteRule, grow_span
from detectors.tbd.params import BoxParams

#: Candidates examined per requested peak (bounds the work on flat maps).
_CANDIDATES_PER_PEAK = 64


def find_peaks(
    values: np.ndarray, max_peaks: int, min_separation: float, min_value: float
) -> list[tuple[int, int]]:
    """Pixels ``(row, col)`` of the largest local maxima of ``values``, largest first.

    Parameters
    ----------
    values : (H, W) ndarray of float32
        State map (probabilities, or log scores).
    max_peaks : int
        At most this many peaks; 1 returns just the arg-max.
    min_separation : float
        Least distance in pixels between two returned peaks.
    min_value : float
        Peaks below this value are not returned (the arg-max always is).

    Returns
    -------
    list of (int, int)
    """
    # Hand-written rather than skimage.feature.peak_local_max, which gives the same
    # peaks (a test compares them: p_norm=2, exclude_border=False) but is 4-6 times
    # slower: `python -m experiments bench tbd`, 8 peaks 10 px apart in a CMO
    # response, 6.3 ms here against 36.8 ms at 640x480, 24.7 against 125 ms at
    # 1280x720 (2026-12-17, shared machine): cv2.dilate is faster than
    # scipy.ndimage.maximum_filter, and only a few candidates are sorted here.
    # Differences at the edges of the definition: a peak at exactly
    # ``min_separation`` from a stronger one is kept here (skimage drops it), and
    # ``min_value`` is inclusive here (skimage's threshold is strict).
    _, _, _, (col, row) = cv2.minMaxLoc(values)
    if max_peaks == 1:
        return [(row, col)]
    size = 2 * math.ceil(min_separation) + 1
    local_max = cv2.dilate(values, np.ones((size, size), np.uint8))
    candidate = (values >= local_max) & (values >= min_value)
    rows, cols = np.nonzero(candidate)
    found = values[rows, cols]
    keep = min(found.size, _CANDIDATES_PER_PEAK * max_peaks)
    order = np.argsort(-found, kind="stable")[:keep]
    peaks = [(row, col)]
    for i in order:  # a loop over a few candidates, not over pixels
        r, c = int(rows[i]), int(cols[i])
        if all((r - pr) ** 2 + (c - pc) ** 2 >= min_separation**2 for pr, pc in peaks):
            peaks.append((r, c))
            if len(peaks) == max_peaks:
                break
    return peaks


def blob_box(
    response: np.ndarray,
    row: int,
    col: int,
    *,
    min_size: float,
    fraction: float,
    search_radius: int,
) -> tuple[float, float, float, float]:
    """Box ``(x0, y0, x1, y1)`` of the CMO blob at pixel ``(row, col)``.

    The blob is the 8-connected region of pixels within ``search_radius`` of the
    estimate whose response rises above the window's median (its background) by
    at least ``fraction`` of the rise of the largest response in the 3x3
    neighbourhood of the estimate (which seeds the region): a half-maximum
    contour for ``fraction = 0.5``. The box
    covers the blob's pixels (pixel ``(r, c)`` spans ``[c, c + 1] x [r, r + 1]``),
    is grown about its centre to at least ``min_size`` on each side, and is
    clipped to the image.
    """
    height, width = response.shape
    r0, r1 = max(row - search_radius, 0), min(row + search_radius + 1, height)
    c0, c1 = max(col - search_radius, 0), min(col + search_radius + 1, width)
    window = response[r0:r1, c0:c1]
    sr0, sc0 = max(row - 1, r0) - r0, max(col - 1, c0) - c0
    seed_area = window[sr0 : row + 2 - r0, sc0 : col + 2 - c0]
    peak = float(seed_area.max())
    background = float(np.median(window))
    if peak > background:
        sr, sc = np.unravel_index(int(np.argmax(seed_area)), seed_area.shape)
        sr, sc = int(sr) + sr0, int(sc) + sc0
        mask = (window >= background + fraction * (peak - background)).astype(np.uint8)
        _, labels = cv2.connectedComponents(mask, connectivity=8)
        rows, cols = np.nonzero(labels == labels[sr, sc])
        x0, x1 = c0 + cols.min(), c0 + cols.max() + 1.0
        y0, y1 = r0 + rows.min(), r0 + rows.max() + 1.0
    else:  # nothing stands out: a box around the estimated pixel
        x0, x1, y0, y1 = col, col + 1.0, row, row + 1.0
    x0, x1 = grow_span(float(x0), float(x1), min_size, float(width))
    y0, y1 = grow_span(float(y0), float(y1), min_size, float(height))
    return x0, y0, x1, y1


def silhouette_rule(box: BoxParams) -> SilhouetteRule:
    """The TBD box's silhouette rule (`detectors.silhouette`), from `BoxParams`.

    The CMO passes only features smaller than its element, so on an aircraft wider
    than that (a crossing or close target, tens of pixels) its response, and the
    filter's estimate, sit on a small part (a fin, a wing tip, a wheel) and the CMO
    blob box misses the rest. The silhouette is read from the gray levels instead:
    within ``silhouette_radius`` of the estimate, the background is the median of
    the window's outer frame; the seed is the pixel of the 3x3 neighbourhood that
    departs most from it, whose sign gives the polarity (a dark aircraft on bright
    sky, or a bright one); the silhouette is the 8-connected region around the seed
    departing with that sign by at least ``silhouette_fraction`` of the seed's
    departure and ``silhouette_sigmas`` noise sigmas (the silhouette of a dim
    target must not run into the noise around it), pieces up to
    ``2 silhouette_gap`` px apart joined (wheels, fin and fuselage). An object
    larger than the window is cut to it (boxes of at most
    ``2 silhouette_radius + 1`` px).
    """
    return SilhouetteRule(
        seed="peak",
        background="border",
        margin_px=box.silhouette_radius,
        on_cut="clip",
        fraction=box.silhouette_fraction,
        sigmas=box.silhouette_sigmas,
        gap=box.silhouette_gap,
        inclusive=True,
    )


@dataclass
class _Track:
    id: int
    x: float
    y: float
    frame: int


class TrackAssigner:
    """Stable ids for target estimates, by greedy nearest-neighbour gating.

    Parameters
    ----------
    gate : float
        Largest distance in pixels between an estimate and a track's last
        position for the estimate to continue the track.
    memory : int
        Frames a track survives without an estimate.
    """

    def __init__(self, gate: float, memory: int) -> None:
        self.gate = gate
        self.memory = memory
        self.tracks: list[_Track] = []
        self.next_id = 0

    def assign(self, points: list[tuple[float, float]], frame: int) -> list[int]:
        """Track ids of ``points`` (``(x, y)`` pixels, strongest first) in ``frame``."""
        self.tracks = [t for t in self.tracks if frame - t.frame <= self.memory]
        taken: set[int] = set()
        ids = []
        for x, y in points:
            best, best_d2 = None, self.gate**2
            for track in self.tracks:
                d2 = (track.x - x) ** 2 + (track.y - y) ** 2
                if track.id not in taken and d2 <= best_d2:
                    best, best_d2 = track, d2
            if best is None:
                best = _Track(self.next_id, x, y, frame)
                self.next_id += 1
                self.tracks.append(best)
            best.x, best.y, best.frame = x, y, frame
            taken.add(best.id)
            ids.append(best.id)
        return ids


#: Measurement matrix of the constant-velocity state ``(x, vx, y, vy)``: positions.
_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])


@dataclass
class _KalmanTrack:
    id: int
    filter: KalmanFilter
    frame: int  # the frame the state is predicted to
    seen: int  # the last frame with an estimate


class KalmanTrackAssigner:
    """Stable ids for target estimates by a constant-velocity Kalman filter per track.

    A crossing aircraft moves 3 to 20 px per frame in the simulator's grid, more
    than a fixed gate around its last position allows (`TrackAssigner`, 10 px), so
    each track predicts where its target is now: state ``(x, vx, y, vy)`` in pixels
    and pixels per frame, ``x_k = F(dt) x_{k-1}`` with the white-noise-acceleration
    process noise of `filterpy.common.Q_discrete_white_noise` (Bar-Shalom, Li and
    Kirubarajan 2001, section 6.3.2), positions measured with noise
    ``measurement_sigma``. An estimate continues a track when the squared
    Mahalanobis distance of the innovation, ``y' S^-1 y`` with
    ``S = H P H' + R``, is at most ``gate`` (a chi-square quantile with 2 degrees of
    freedom); estimates and tracks are paired by the least total negative
    log-likelihood, ``y' S^-1 y + ln det S`` (`scipy.optimize.linear_sum_assignment`),
    which keeps two crossing targets apart where a greedy choice may swap them, and
    a well-predicting track's estimate from a vague one. A new track starts at the estimate
    with zero velocity of spread ``initial_speed_sigma``, so its first gate covers
    a fast target's first move.

    Parameters
    ----------
    gate : float
        Largest squared Mahalanobis distance of a continued track (9.21: the 0.99
        quantile of chi-square with 2 degrees of freedom).
    memory : int
        Frames a track survives without an estimate (it coasts on its prediction).
    measurement_sigma : float
        Standard deviation of an estimate's position, px.
    acceleration_sigma : float
        Standard deviation of the target's image acceleration, px/frame^2.
    initial_speed_sigma : float
        Standard deviation of a new track's velocity along each axis, px/frame.
    """

    def __init__(
        self,
        gate: float,
        memory: int,
        measurement_sigma: float,
        acceleration_sigma: float,
        initial_speed_sigma: float,
    ) -> None:
        self.gate = gate
        self.memory = memory
        self.measurement_sigma = measurement_sigma
        self.acceleration_sigma = acceleration_sigma
        self.initial_speed_sigma = initial_speed_sigma
        self.tracks: list[_KalmanTrack] = []
        self.next_id = 0

    def _new(self, x: float, y: float, frame: int) -> _KalmanTrack:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.x = np.array([x, 0.0, y, 0.0])
        kf.H = _H.copy()
        kf.R = np.eye(2) * self.measurement_sigma**2
        kf.P = np.diag(
            [
                self.measurement_sigma**2,
                self.initial_speed_sigma**2,
                self.measurement_sigma**2,
                self.initial_speed_sigma**2,
            ]
        )
        track = _KalmanTrack(self.next_id, kf, frame, frame)
        self.next_id += 1
        return track

    def _predict(self, track: _KalmanTrack, frame: int) -> None:
        dt = float(frame - track.frame)
        if dt <= 0:
            return
        kf = track.filter
        kf.F = np.array(
            [[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, dt], [0.0, 0.0, 0.0, 1.0]]
        )
        kf.Q = Q_discrete_white_noise(dim=2, dt=dt, var=self.acceleration_sigma**2, block_size=2)
        kf.predict()
        track.frame = frame

    def assign(self, points: list[tuple[float, float]], frame: int) -> list[int]:
        """Track ids of ``points`` (``(x, y)`` pixels, strongest first) in ``frame``."""
        self.tracks = [t for t in self.tracks if frame - t.seen <= self.memory]
        for track in self.tracks:
            self._predict(track, frame)
        ids = [-1] * len(points)
        if points and self.tracks:
            z = np.asarray(points, dtype=np.float64)  # (P, 2)
            d2 = np.empty((len(points), len(self.tracks)))
            log_det = np.empty(len(self.tracks))
            for j, track in enumerate(self.tracks):  # a few tracks, not pixels
                kf = track.filter
                innovation = kf.H @ kf.P @ kf.H.T + kf.R
                y = z - (kf.H @ kf.x)[None, :]
                d2[:, j] = np.einsum("pi,ij,pj->p", y, np.linalg.inv(innovation), y)
                log_det[j] = np.linalg.slogdet(innovation)[1]
            # The pairing cost is the negative log-likelihood of the innovation,
            # d^2 + ln det S (Blackman and Popoli 1999, section 6.4): by d^2 alone a
            # vague track (new, or coasting) would take an estimate from a track
            # that predicts it well. Pairs beyond the gate cost more than any set
            # of admissible pairs.
            cost = d2 + log_det[None, :]
            admissible = d2 <= self.gate
            big = float(np.abs(cost[admissible]).sum()) + 1.0 if admissible.any() else 1.0
            rows, cols = linear_sum_assignment(np.where(admissible, cost, big))
            for i, j in zip(rows, cols):
                if admissible[i, j]:
                    track = self.tracks[j]
                    track.filter.update(z[i])
                    track.seen = frame
                    ids[i] = track.id
        for i, (x, y) in enumerate(points):
            if ids[i] < 0:
                track = self._new(x, y, frame)
                self.tracks.append(track)
                ids[i] = track.id
        return ids
