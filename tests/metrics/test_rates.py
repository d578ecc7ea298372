"""Garwood intervals against scipy's chi-squared quantiles."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.stats import chi2, poisson

from metrics.rates import format_rate, garwood_interval, rate_per_hour


@pytest.mark.parametrize("k", [0, 1, 2, 5, 17, 300])
@pytest.mark.parametrize("confidence", [0.9, 0.95, 0.99])
def test_garwood_matches_chi_squared_quantiles(k, confidence):
    alpha = 1 - confidence
    low, high = garwood_interval(k, confidence)
    expected_low = 0.0 if k == 0 else chi2.ppf(alpha / 2, 2 * k) / 2
    assert float(low) == pytest.approx(expected_low, rel=1e-10, abs=1e-12)
    assert float(high) == pytest.approx(chi2.ppf(1 - alpha / 2, 2 * k + 2) / 2, rel=1e-10)


def test_zero_in_one_hour_reads_as_less_than_3_7():
    rate, low, high = rate_per_hour(0, 1.0)
    assert (rate, low) == (0.0, 0.0)
    assert high == pytest.approx(3.689, abs=1e-3)
    assert format_rate(0, 1.0).startswith("< 3.7/h")


@given(st.integers(1, 500))
def test_bounds_have_the_exact_tail_probabilities(k):
    low, high = garwood_interval(k, 0.95)
    # P(X >= k | low) = 2.5 % and P(X <= k | high) = 2.5 %: the definition.
    assert poisson.sf(k - 1, float(low)) == pytest.approx(0.025, rel=1e-6)
    assert poisson.cdf(k, float(high)) == pytest.approx(0.025, rel=1e-6)


def test_vectorised_counts():
    low, high = garwood_interval(np.array([0, 3]))
    assert low.shape == high.shape == (2,)
    assert low[0] == 0.0 and high[1] > 3


@pytest.mark.parametrize("count", [-1, 1.5])
def test_bad_counts(count):
    with pytest.raises(ValueError, match="count"):
        garwood_interval(count)


def test_bad_confidence_and_no_footage():
    with pytest.raises(ValueError, match="confidence"):
        garwood_interval(1, 1.0)
    with pytest.raises(ValueError, match="hours of footage"):
        rate_per_hour(0, 0.0)
