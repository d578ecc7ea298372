from dataclasses import dataclass, field
from typing import Literal

import pytest
from hypothesis import given
from hypothesis import strategies as st

from plumbing.params import (
    ParamError,
    check_params_class,
    make_params,
    params_hash,
    params_to_dict,
)


@dataclass(frozen=True)
class Inner:
    size: int = 3
    shape: Literal["rect", "ellipse"] = "rect"


@dataclass(frozen=True)
class Outer:
    threshold: float = 0.5
    enabled: bool = True
    name: str = "x"
    window: tuple[int, int] = (5, 5)
    levels: tuple[float, ...] = (1.0, 2.0)
    limit: int | None = None
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self):
        if self.threshold < 0:
            raise ValueError(f"threshold must be >= 0, got {self.threshold}")


def test_overrides_are_converted_to_the_field_types():
    p = make_params(
        Outer,
        {
            "threshold": 2,
            "window": [7, 9],
            "levels": [1, 2, 3],
            "limit": 4,
            "inner": {"shape": "ellipse"},
        },
        where="test",
    )
    assert p.threshold == 2.0 and isinstance(p.threshold, float)
    assert p.window == (7, 9) and p.levels == (1.0, 2.0, 3.0) and p.limit == 4
    assert p.inner == Inner(size=3, shape="ellipse")
    assert make_params(Outer, None, where="test") == Outer()


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ParamError) as info:
        make_params(Outer, {"treshold": 1.0}, where="detector 'x'")
    message = str(info.value)
    assert "detector 'x'" in message and "'treshold'" in message
    assert "threshold" in message and "window" in message


def test_unknown_nested_name_names_the_path():
    with pytest.raises(ParamError, match=r"test\.inner: unknown parameter 'colour'"):
        make_params(Outer, {"inner": {"colour": 1}}, where="test")


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        ({"threshold": "high"}, "expected a number"),
        ({"threshold": True}, "expected a number"),
        ({"threshold": float("nan")}, "finite"),
        ({"enabled": 1}, "true or false"),
        ({"name": 3}, "expected a string"),
        ({"window": [1, 2, 3]}, "expected 2 values"),
        ({"window": 5}, "expected a list"),
        ({"levels": ["a"]}, r"levels'\[0\]: expected a number"),
        ({"limit": 2.5}, "expected an integer"),
        ({"inner": {"shape": "round"}}, "'round' is not one of 'rect', 'ellipse'"),
        ({"inner": 3}, "expected a table"),
    ],
)
def test_wrong_types_name_the_field(overrides, fragment):
    with pytest.raises(ParamError, match=fragment):
        make_params(Outer, overrides, where="test")


def test_range_checks_of_the_dataclass_are_reported_as_param_errors():
    with pytest.raises(ParamError, match="test: threshold must be >= 0"):
        make_params(Outer, {"threshold": -1}, where="test")


def test_params_class_must_be_frozen_and_defaulted():
    @dataclass
    class Mutable:
        a: int = 1

    @dataclass(frozen=True)
    class NoDefault:
        a: int

    with pytest.raises(TypeError, match="frozen"):
        check_params_class(Mutable, "x")
    with pytest.raises(TypeError, match=r"without a default: \['a'\]"):
        check_params_class(NoDefault, "x")
    with pytest.raises(TypeError, match="dataclass"):
        check_params_class(None, "x")


@given(st.floats(0, 1e6), st.integers(1, 99), st.booleans())
def test_hash_is_a_function_of_the_values(threshold, size, enabled):
    a = Outer(threshold=threshold, enabled=enabled, inner=Inner(size=size))
    b = make_params(Outer, params_to_dict(a), where="roundtrip")
    assert b == a
    assert params_hash(a) == params_hash(b)
    assert params_hash(a) != params_hash(Outer(threshold=threshold + 1.0, inner=Inner(size=size)))
