"""Filter banks: several HMM or Viterbi filters on the same measurements, with
their test statistics.

Lai, Mejias and Ford (2011) run a bank of filters that differ only in
their transition patch (one direction sector each, see `transitions`) and judge
each by its normalising constants. Their test statistic smooths ``log(1 / N_k)``
with an exponential forgetting factor ``beta``:

    l_k = beta l_{k-1} + (1 - beta) log(1 / N_k),    l_0 = 0,

and a target is declared when ``max_m l_k^m`` exceeds a threshold, at the
arg-max of that filter's state map. `forget` is that recursion. For the HMM
filter ``log(1 / N_k)`` is the log predictive likelihood (ratio) of the frame;
for the Viterbi filter it is the increment of the best path's log score
(see `viterbi`).

Ego-motion: `warp` moves every filter's state map by a homography from the
previous frame to the current one before the next prediction, so that a target
keeps its state while the background slides under a moving camera.
"""

from __future__ import annotations

import cv2
import numpy as np

from detectors.tbd import reductions
from detectors.tbd.hmm import hmm_step, prediction_kernel
from detectors.tbd.viterbi import Method, grouped_masks, log_patch, viterbi_step


def forget(previous: np.ndarray, increment: np.ndarray, forgetting: float) -> np.ndarray:
    """``beta l_{k-1} + (1 - beta) log(1 / N_k)``, element-wise over the bank.

    Examples
    --------
    >>> forget(np.array([0.0]), np.array([1.0]), 0.9)
    array([0.1])
    """
    return forgetting * previous + (1.0 - forgetting) * increment


def _shifts(shifts: tuple[tuple[int, int], ...] | None, n: int) -> list[tuple[int, int]]:
    """Per-filter translations, ``(0, 0)`` for all by default; one per patch."""
    if shifts is None:
        return [(0, 0)] * n
    out = [(int(dx), int(dy)) for dx, dy in shifts]
    if len(out) != n:
        raise ValueError(f"got {len(out)} shifts for {n} patches: give one per filter")
    return out


class HmmFilterBank:
    """A bank of HMM filters over the pixel grid (see `hmm`).

    Parameters
    ----------
    patches : sequence of (k, k) ndarray
        One transition patch per filter.
    jump : float
        Uniform jump probability per frame, in (0, 1).
    forgetting : float
        Forgetting factor ``beta`` of the test statistic, in [0, 1).
    shape : (int, int)
        Image ``(height, width)``.
    shifts : sequence of (int, int), optional
        Per filter, the translation ``(dx, dy)`` applied before its patch (the
        fast filters' velocities, `transitions.velocity_filters`); default none.

    Attributes
    ----------
    maps : list of (H, W) ndarray of float32
        Each filter's state probabilities (uniform at the start).
    statistic : (M,) ndarray of float64
        Each filter's test statistic ``l_k``.
    increment : (M,) ndarray of float64
        The last ``log(1 / N_k)`` of each filter.
    """

    def __init__(
        self,
        patches: tuple[np.ndarray, ...],
        jump: float,
        forgetting: float,
        shape: tuple[int, int],
        shifts: tuple[tuple[int, int], ...] | None = None,
    ) -> None:
        self.kernels = [prediction_kernel(p) for p in patches]
        self.shifts = _shifts(shifts, len(patches))
        self.jump = jump
        self.forgetting = forgetting
        self.shape = shape
        uniform = np.full(shape, 1.0 / (shape[0] * shape[1]), np.float32)
        self.maps = [uniform.copy() for _ in patches]
        self.statistic = np.zeros(len(patches))
        self.increment = np.zeros(len(patches))

    def step(self, likelihood: np.ndarray) -> np.ndarray:
        """Filter one frame's likelihoods ``b``; return the new statistics."""
        for m, (kernel, shift) in enumerate(zip(self.kernels, self.shifts)):
            self.maps[m], self.increment[m] = hmm_step(
                self.maps[m], likelihood, kernel, self.jump, shift
            )
        self.statistic = forget(self.statistic, self.increment, self.forgetting)
        return self.statistic

    def log_relative(self, m: int, row: int, col: int) -> float:
        """``log(alpha^i / max alpha)`` of filter ``m`` at a pixel (0 at its peak)."""
        values = self.maps[m]
        return float(np.log(max(values[row, col], 1e-38) / values.max()))

    def warp(self, homography: np.ndarray) -> None:
        """Move every state map by ``homography`` (previous to current frame).

        Probability carried outside the image is dropped and the map
        renormalised; pixels with no source start at 0 (the ``jump`` of the next
        prediction gives them a small probability again).
        """
        height, width = self.shape
        for m, values in enumerate(self.maps):
            warped = cv2.warpPerspective(
                values,
                homography,
                (width, height),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=0.0,
            )
            total = reductions.total(warped)
            if total > 0:
                warped *= np.float32(1.0 / total)
                self.maps[m] = warped
            else:  # everything left the image: start afresh
                self.maps[m] = np.full_like(values, 1.0 / values.size)


class ViterbiFilterBank:
    """A bank of Viterbi (max-product) filters over the pixel grid (see `viterbi`).

    Parameters are those of `HmmFilterBank`, plus ``method``, the max-product
    implementation (`viterbi.METHODS`), before ``shifts``.

    Attributes
    ----------
    maps : list of (H, W) ndarray of float32
        Each filter's log path scores ``log delta``, maximum 0 (0 everywhere at
        the start).
    statistic, increment : (M,) ndarray of float64
        As in `HmmFilterBank`.
    """

    def __init__(
        self,
        patches: tuple[np.ndarray, ...],
        jump: float,
        forgetting: float,
        shape: tuple[int, int],
        method: Method = "grouped",
        shifts: tuple[tuple[int, int], ...] | None = None,
    ) -> None:
        self.log_patches = [log_patch(p, jump) for p in patches]
        self.shifts = _shifts(shifts, len(patches))
        self.masks = [grouped_masks(lt) for lt in self.log_patches]
        self.log_floor = float(np.log(jump / (shape[0] * shape[1])))
        self.method = method
        self.forgetting = forgetting
        self.shape = shape
        self.maps = [np.zeros(shape, np.float32) for _ in patches]
        self.statistic = np.zeros(len(patches))
        self.increment = np.zeros(len(patches))

    def step(self, log_likelihood: np.ndarray) -> np.ndarray:
        """Filter one frame's log likelihoods ``log b``; return the new statistics."""
        for m, (lt, masks, shift) in enumerate(zip(self.log_patches, self.masks, self.shifts)):
            self.maps[m], self.increment[m] = viterbi_step(
                self.maps[m], log_likelihood, lt, self.log_floor, self.method, masks, shift
            )
        self.statistic = forget(self.statistic, self.increment, self.forgetting)
        return self.statistic

    def log_relative(self, m: int, row: int, col: int) -> float:
        """``log(delta^i / max delta)`` of filter ``m`` at a pixel (0 at its peak)."""
        return float(self.maps[m][row, col])

    def warp(self, homography: np.ndarray) -> None:
        """Move every score map by ``homography`` (previous to current frame).

        Log scores are interpolated bilinearly (a geometric mean of the
        neighbours' scores); pixels with no source get the jump floor.
        """
        height, width = self.shape
        for m, values in enumerate(self.maps):
            warped = cv2.warpPerspective(
                values,
                homography,
                (width, height),
                flags=cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_CONSTANT,
                borderValue=self.log_floor,
            )
            warped -= warped.max()
            self.maps[m] = warped
