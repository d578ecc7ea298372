"""The robust noise level of a difference image, shared by the detectors.

``sigma = 1.4826 * median(|d|)`` of deviations ``d`` about their centre (Huber's
MAD scale estimate: for Gaussian noise the median of ``|d|`` is 0.6745 sigma).

Why not `scipy.stats.median_abs_deviation(scale="normal")`: it always centres on
the median and scales by the exact ``1 / 0.67449 = 1.4826022...``, while the
detectors' thresholds were tuned with the constant 1.4826, and two callers take
deviations about a centre of their own (fusion: zero, for an absolute difference;
pf-saa's silhouette ring: a per-row background). Measured (2026-12-17) with scipy's
function in `robust_sigma`, `run all --quick --no-daa --jobs 1` on the three
same-altitude sequences of ocean-clear and of mountains-clouds, all nine detectors:
pf-saa's detections change on mountains-clouds close-in (25 of its 36 boxes), the
other 53 detector runs are equal. So the constant and the caller's centre stay.

>>> robust_sigma(np.array([-2.0, -1.0, 0.0, 1.0, 2.0]))
1.4826
"""

from __future__ import annotations

import numpy as np

#: Median absolute deviation to Gaussian standard deviation, as the detectors' thresholds
#: were tuned with (1 / Phi^-1(3/4) = 1.4826022..., rounded).
MAD_TO_SIGMA = 1.4826


def robust_sigma(deviations: np.ndarray) -> float:
    """``MAD_TO_SIGMA * median(|deviations|)``: the Gaussian-equivalent standard
    deviation of ``deviations`` (any shape), which are already taken about their
    centre (an absolute difference image, or values minus their median)."""
    return MAD_TO_SIGMA * float(np.median(np.abs(deviations)))
