"""`plumbing.params.param` / `validate`: declared constraints, one message format."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import pytest

from plumbing.params import Constraint, ParamError, param, search_space, validate


@dataclass(frozen=True)
class Example:
    rate: float = param(0.5, gt=0, lt=1)
    levels: int = param(3, integer=True, ge=1)
    poly_n: int = param(5, choices=(5, 7))
    sizes: tuple[int, ...] = param((3, 5), integer=True, ge=1, each=True)
    limit: float | None = param(None, gt=0, allow_none=True)
    low: float = param(1.0, ge=0, finite=True)
    high: float = param(2.0, ge=0)

    def __post_init__(self) -> None:
        validate(self, [("high", lambda: self.high > self.low, "> low")])


def test_defaults_are_valid() -> None:
    Example()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"rate": 1.0}, "Example.rate: must be in (0, 1), got 1.0"),
        ({"rate": math.nan}, "Example.rate: must be in (0, 1), got nan"),
        ({"levels": 2.0}, "Example.levels: must be an integer >= 1, got 2.0"),
        ({"levels": True}, "Example.levels: must be an integer >= 1, got True"),
        ({"levels": 0}, "Example.levels: must be an integer >= 1, got 0"),
        ({"poly_n": 6}, "Example.poly_n: must be one of 5, 7, got 6"),
        ({"sizes": (3, 0)}, "must be a tuple whose elements are each an integer >= 1"),
        ({"limit": -1.0}, "Example.limit: must be > 0 or None, got -1.0"),
        ({"low": math.inf}, "Example.low: must be a finite number >= 0, got inf"),
        ({"low": 3.0}, "Example.high: must be > low, got 2.0"),
        ({"rate": "0.5"}, "Example.rate: must be in (0, 1), got '0.5'"),
    ],
)
def test_invalid_values_name_class_field_rule_and_value(change: dict, message: str) -> None:
    with pytest.raises(ParamError) as caught:
        replace(Example(), **change)
    assert message in str(caught.value)


def test_numpy_scalars_are_numbers() -> None:
    p = replace(Example(), levels=np.int64(4), rate=np.float32(0.25))
    assert p.levels == 4


def test_infinity_passes_a_bound_without_finite() -> None:
    assert replace(Example(), high=math.inf).high == math.inf


def test_search_space_beside_the_constraint() -> None:
    from plumbing.params import search

    @dataclass(frozen=True)
    class P:
        k: int = param(3, integer=True, ge=1, search=search(1, 5))

        def __post_init__(self) -> None:
            validate(self)

    assert search_space(P)["k"].ends() == (1, 5)


def test_rule_words() -> None:
    assert Constraint(ge=0, le=1).rule() == "in [0, 1]"
    assert Constraint(gt=0).rule() == "> 0"
    assert Constraint().rule() == "a number"
