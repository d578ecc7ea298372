"""Temporal average of the grid's flow as the FOE's input (an ablation, not the paper's).

The paper estimates the FOE of every frame from that frame's vectors; so does the
detector by default (``foe.smoothing_s = 0``). On the simulator's frames most of
the background moves well under a pixel per frame (at 15 fps, 1000 ft), where
Farnebäck's direction error on CMO frames is about 13 degrees (the README,
interpretation 6), and the per-frame FOE wanders by 10-30 px. The ownship flies
straight, so the FOE stays put from frame to frame, and for a translating camera
the flow at a fixed pixel points away from the FOE whatever the depth of what the
pixel sees: averaging each grid cell's flow over the last ``smoothing_s`` seconds
keeps the background vectors radial while dividing their noise by about
``sqrt((2 - a) / a)`` (``a`` the weight of a frame: 5.4 for 1 s at 15 fps). With
``foe.smoothing_s = 1`` the FOE is estimated from the averaged field (the
candidates are still the frame's own vectors).

Measured on the quick simulator profile, seed 1 (README, "FOE temporal average"):
the median FOE error after the first second falls from 14-15 px to 6-7 px on the
clear ocean and mountains sequences without an intruder, but the pooled F-score
falls too (more accurate FOE: more head-on and close-in intruders conform), which
is why it is off by default.
"""

from __future__ import annotations

import math

import numpy as np


def smoothing_weight(time_constant_s: float, fps: float) -> float:
    """Weight of a new frame in an exponential average with this time constant.

    Parameters
    ----------
    time_constant_s : float
        Seconds, finite and >= 0.
    fps : float
        Frames per second, > 0.

    Returns
    -------
    float
        ``1 - exp(-1 / (time_constant_s * fps))``: a frame's weight falls to
        ``1/e`` after ``time_constant_s`` seconds. 1 (no averaging) for a time
        constant of 0.
    """
    if not 0.0 <= time_constant_s < math.inf:
        raise ValueError(f"time_constant_s must be finite and >= 0 s, got {time_constant_s}")
    if not 0.0 < fps < math.inf:
        raise ValueError(f"fps must be finite and > 0, got {fps}")
    if time_constant_s == 0:
        return 1.0
    return 1.0 - math.exp(-1.0 / (time_constant_s * fps))


class FlowAverage:
    """Exponential moving average of the cell flow, started as a running mean.

    Hand-written: an exponential average is one line, but none of numpy, scipy
    or OpenCV keeps one over a stream of frames with a running-mean start.

    Parameters
    ----------
    weight : float
        Weight of a new frame, in (0, 1] (`smoothing_weight`). The first ``1 /
        weight`` frames are averaged with equal weights (frame ``n`` gets
        ``max(weight, 1 / n)``), so the average does not start from zero or from
        one frame's noise alone.
    """

    def __init__(self, weight: float) -> None:
        if not 0.0 < weight <= 1.0:
            raise ValueError(f"FlowAverage weight must be in (0, 1], got {weight}")
        self.weight = weight
        self.mean: np.ndarray | None = None
        self.count = 0

    def reset(self) -> None:
        """Forget every frame: the next `update` starts a new average."""
        self.mean, self.count = None, 0

    def update(self, cells: np.ndarray) -> np.ndarray:
        """Add a frame's cell flow; return the new average.

        Parameters
        ----------
        cells : (n_cells, 2) ndarray
            ``dx, dy`` of each grid cell, px/frame (`vectors.cell_flow`). Another
            number of cells than the previous frame's (the image size changed)
            restarts the average.

        Returns
        -------
        (n_cells, 2) ndarray of float64
            The average (a copy).
        """
        cells = np.asarray(cells, dtype=np.float64)
        if cells.ndim != 2 or cells.shape[1] != 2:
            raise ValueError(f"cells must be an (n_cells, 2) array of dx, dy, got {cells.shape}")
        if self.mean is None or self.mean.shape != cells.shape:
            self.reset()
        self.count += 1
        if self.mean is None:
            self.mean = cells.copy()
        else:
            self.mean += max(self.weight, 1.0 / self.count) * (cells - self.mean)
        return self.mean.copy()
