"""The ownship's rate gyro: body angular rates with white noise and a bias.

A strapdown MEMS gyro reports, per frame, the mean body angular rate over the
frame interval (its integrated delta angle divided by the interval; what an
IMU synchronised to the camera logs). The true value is exact: the rotation
vector of ``R_wb(t_{k-1})^T R_wb(t_k)`` over ``dt``, from the same attitude
the renderer uses. The error model is the standard one (IEEE Std 952 angle
random walk plus a constant bias): a bias drawn once per sequence,
``N(0, bias_dps^2)`` per axis, plus white noise of density
``noise_dps_rt_hz``, whose mean over ``dt`` has the std
``noise_dps_rt_hz / sqrt(dt)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from plumbing.params import param, validate


@dataclass(frozen=True)
class GyroParams:
    """Rate-gyro errors (defaults: a consumer MEMS IMU such as the Bosch BMI088,
    noise density 0.014 deg/s/sqrt(Hz), and a calibrated turn-on bias of
    0.1 deg/s).

    Attributes
    ----------
    noise_dps_rt_hz : float
        White rate-noise density, deg/s/sqrt(Hz).
    bias_dps : float
        Std of the constant per-sequence bias per axis, deg/s.
    """

    noise_dps_rt_hz: float = param(0.014, ge=0.0, le=10.0)
    bias_dps: float = param(0.1, ge=0.0, le=100.0)

    def __post_init__(self) -> None:
        validate(self)


def true_rates(r_wb: np.ndarray, dt: float) -> np.ndarray:
    """Mean body angular rate over each interval: (N, 3) rad/s from (N + 1, 3, 3)
    world-from-body rotations ``dt`` seconds apart (body axes: x forward, y
    left, z up)."""
    rel = np.einsum("nji,njk->nik", r_wb[:-1], r_wb[1:])  # R_{k-1}^T R_k
    return Rotation.from_matrix(rel).as_rotvec() / dt


def gyro_rates(
    params: GyroParams, r_wb: np.ndarray, dt: float, rng: np.random.Generator
) -> np.ndarray:
    """Gyro readings per frame: true rates plus bias plus noise, rad/s (N, 3).

    Parameters
    ----------
    r_wb : (N + 1, 3, 3) ndarray
        Body attitude one interval before the first frame, then at every frame.
    dt : float
        Frame interval, s.
    """
    bias = np.radians(params.bias_dps) * rng.standard_normal(3)
    sigma = math.radians(params.noise_dps_rt_hz) / math.sqrt(dt)
    noise = sigma * rng.standard_normal((len(r_wb) - 1, 3))
    return true_rates(r_wb, dt) + bias + noise


def integrate(r0: np.ndarray, rates: np.ndarray, dt: float) -> np.ndarray:
    """Attitudes from integrating body rates (rad/s, (N, 3)) from ``r0``:
    (N + 1, 3, 3), ``R_k = R_{k-1} exp([w_k dt]x)``."""
    out = [np.asarray(r0, float)]
    steps = Rotation.from_rotvec(np.asarray(rates) * dt).as_matrix()
    for step in steps:
        out.append(out[-1] @ step)
    return np.stack(out)
