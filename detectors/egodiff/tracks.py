"""Stage 4 of `egomotion-diff`: short track confirmation.

Li et al. (IROS 2016) keep a candidate only once a Kalman filter has followed it
over several frames, which removes the one-frame residue of noise and
misregistration. Here every candidate that no track explains starts a tentative
track: a constant-velocity Kalman filter (filterpy) over the candidate's image
position. Each frame, before the prediction, the track is carried into the
current frame by the background homography (its position through ``H``, its
velocity through the local affine approximation of ``H``), so its velocity is
the motion *against the background*. Predicted tracks and candidates are
associated one-to-one by the Hungarian algorithm (scipy) within ``gate_px``.
A track is confirmed once it has been hit in ``confirm_hits`` of its last
``confirm_window`` frames, and stays confirmed while it lives; it dies after
``max_misses`` frames in a row without a hit. Confirmed tracks hit in this frame
are the detections.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.optimize import linear_sum_assignment

from detectors.egodiff.candidates import Candidates
from plumbing.params import param, validate


@dataclass(frozen=True)
class TrackParams:
    """Parameters of the track confirmation.

    Attributes
    ----------
    gate_px : float
        Largest distance (px) between a track's predicted position and a
        candidate's centre for them to be associated, > 0.
    confirm_hits, confirm_window : int
        A track is confirmed once hit in ``confirm_hits`` of its last
        ``confirm_window`` frames (3 of 4: a "short" confirmation; a candidate
        that appears once, or twice by chance, is never reported).
    max_misses : int
        A track dies after this many frames in a row without a hit, >= 0.
    measurement_px : float
        Standard deviation (px) of a candidate centre as a measurement, > 0.
    acceleration_px : float
        Process noise: standard deviation of the velocity change per frame
        (px per frame), > 0 (a growing, turning aircraft's centre wanders).
    initial_speed_px : float
        Prior standard deviation (px per frame) of a new track's velocity, > 0.
    """

    gate_px: float = param(12.0, gt=0)
    confirm_hits: int = param(3, integer=True, ge=1)
    confirm_window: int = param(4, integer=True, ge=1)
    max_misses: int = param(2, integer=True, ge=0)
    measurement_px: float = param(1.5, gt=0)
    acceleration_px: float = param(1.0, gt=0)
    initial_speed_px: float = param(4.0, gt=0)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "confirm_window",
                    lambda: self.confirm_window >= self.confirm_hits,
                    ">= confirm_hits",
                )
            ],
        )


@dataclass
class Track:
    """One tentative or confirmed track (mutable per-sequence state)."""

    id: int
    kf: KalmanFilter
    hits: list[bool] = field(default_factory=list)
    misses: int = 0
    confirmed: bool = False

    @property
    def position(self) -> np.ndarray:
        return np.array([self.kf.x[0, 0], self.kf.x[2, 0]])


def _filter(centre: np.ndarray, params: TrackParams) -> KalmanFilter:
    """A constant-velocity filter, state ``[x, vx, y, vy]``, one frame per step."""
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.F = np.array([[1.0, 1.0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 1.0], [0, 0, 0, 1.0]])
    kf.H = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    kf.R = np.eye(2) * params.measurement_px**2
    kf.Q = Q_discrete_white_noise(dim=2, dt=1.0, var=params.acceleration_px**2, block_size=2)
    kf.x = np.array([[centre[0]], [0.0], [centre[1]], [0.0]])
    kf.P = np.diag(
        [
            params.measurement_px**2,
            params.initial_speed_px**2,
            params.measurement_px**2,
            params.initial_speed_px**2,
        ]
    )
    return kf


def transfer(kf: KalmanFilter, homography: np.ndarray) -> None:
    """Carry a filter's state from the previous frame into the current one.

    The position goes through ``H``; velocity and covariance through the
    Jacobian of ``H`` at the position (the local affine approximation).
    """
    x, y = kf.x[0, 0], kf.x[2, 0]
    h = homography
    w = h[2, 0] * x + h[2, 1] * y + h[2, 2]
    u = (h[0, 0] * x + h[0, 1] * y + h[0, 2]) / w
    v = (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / w
    jac = np.array(
        [
            [(h[0, 0] - u * h[2, 0]) / w, (h[0, 1] - u * h[2, 1]) / w],
            [(h[1, 0] - v * h[2, 0]) / w, (h[1, 1] - v * h[2, 1]) / w],
        ]
    )
    big = np.zeros((4, 4))
    big[np.ix_([0, 2], [0, 2])] = jac
    big[np.ix_([1, 3], [1, 3])] = jac
    kf.x = big @ kf.x
    kf.x[0, 0], kf.x[2, 0] = u, v
    kf.P = big @ kf.P @ big.T


class Tracker:
    """The confirmation stage's per-sequence state: live tracks and the next id."""

    def __init__(self, params: TrackParams) -> None:
        self.params = params
        self.tracks: list[Track] = []
        self.next_id = 0

    def step(self, homography: np.ndarray | None, candidates: Candidates) -> list[tuple[int, int]]:
        """Advance one frame; return ``(track id, candidate index)`` of confirmed hits.

        ``homography`` None (registration failed) leaves the tracks where they
        were before the prediction.
        """
        p = self.params
        for track in self.tracks:
            if homography is not None:
                transfer(track.kf, homography)
            track.kf.predict()
        matched: dict[int, int] = {}
        if self.tracks and len(candidates):
            predicted = np.array([t.position for t in self.tracks])
            cost = np.linalg.norm(predicted[:, None, :] - candidates.centres[None], axis=2)
            rows, cols = linear_sum_assignment(np.where(cost <= p.gate_px, cost, 1e6))
            matched = {r: c for r, c in zip(rows, cols) if cost[r, c] <= p.gate_px}
        out: list[tuple[int, int]] = []
        used = set(matched.values())
        survivors = []
        for i, track in enumerate(self.tracks):
            hit = i in matched
            track.hits = [*track.hits, hit][-p.confirm_window :]
            if hit:
                track.kf.update(candidates.centres[matched[i]].reshape(2, 1))
                track.misses = 0
                if sum(track.hits) >= p.confirm_hits:
                    track.confirmed = True
                if track.confirmed:
                    out.append((track.id, matched[i]))
            else:
                track.misses += 1
            if track.misses <= p.max_misses:
                survivors.append(track)
        for j in range(len(candidates)):
            if j not in used:
                born = Track(self.next_id, _filter(candidates.centres[j], p), [True])
                born.confirmed = p.confirm_hits <= 1
                if born.confirmed:
                    out.append((born.id, j))
                survivors.append(born)
                self.next_id += 1
        self.tracks = survivors
        return out
