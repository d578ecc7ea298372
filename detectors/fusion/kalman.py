"""The per-track Kalman filter over position, size and growth rate.

The state holds the target's image centre ``(x, y)`` (px), its image velocity
``(vx, vy)`` (px/s), and its size as the *inverse* size ``w = 1 / s`` (1/px,
``s`` the geometric mean of the box sides) with its rate ``dw/dt``:
``[x, y, vx, vy, w, dw/dt]``. This is the state ``[x, y, vx, vy, s, ds/dt]``
reparametrised, ``s = 1 / w``, ``ds/dt = -(dw/dt) / w^2``, because of what a
collision course does to the size. For a target of span ``b`` at range ``R``,
``s = f b / R``, so

    w = R / (f b),     dw/dt = (dR/dt) / (f b),

and at a constant closing speed ``w`` falls *linearly* to 0 at contact while
``s`` grows as a hyperbola. A constant-velocity model of ``w`` is exact there;
one of ``s`` lags behind the accelerating growth (on the hyperbola of
`tests/detectors/fusion/test_kalman.py` it gave a time to contact of 3.8 s
for 2 s). The growth rate,

    (ds/dt) / s = -(dw/dt) / w = -(dR/dt) / R = 1 / tau,

is the inverse of the time to contact ``tau`` (Lee's tau), the sign of a
collision course. Each pair ``(x, vx)``, ``(y, vy)``, ``(w, dw/dt)`` follows a
constant-velocity model with white-noise acceleration (filterpy's
``Q_discrete_white_noise``); the measurement is ``[x, y, 1 / s]``, the size's
noise carried over by ``sigma_w = sigma_s / s^2``. `looming` returns
``(ds/dt) / s``, `time_to_contact` its inverse, and `significant_looming` only
the part above ``k`` standard deviations of the estimate, so a target of
constant size (or one too new to tell) scores no looming.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.linalg import block_diag

from plumbing.params import param, validate

#: Indices of the state vector: position, velocity, inverse size and its rate.
X, Y, VX, VY, W, DW = range(6)

#: block_diag builds (x, vx, y, vy, w, dw); the state is (x, y, vx, vy, w, dw).
_ORDER = [0, 2, 1, 3, 4, 5]


@dataclass(frozen=True)
class KalmanParams:
    """Noise model of the track filter (units: px, s).

    Attributes
    ----------
    position_sigma : float
        Measurement noise of the centre, px (1.0: a box edge is quantised to a
        pixel and the silhouette of a few-pixel target wobbles by about one).
    size_sigma : float
        Least measurement noise of the size, px (1.0, the same quantisation).
    size_sigma_fraction : float
        Measurement noise of the size as a fraction of the size, in [0, 1)
        (0.08): the silhouette of a large aircraft changes with its aspect and
        lighting; the larger of the two is used.
    acceleration : float
        White-noise acceleration of the image position, px/s^2 (60: a
        crossing target at 15 fps changes its image velocity by a few px/frame
        over a second; a collision-course one hardly moves).
    inverse_size_acceleration : float
        White-noise acceleration of the inverse size, as a fraction of it, 1/s^2
        (0.05). Zero on a collision course at constant closing speed; a
        changing closing speed or a miss distance (the growth slows as the
        target passes) needs some.
    initial_velocity_sigma : float
        Prior standard deviation of the image velocity of a new track, px/s
        (150: up to 10 px/frame at 15 fps, the crossing traffic).
    initial_looming_sigma : float
        Prior standard deviation of the growth rate ``(ds/dt) / s`` of a new
        track, 1/s (0.5: a time to contact of 2 s at one sigma).
    size_gate_probability : float
        A size measurement whose innovation lies outside this probability
        region of its predicted distribution (chi-square, 1 degree of freedom)
        is not taken in: the update uses the position only (`update`). In
        (0, 1] (0.999; 1 takes in every size, the filter before the gate).
    size_update : str
        How a size measurement corrects the inverse size: "size" (the default:
        an extended Kalman step on ``s = 1 / w``, linearised at the predicted
        ``w``, its noise in px) or "inverse" (a linear step on the measured
        ``1 / s``, its noise ``sigma_s / s^2`` at the measured size: the filter
        before). The "inverse" step let a track run off to an infinite size:
        a silhouette at the 1 px floor has ``sigma_w = 1``, so once one
        outlier size had set the filter growing, the 1 px measurements that
        followed could not stop it (a false track scored 4,922 on seed 1's
        intruder-free footage; ``README.md``).
    """

    position_sigma: float = param(1.0, gt=0, finite=True)
    size_sigma: float = param(1.0, gt=0, finite=True)
    size_sigma_fraction: float = param(0.08, ge=0, lt=1)
    acceleration: float = param(60.0, gt=0, finite=True)
    inverse_size_acceleration: float = param(0.05, gt=0, finite=True)
    initial_velocity_sigma: float = param(150.0, gt=0, finite=True)
    initial_looming_sigma: float = param(0.5, gt=0, finite=True)
    size_gate_probability: float = param(0.999, gt=0, le=1)
    size_update: str = param("size", choices=("size", "inverse"))

    def __post_init__(self) -> None:
        validate(self)


def transition(dt: float) -> np.ndarray:
    """The ``(6, 6)`` constant-velocity transition over ``dt`` seconds."""
    pair = np.array([[1.0, dt], [0.0, 1.0]])
    return block_diag(pair, pair, pair)[np.ix_(_ORDER, _ORDER)]


def process_noise(dt: float, params: KalmanParams, inverse_size: float = 0.0) -> np.ndarray:
    """The ``(6, 6)`` discrete white-noise-acceleration covariance over ``dt``
    for a target of inverse size ``inverse_size`` (1/px)."""
    position = Q_discrete_white_noise(2, dt=dt, var=params.acceleration**2)
    growth = params.inverse_size_acceleration * max(inverse_size, 0.0)
    size_q = Q_discrete_white_noise(2, dt=dt, var=growth**2)
    return block_diag(position, position, size_q)[np.ix_(_ORDER, _ORDER)]


def measurement_noise(size: float, params: KalmanParams) -> np.ndarray:
    """The ``(3, 3)`` covariance of a measurement ``[x, y, 1 / s]`` of size ``size`` px."""
    size_sigma = max(params.size_sigma, params.size_sigma_fraction * size)
    inverse_sigma = size_sigma / size**2
    return np.diag([params.position_sigma**2, params.position_sigma**2, inverse_sigma**2])


def _check_size(size: float) -> float:
    size = float(size)
    if not (math.isfinite(size) and size > 0):
        raise ValueError(f"measured size must be a positive number of pixels, got {size!r}")
    return size


def _size_prior(size: float, params: KalmanParams) -> tuple[float, float]:
    """Prior variances of the inverse size and its rate for a size (re)started at
    ``size`` px, not growing: the measurement's ``R_ww`` and
    ``(initial_looming_sigma / size)^2``."""
    return measurement_noise(size, params)[2, 2], (params.initial_looming_sigma / size) ** 2


def new_filter(x: float, y: float, size: float, params: KalmanParams) -> KalmanFilter:
    """A filter started at the measurement ``(x, y, size)`` at rest, not growing."""
    size = _check_size(size)
    kf = KalmanFilter(dim_x=6, dim_z=3)
    kf.x = np.array([x, y, 0.0, 0.0, 1.0 / size, 0.0])
    kf.H = np.zeros((3, 6))
    kf.H[0, X] = kf.H[1, Y] = kf.H[2, W] = 1.0
    r = measurement_noise(size, params)
    kf.R = r
    kf.P = np.diag(
        [
            r[0, 0],
            r[1, 1],
            params.initial_velocity_sigma**2,
            params.initial_velocity_sigma**2,
            *_size_prior(size, params),
        ]
    )
    return kf


def predict(kf: KalmanFilter, dt: float, params: KalmanParams) -> None:
    """Advance ``kf`` by ``dt`` seconds (> 0)."""
    kf.predict(F=transition(dt), Q=process_noise(dt, params, float(kf.x[W])))


def homography_jacobian(homography: np.ndarray, x: float, y: float) -> np.ndarray:
    """The ``(2, 2)`` Jacobian of the point map of ``homography`` at ``(x, y)``:
    ``d(u, v) / d(x, y)`` with ``(u, v, 1) ~ H (x, y, 1)``."""
    h = np.asarray(homography, dtype=float)
    d = h[2, 0] * x + h[2, 1] * y + h[2, 2]
    u = (h[0, 0] * x + h[0, 1] * y + h[0, 2]) / d
    v = (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / d
    return np.array(
        [
            [(h[0, 0] - u * h[2, 0]) / d, (h[0, 1] - u * h[2, 1]) / d],
            [(h[1, 0] - v * h[2, 0]) / d, (h[1, 1] - v * h[2, 1]) / d],
        ]
    )


def warp(kf: KalmanFilter, homography: np.ndarray) -> None:
    """Carry ``kf`` into the next frame's pixel grid by the background's
    ``(3, 3)`` homography (previous to current frame, `detectors.registration`).

    The camera's own rotation (jitter, manoeuvres) moves every image point by the
    homography; the target's motion relative to the background is what the
    constant-velocity model is for. The position goes through the homography,
    the velocity through its Jacobian ``J`` at the position, and the covariance
    through the linearised map ``T = diag(J, J, 1, 1)``: ``P <- T P T^T`` (an
    extended-Kalman step). The inverse size is left alone: the background's
    zoom is not the target's growth.
    """
    h = np.asarray(homography, dtype=float)
    if h.shape != (3, 3) or not np.all(np.isfinite(h)):
        raise ValueError(f"homography must be a finite (3, 3) array, got shape {h.shape}")
    x, y = float(kf.x[X]), float(kf.x[Y])
    d = h[2, 0] * x + h[2, 1] * y + h[2, 2]
    if not abs(d) > 1e-12:
        raise ValueError(f"homography maps the track at ({x:.1f}, {y:.1f}) to infinity")
    jac = homography_jacobian(h, x, y)
    t = np.eye(6)
    t[np.ix_([X, Y], [X, Y])] = jac
    t[np.ix_([VX, VY], [VX, VY])] = jac
    state = kf.x.astype(float).copy()
    state[X] = (h[0, 0] * x + h[0, 1] * y + h[0, 2]) / d
    state[Y] = (h[1, 0] * x + h[1, 1] * y + h[1, 2]) / d
    state[[VX, VY]] = jac @ kf.x[[VX, VY]]
    kf.x = state
    kf.P = t @ kf.P @ t.T


def _size_row(kf: KalmanFilter, size: float, params: KalmanParams) -> tuple[float, float, float]:
    """The size row of the measurement for `KalmanParams.size_update`:
    ``(innovation, h_w, r)``, the innovation, the entry at `W` of the
    (linearised) measurement matrix and the noise variance."""
    sigma = max(params.size_sigma, params.size_sigma_fraction * size)
    if params.size_update == "inverse":
        return 1.0 / size - float(kf.x[W]), 1.0, (sigma / size**2) ** 2
    w = float(kf.x[W])
    # s = h(w) = 1 / w, linearised at the prediction: dh/dw = -1 / w^2.
    return size - 1.0 / w, -1.0 / w**2, sigma**2


def size_innovation(kf: KalmanFilter, size: float, params: KalmanParams) -> float:
    """Squared normalised innovation of a size measurement (px), chi-square with
    1 degree of freedom for a measurement the model explains: ``(1/s - w)^2 /
    (P_ww + R)`` for the "inverse" update, ``(s - 1/w)^2 / (P_ww / w^4 +
    sigma_s^2)`` for the "size" one (`KalmanParams.size_update`). Infinite for a
    filter whose inverse size is not positive (its size has run off to
    infinity)."""
    size = _check_size(size)
    if params.size_update == "size" and not float(kf.x[W]) > 0:
        return math.inf
    innovation, h, r = _size_row(kf, size, params)
    return innovation**2 / (h * h * float(kf.P[W, W]) + r)


def update(
    kf: KalmanFilter, x: float, y: float, size: float, params: KalmanParams, use_size: bool = True
) -> None:
    """Correct ``kf`` with the measurement ``(x, y, size)``; the position only
    when ``use_size`` is False (a size outside the gate, `size_innovation`).

    The "size" update is an extended Kalman step (`KalmanParams.size_update`):
    filterpy's linear update is given the pseudo-measurement ``h_w w + (s -
    1/w)`` for the row ``h_w = -1/w^2``, so that its innovation is ``s - 1/w``.
    """
    size = _check_size(size)
    position_r = params.position_sigma**2
    if use_size and params.size_update == "inverse":
        kf.update(np.array([x, y, 1.0 / size]), R=measurement_noise(size, params))
        return
    if use_size and not float(kf.x[W]) > 0:
        restart_size(kf, size, params)  # the size ran off to infinity: start it again
        use_size = False
    if not use_size:
        kf.update(np.array([x, y]), R=position_r * np.eye(2), H=kf.H[:2])
        return
    innovation, h, r = _size_row(kf, size, params)
    rows = kf.H.copy()
    rows[2, W] = h
    z = np.array([x, y, h * float(kf.x[W]) + innovation])
    kf.update(z, R=np.diag([position_r, position_r, r]), H=rows)


def restart_size(kf: KalmanFilter, size: float, params: KalmanParams) -> None:
    """Start the size and growth rate of ``kf`` again at ``size`` px, not
    growing, with a new track's prior (`new_filter`); the position and velocity
    and their covariance are kept, their correlation with the size dropped."""
    size = _check_size(size)
    kf.x[W], kf.x[DW] = 1.0 / size, 0.0
    kf.P[[W, DW], :] = 0.0
    kf.P[:, [W, DW]] = 0.0
    kf.P[W, W], kf.P[DW, DW] = _size_prior(size, params)


def innovation_distance(
    kf: KalmanFilter, measurements: np.ndarray, params: KalmanParams
) -> np.ndarray:
    """Squared Mahalanobis distances of the ``(N, 2)`` or ``(N, 3)`` measurements
    (``x, y[, s]``) to the predicted position of ``kf`` (``(N,)``): position only,
    since the size of a target seen by two sources differs more than its place."""
    cov = kf.P[:2, :2] + params.position_sigma**2 * np.eye(2)
    d = measurements[:, :2] - kf.x[:2]
    return np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)


def size(kf: KalmanFilter) -> float:
    """Estimated size ``s = 1 / w``, px (``inf`` if ``w <= 0``)."""
    w = float(kf.x[W])
    return 1.0 / w if w > 0 else math.inf


def growth_rate(kf: KalmanFilter) -> float:
    """Estimated ``ds/dt = -(dw/dt) / w^2``, px/s (0 if ``w <= 0``)."""
    w = float(kf.x[W])
    return -float(kf.x[DW]) / w**2 if w > 0 else 0.0


def looming(kf: KalmanFilter) -> float:
    """Estimated growth rate ``(ds/dt) / s = -(dw/dt) / w``, 1/s (the inverse time
    to contact)."""
    w = float(kf.x[W])
    return -float(kf.x[DW]) / w if w > 0 else 0.0


def significant_looming(kf: KalmanFilter, sigmas: float) -> float:
    """``max(0, -(dw/dt) - sigmas * std(dw/dt)) / w``, 1/s: the growth rate the
    filter is sure of at ``sigmas`` standard deviations (0 for a target of
    constant size, or one too new to tell)."""
    w = float(kf.x[W])
    if w <= 0:
        return 0.0
    sure = -float(kf.x[DW]) - sigmas * math.sqrt(max(float(kf.P[DW, DW]), 0.0))
    return max(0.0, sure) / w


def time_to_contact(kf: KalmanFilter) -> float:
    """``s / (ds/dt) = w / -(dw/dt)``, seconds; ``inf`` for a target not growing."""
    rate = looming(kf)
    return 1.0 / rate if rate > 0 else math.inf
