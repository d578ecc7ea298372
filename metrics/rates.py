"""Rates of rare events per hour of footage, with exact Poisson intervals.

A false-alarm rate measured on a finite amount of footage is a Poisson count
divided by the exposure. Garwood's (1936) exact central interval for a Poisson
mean ``mu`` after observing ``k`` events is

    mu_low  = chi2.ppf(alpha / 2, 2 k) / 2            (0 for k = 0)
    mu_high = chi2.ppf(1 - alpha / 2, 2 k + 2) / 2

so that "0 false alarms in 1 h" reads as "fewer than 3.69 per hour" at 95 %,
not as 0. The chi-squared quantiles are computed as gamma quantiles
(``chi2(2k) / 2`` is ``gamma(k)``), which is the same distribution; the tests
check the identity against `scipy.stats.chi2`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import gamma


def garwood_interval(
    count: int | np.ndarray, confidence: float = 0.95
) -> tuple[np.ndarray, np.ndarray]:
    """Exact (Garwood) central confidence interval of a Poisson mean.

    Parameters
    ----------
    count : int or (N,) array of int
        Observed events, >= 0.
    confidence : float
        Two-sided level in (0, 1), default 0.95.

    Returns
    -------
    low, high : ndarray (shape of ``count``)
        Bounds of the Poisson mean (events, not per hour).

    Raises
    ------
    ValueError
        A negative or non-integer count, or a confidence outside (0, 1).
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    k = np.asarray(count)
    if k.dtype.kind not in "iu" and not (
        k.dtype.kind == "f" and np.all(np.isfinite(k)) and np.all(k == np.round(k))
    ):
        raise ValueError(f"count must be whole numbers of events, got {count!r}")
    if np.any(k < 0):
        raise ValueError(f"count must be >= 0, got {count!r}")
    k = k.astype(float)
    alpha = 1.0 - confidence
    with np.errstate(invalid="ignore"):
        low = np.where(k > 0, gamma.ppf(alpha / 2, np.maximum(k, 1.0)), 0.0)
    high = gamma.ppf(1.0 - alpha / 2, k + 1.0)
    return np.asarray(low, float), np.asarray(high, float)


def rate_per_hour(count: int, hours: float, confidence: float = 0.95) -> tuple[float, float, float]:
    """Events per hour and its Garwood interval.

    Parameters
    ----------
    count : int
        Observed events.
    hours : float
        Exposure, hours (> 0).
    confidence : float
        Level of the interval.

    Returns
    -------
    rate, low, high : float
        ``count / hours`` and the interval's bounds, per hour.

    Raises
    ------
    ValueError
        ``hours`` not a positive finite number (no footage: a rate is undefined).

    Examples
    --------
    >>> rate, low, high = rate_per_hour(0, 1.0)
    >>> (rate, low, round(high, 2))
    (0.0, 0.0, 3.69)
    """
    if not (isinstance(hours, int | float) and math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours of footage must be a finite number > 0, got {hours!r}")
    low, high = garwood_interval(count, confidence)
    return count / hours, float(low) / hours, float(high) / hours


def format_rate(count: int, hours: float, confidence: float = 0.95) -> str:
    """``"< 3.7/h (0 in 1 h)"`` for no events, ``"2/h [0.24, 7.2] (2 in 1 h)"``
    otherwise: how a false-alarm rate is written in the DAA tables."""
    rate, low, high = rate_per_hour(count, hours, confidence)
    if count == 0:
        return f"< {high:.2g}/h (0 in {hours:.3g} h)"
    return f"{rate:.3g}/h [{low:.2g}, {high:.2g}] ({count} in {hours:.3g} h)"
