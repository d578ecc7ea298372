"""The ownship's attitude disturbance: airframe turbulence plus engine vibration.

The camera is hard-mounted on the airframe, so the aircraft's small attitude
disturbances are the camera's jitter (after Lai et al. 2011, the
paper's ref. [55], whose camera shook with the aircraft). Per axis (roll,
pitch, yaw of the body) the disturbance is the sum of two independent
stationary processes with a stated one-sided power spectral density:

* **airframe motion** (turbulence, pilot and autopilot corrections): a
  first-order Gauss-Markov (Ornstein-Uhlenbeck) process of RMS ``sigma_a`` and
  corner frequency ``f_c``, ``S_a(f) = 4 sigma_a^2 tau / (1 + (2 pi f tau)^2)``
  with ``tau = 1 / (2 pi f_c)`` (rad^2/Hz, one-sided);
* **engine vibration**: a sinusoid of RMS ``sigma_v`` at ``f_v`` (the
  propeller's blade-pass frequency) with a random phase per axis, a spectral
  line of power ``sigma_v^2`` at ``f_v``.

The process is continuous in time (the airframe part is generated exactly on a
grid `OVERSAMPLE` times finer than the frame rate and interpolated linearly;
the vibration is evaluated in closed form), so the attitude exists inside an
exposure as well as at the frame instants: sampling it at the frame rate
aliases a vibration above the Nyquist frequency ``fps / 2``, and the motion
blur of a finite exposure smears it (`datasets.sim.blur`). A vibration above
Nyquist without exposure is an error: the frames would show a slow wobble that
does not exist.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from plumbing.params import param, validate

#: Fine-grid samples of the airframe process per frame interval.
OVERSAMPLE = 32


@dataclass(frozen=True)
class JitterParams:
    """Spectrum of the ownship's attitude disturbance (see the module docstring).

    Default: off (the paper's simulator flies perfectly steadily).

    Attributes
    ----------
    airframe_deg_rms : float
        RMS of the airframe motion per axis, degrees; default 0.
    airframe_corner_hz : float
        Its corner frequency, Hz; default 0.5 (light-aircraft attitude response
        to turbulence, periods of seconds).
    vibration_deg_rms : float
        RMS of the engine vibration per axis, degrees; default 0.
    vibration_hz : float
        Its frequency, Hz; default 5 (below the 7.5 Hz Nyquist of 15 frames/s;
        a two-blade propeller at 2400 rpm vibrates at 80 Hz, which needs an
        exposure to smear it).
    axes : tuple of float
        Weight of roll, pitch and yaw, default (0.5, 1, 1): a camera on the
        nose rolls less than it pitches and yaws.
    """

    airframe_deg_rms: float = param(0.0, ge=0.0, le=2.0)
    airframe_corner_hz: float = param(0.5, ge=0.01, le=100.0)
    vibration_deg_rms: float = param(0.0, ge=0.0, le=2.0)
    vibration_hz: float = param(5.0, ge=0.1, le=1000.0)
    axes: tuple[float, float, float] = param((0.5, 1.0, 1.0), ge=0.0, le=1.0, each=True)

    def __post_init__(self) -> None:
        validate(self, [("axes", len(self.axes) == 3, "3 weights (roll, pitch, yaw)")])

    @property
    def enabled(self) -> bool:
        return self.airframe_deg_rms > 0 or self.vibration_deg_rms > 0

    def bound_rad(self) -> float:
        """Largest attitude offset on any axis, radians (4 sigma of the airframe
        process, where it is clipped, plus the vibration's amplitude)."""
        return math.radians(4 * self.airframe_deg_rms + math.sqrt(2) * self.vibration_deg_rms)


def airframe_psd(params: JitterParams, f: np.ndarray, weight: float = 1.0) -> np.ndarray:
    """One-sided PSD of the airframe process of an axis of ``weight``: rad^2/Hz."""
    sigma = math.radians(params.airframe_deg_rms) * weight
    tau = 1.0 / (2 * math.pi * params.airframe_corner_hz)
    return 4 * sigma**2 * tau / (1 + (2 * math.pi * np.asarray(f) * tau) ** 2)


@dataclass(frozen=True)
class AttitudeJitter:
    """One sequence's realisation: attitude offsets at any time in its span.

    Attributes
    ----------
    t0 : float
        Simulation time of the fine grid's first sample, s.
    dt : float
        Fine-grid step, s.
    airframe : (N, 3) ndarray
        Airframe offsets on the fine grid, radians (roll, pitch, yaw).
    amplitude : (3,) ndarray
        Vibration amplitude per axis, radians.
    phase : (3,) ndarray
        Vibration phase per axis, radians.
    omega : float
        Vibration angular frequency, rad/s.
    """

    t0: float
    dt: float
    airframe: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    omega: float

    def at(self, t: float | np.ndarray) -> np.ndarray:
        """Offsets (roll, pitch, yaw) at time(s) ``t``, radians: (3,) or (M, 3)."""
        t = np.asarray(t, float)
        pos = np.clip((t - self.t0) / self.dt, 0.0, len(self.airframe) - 1.0)
        i = np.minimum(pos.astype(np.int64), len(self.airframe) - 2)
        w = (pos - i)[..., None]
        air = self.airframe[i] * (1 - w) + self.airframe[i + 1] * w
        vib = self.amplitude * np.sin(self.omega * t[..., None] + self.phase)
        return air + vib


def make_jitter(
    params: JitterParams, t0: float, duration_s: float, fps: float, rng: np.random.Generator
) -> AttitudeJitter:
    """Draw the disturbance over ``[t0 - 1 frame, t0 + duration_s + 1 frame]``.

    The airframe process is the exact discretisation of the Ornstein-Uhlenbeck
    process, ``x[n+1] = a x[n] + sigma sqrt(1 - a^2) e[n]`` with
    ``a = exp(-dt / tau)``, started in its stationary distribution and clipped
    at 4 sigma (the rendering margin is bounded).
    """
    dt = 1.0 / (fps * OVERSAMPLE)
    start = t0 - 1.0 / fps
    n = math.ceil((duration_s + 2.0 / fps) / dt) + 2
    weights = np.asarray(params.axes, float)
    sigma = math.radians(params.airframe_deg_rms) * weights
    tau = 1.0 / (2 * math.pi * params.airframe_corner_hz)
    a = math.exp(-dt / tau)
    eps = rng.standard_normal((n, 3))
    init = rng.standard_normal(3)
    unit = np.empty((n, 3))
    for axis in range(3):
        unit[:, axis], _ = lfilter(
            [math.sqrt(1 - a * a)], [1.0, -a], eps[:, axis], zi=[a * init[axis]]
        )
    airframe = np.clip(unit, -4, 4) * sigma
    amplitude = math.radians(params.vibration_deg_rms) * math.sqrt(2) * weights
    phase = rng.uniform(0, 2 * math.pi, 3)
    return AttitudeJitter(start, dt, airframe, amplitude, phase, 2 * math.pi * params.vibration_hz)
