"""Threshold calibration: the test statistic on target-free footage and its tail.

A track-before-detect threshold is set for a false alarm rate (Lai et al. 2011
and the later system operating characteristic curves of Lai et al., DICTA 2011,
which calibrate on "supporting non-target flight data" and trade detection
range against false alarms per hour). Here the false alarm rate is the fraction
of frames, after a burn-in, on which the largest statistic of the bank exceeds
the threshold while the frames hold no target. `false_alarm_threshold` is the
``1 - rate`` quantile of the statistic pooled over such runs. Two sources of
target-free frames:

- `noise_frames`: flat gray with Gaussian sensor noise, the featureless sky;
  ``python -m experiments bench tbd-calib`` prints the thresholds for it
  (`NOISE_THRESHOLDS`);
- any target-free `Sequence` (`sequence_traces`), e.g. the flight simulator's
  intruder-free ``none`` encounters over sea, mountains and cloud, which carry
  the clutter (sun glint, terrain texture, ridges, cloud edges) the filters
  meet in the airprox grid; ``python -m experiments bench tbd-calib-sim`` prints
  the figures behind the detectors' default thresholds (see ``README.md``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator

import cv2
import numpy as np

from datasets.model import Camera, Frame, Sequence

#: Thresholds of the default parameters (but the threshold) for a false alarm
#: rate of 1e-3 per frame on featureless noisy sky: the pooled 1 - 1e-3
#: quantiles of ``python -m experiments bench tbd-calib`` (noise of 2, 4 and 8
#: gray levels, 640x480 and 1280x720: 0.425 and 0.391; 0.343 for cmo-viterbi with
#: its 7 px element, the default since 2026-12-18), rounded up. The detectors' own
#: defaults are calibrated on the simulator's cluttered footage and are far higher.
NOISE_THRESHOLDS: dict[str, float] = {"cmo-hmm": 0.5, "cmo-viterbi": 0.4}


def noise_frames(
    width: int, height: int, n_frames: int, sigma: float, *, level: float = 128.0, seed: int = 0
) -> Iterator[Frame]:
    """Target-free frames: gray ``level`` plus Gaussian noise, rounded to uint8.

    Parameters
    ----------
    width, height : int
        Frame size in pixels.
    n_frames : int
        Number of frames (streamed, never all in memory).
    sigma : float
        Noise standard deviation in gray levels, >= 0.
    level : float
        Mean gray level.
    seed : int
        Seeds the noise.

    Yields
    ------
    Frame
        BGR frames at 15 fps.
    """
    if sigma < 0:
        raise ValueError(f"sigma must be >= 0, got {sigma!r}")
    rng = np.random.default_rng(seed)
    for k in range(n_frames):
        gray = rng.normal(level, sigma, (height, width)).astype(np.float32)
        gray = np.clip(np.rint(gray), 0, 255).astype(np.uint8)
        yield Frame(k, k / 15.0, cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR))


def statistic_trace(detector: object, camera: Camera, frames: Iterable[Frame]) -> np.ndarray:
    """The largest test statistic of ``detector`` on every frame.

    ``detector`` is a `detectors.tbd` detector (it has a ``statistic``
    attribute); it is reset for ``camera`` first.
    """
    detector.reset(camera)
    out = []
    for frame in frames:
        detector.process(frame)
        out.append(detector.statistic)
    return np.asarray(out, dtype=np.float64)


def sequence_traces(
    make_detector: Callable[[], object], sequences: Iterable[Sequence]
) -> list[np.ndarray]:
    """`statistic_trace` of a fresh detector on each of ``sequences``.

    Parameters
    ----------
    make_detector : callable
        Returns a new `detectors.tbd` detector (give it a threshold it never
        reaches if only the statistic is wanted: detections cost time).
    sequences : iterable of Sequence
        Target-free sequences (their truth is not read).

    Returns
    -------
    list of (n,) ndarray
        One trace per sequence, for `false_alarm_threshold` and `false_alarm_rate`.
    """
    return [statistic_trace(make_detector(), s.camera, s.frames()) for s in sequences]


def false_alarm_threshold(
    traces: Iterable[np.ndarray], false_alarm_rate: float, burn_in: int
) -> float:
    """The threshold exceeded on a fraction ``false_alarm_rate`` of noise frames.

    Parameters
    ----------
    traces : iterable of (n,) ndarray
        `statistic_trace` outputs on target-free sequences.
    false_alarm_rate : float
        Wanted fraction of frames with a detection, in (0, 1).
    burn_in : int
        Frames dropped from the start of each trace (the statistic starts at 0
        and needs about ``1 / (1 - beta)`` frames to reach its noise level).

    Returns
    -------
    float
        The ``1 - false_alarm_rate`` quantile (``"higher"`` interpolation: a
        value that occurs in the data) of the pooled statistics.

    Raises
    ------
    ValueError
        If the rate is out of range, or fewer than ``1 / false_alarm_rate``
        frames remain after the burn-in (the quantile would be the maximum,
        extrapolated).
    """
    if not 0 < false_alarm_rate < 1:
        raise ValueError(f"false_alarm_rate must be in (0, 1), got {false_alarm_rate!r}")
    if burn_in < 0:
        raise ValueError(f"burn_in must be >= 0, got {burn_in!r}")
    pooled = np.concatenate([np.asarray(t, dtype=np.float64)[burn_in:] for t in traces])
    needed = math.ceil(1.0 / false_alarm_rate)
    if pooled.size < needed:
        raise ValueError(
            f"a false alarm rate of {false_alarm_rate:g} needs at least {needed} frames after "
            f"the burn-in, got {pooled.size}"
        )
    return float(np.quantile(pooled, 1.0 - false_alarm_rate, method="higher"))


def false_alarm_rate(traces: Iterable[np.ndarray], threshold: float, burn_in: int) -> float:
    """Fraction of the frames after ``burn_in`` whose statistic exceeds ``threshold``."""
    pooled = np.concatenate([np.asarray(t, dtype=np.float64)[burn_in:] for t in traces])
    if pooled.size == 0:
        raise ValueError("no frames left after the burn-in")
    return float(np.mean(pooled > threshold))
