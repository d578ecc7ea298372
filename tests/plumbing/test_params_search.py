"""Search spaces declared beside the parameters (`plumbing.params.search`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from detectors.registry import registry
from plumbing.params import (
    ParamError,
    SearchChoices,
    SearchRange,
    check_search_space,
    nest,
    parse_space,
    search,
    search_choices,
    search_space,
)

IN_TREE = ("cmo-hmm", "cmo-viterbi", "frame-diff", "pf-saa", "of-foe-dbscan", "of-foe-dbscan-fast")


# What a third-party plugin writes: plain frozen dataclasses, one nested.
@dataclass(frozen=True)
class Stage:
    radius: int = field(default=3, metadata=search(1, 9))
    mode: str = field(default="a", metadata=search_choices("a", "b"))

    def __post_init__(self) -> None:
        if self.radius < 1:
            raise ValueError(f"Stage: field 'radius' must be >= 1, got {self.radius}")
        if self.mode not in ("a", "b", "c"):
            raise ValueError(f"Stage: field 'mode' must be a, b or c, got {self.mode!r}")


@dataclass(frozen=True)
class PluginParams:
    rate: float = field(default=0.01, metadata=search(1e-4, 0.5, log=True))
    gain: float = 1.0  # not searched
    stage: Stage = field(default_factory=Stage)

    def __post_init__(self) -> None:
        if not 0 < self.rate < 1:
            raise ValueError(f"PluginParams: field 'rate' must be in (0, 1), got {self.rate}")


def test_plugin_space_with_nested_params_under_dotted_names():
    assert search_space(PluginParams) == {
        "rate": SearchRange(1e-4, 0.5, log=True),
        "stage.radius": SearchRange(1, 9),
        "stage.mode": SearchChoices(("a", "b")),
    }


def test_nest_builds_override_tables():
    assert nest({"rate": 0.1, "stage.radius": 4, "stage.mode": "b"}) == {
        "rate": 0.1,
        "stage": {"radius": 4, "mode": "b"},
    }


@pytest.mark.parametrize("name", IN_TREE)
def test_in_tree_detectors_declare_valid_spaces(name):
    params_cls = registry.get(name).Params
    space = search_space(params_cls)  # checks every range against the validators
    assert len(space) >= 4
    assert any("threshold" in k or "eps_px" in k for k in space)


def test_range_outside_valid_range_names_class_field_and_range():
    with pytest.raises(ParamError) as info:
        check_search_space(PluginParams, {"rate": SearchRange(0.1, 2.0)})
    message = str(info.value)
    assert "PluginParams" in message and "'rate'" in message and "[0.1, 2]" in message
    assert "2.0 is refused" in message


def test_nested_range_outside_valid_range():
    with pytest.raises(ParamError, match=r"PluginParams: .*'stage.radius' \[0, 5\].*0 is refused"):
        check_search_space(PluginParams, {"stage.radius": SearchRange(0, 5)})


def test_declared_range_outside_valid_range_is_refused_on_extraction():
    @dataclass(frozen=True)
    class Bad:
        p: float = field(default=0.5, metadata=search(0.5, 1.5))

        def __post_init__(self) -> None:
            if not 0 <= self.p <= 1:
                raise ValueError(f"Bad: p must be in [0, 1], got {self.p}")

    with pytest.raises(ParamError, match=r"Bad: search space of field 'p' \[0.5, 1.5\]"):
        search_space(Bad)
    assert search_space(Bad, check=False) == {"p": SearchRange(0.5, 1.5)}


def test_choice_outside_valid_values_is_refused():
    with pytest.raises(ParamError, match=r"'stage.mode' \{'a', 'z'\}.*'z' is refused"):
        check_search_space(PluginParams, {"stage.mode": SearchChoices(("a", "z"))})


def test_unknown_parameter_names_it_and_the_valid_names():
    with pytest.raises(ParamError) as info:
        check_search_space(PluginParams, {"stage.radiu": SearchRange(1, 3)})
    message = str(info.value)
    assert "unknown parameter 'stage.radiu'" in message and "valid names: mode, radius" in message
    with pytest.raises(ParamError, match="unknown parameter 'treshold'"):
        check_search_space(registry.get("frame-diff").Params, {"treshold": SearchRange(1, 3)})


def test_range_needs_numeric_field_and_integer_ends_on_int_fields():
    with pytest.raises(ParamError, match="a range needs an int or float field"):
        check_search_space(PluginParams, {"stage.mode": SearchRange(1, 3)})
    with pytest.raises(ParamError, match="an int field needs integer ends"):
        check_search_space(PluginParams, {"stage.radius": SearchRange(1.5, 3)})


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"low": 2, "high": 1}, "low must be < high"),
        ({"low": 0, "high": 1, "log": True}, "log scale needs low > 0"),
        ({"low": 0, "high": float("inf")}, "must be finite"),
    ],
)
def test_bad_ranges(kwargs, message):
    with pytest.raises(ParamError, match=message):
        SearchRange(**kwargs)


def test_bad_choices():
    with pytest.raises(ParamError, match="at least two distinct"):
        search_choices("a")
    with pytest.raises(ParamError, match="not a bool, number or string"):
        search_choices((1, 2), (3, 4))


def test_parse_space_from_a_config_table():
    space = parse_space(
        {"rate": {"low": 0.001, "high": 0.1, "log": True}, "stage.mode": {"choices": ["a", "b"]}},
        "exp.toml",
    )
    assert space == {
        "rate": SearchRange(0.001, 0.1, log=True),
        "stage.mode": SearchChoices(("a", "b")),
    }
    with pytest.raises(ParamError, match=r"exp\.toml: search space entry 'rate': has keys"):
        parse_space({"rate": {"low": 0.1, "hi": 1}}, "exp.toml")
    with pytest.raises(ParamError, match="must be a table"):
        parse_space({"rate": 0.5}, "exp.toml")
