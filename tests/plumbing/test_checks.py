"""`plumbing.checks.check_fields`: the first failed check raises, naming class, field,
rule and value; passing checks raise nothing."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from detectors.pfsaa.particles import FilterParams
from plumbing.checks import check_fields


@dataclass(frozen=True)
class _Params:
    low: float = 1.0
    high: float = 2.0


def test_passing_checks_raise_nothing() -> None:
    p = _Params()
    check_fields(p, [("low", p.low > 0, "> 0"), ("high", p.high >= p.low, ">= low")])


def test_first_failure_is_reported() -> None:
    p = _Params(low=-1.0, high=-2.0)
    with pytest.raises(ValueError, match=r"^_Params: field 'low' must be > 0, got -1\.0$"):
        check_fields(p, [("low", p.low > 0, "> 0"), ("high", p.high >= p.low, ">= low")])


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: FilterParams(n_particles=0), "FilterParams: field 'n_particles'"),
    ],
)
def test_parameter_classes_use_it(make, message) -> None:
    with pytest.raises(ValueError, match=message):
        make()
