"""Every Params class declares its valid values with `plumbing.params.param`.

The classes are enumerated, not listed: every in-tree detector's and dataset's
``Params`` (from the registries) and the Params of metrics, reports and
experiments, each with the dataclasses nested in its defaults. For each class:

* its defaults construct (and pass its own ``__post_init__`` again);
* every ``int`` / ``float`` field (or ``X | None``) has a declared `Constraint`,
  unless `UNCONSTRAINED` says why not;
* a value just outside each declared bound (the next float, the next integer, a
  non-integer for an integer field, infinity for a finite one, a value not among
  the choices) raises `ParamError` whose message starts with
  ``<Params>.<field>: must be``.
"""

from __future__ import annotations

import dataclasses
import math
import types
from typing import Any, Union, get_args, get_origin, get_type_hints

import numpy as np
import pytest

from plumbing.params import CONSTRAINT_KEY, Constraint, ParamError

#: Numeric fields that genuinely have no constraint, ``"module.Class.field"`` to why.
UNCONSTRAINED: dict[str, str] = {}


def _name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _metrics_and_experiments_roots() -> list[Any]:
    from datasets.model import Camera, Frame, Ownship
    from datasets.sim.camera import PROFILES
    from experiments.bench import BenchOptions
    from experiments.config import (
        DatasetTable,
        DetectorsTable,
        ExperimentConfig,
        ExperimentTable,
        RunTable,
        VariantTable,
    )
    from experiments.crops import CropParams
    from experiments.jitter_cmd import JitterStudy
    from metrics.options import MetricsOptions
    from reports.gallery import ClusterParams

    defaults = [
        MetricsOptions,
        ClusterParams,
        CropParams,
        BenchOptions,
        ExperimentConfig,
        ExperimentTable,
        DatasetTable,
        DetectorsTable,
        VariantTable,
        RunTable,
        JitterStudy,
    ]
    # Records without defaults (checked the same way): a camera profile, a camera,
    # an ownship state, a frame.
    records = [
        PROFILES["realistic"],
        Camera.from_fov(64, 48, 50.0, 15.0),
        Ownship(0.0, (0.0, 0.0, 300.0), (55.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        Frame(0, 0.0, np.zeros((4, 4, 3), np.uint8)),
    ]
    return [cls() for cls in defaults] + records


def _registry_roots() -> list[Any]:
    from datasets.registry import registry as datasets
    from detectors.registry import registry as detectors

    roots = []
    for registry in (detectors, datasets):
        for name, spec in sorted(registry.available().items()):
            if spec.in_tree:  # installed third-party plugins are not ours to check
                roots.append(registry.get(name).Params())
    return roots


def _reachable(roots: list[Any]) -> dict[type, Any]:
    """Every dataclass class reachable from ``roots`` through field values, with
    the default instance it was reached by."""
    found: dict[type, Any] = {}

    def walk(obj: Any) -> None:
        if type(obj) in found:
            return
        found[type(obj)] = obj
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value) and not isinstance(value, type):
                walk(value)

    for root in roots:
        walk(root)
    return found


REGISTRY_CLASSES = _reachable(_registry_roots())
ALL_CLASSES = {**REGISTRY_CLASSES, **_reachable(_metrics_and_experiments_roots())}
CHECKED = dict(ALL_CLASSES)


def _numeric(annotation: Any) -> bool:
    if annotation in (int, float):
        return True
    if get_origin(annotation) in (Union, types.UnionType):
        rest = [a for a in get_args(annotation) if a is not type(None)]
        return len(rest) == 1 and rest[0] in (int, float)
    return False


def _unconstrained(cls: type) -> list[str]:
    hints = get_type_hints(cls)
    return [
        f.name
        for f in dataclasses.fields(cls)
        if _numeric(hints[f.name]) and CONSTRAINT_KEY not in f.metadata
    ]


def _outside(c: Constraint, is_int: bool) -> list[Any]:
    """Values just outside ``c``'s valid set (one per declared rule)."""
    down, up = (
        (lambda b: math.floor(b) - 1, lambda b: math.ceil(b) + 1)
        if is_int
        else (
            lambda b: math.nextafter(b, -math.inf),
            lambda b: math.nextafter(b, math.inf),
        )
    )
    values: list[Any] = []
    if c.choices is not None:
        numbers = [v for v in c.choices if isinstance(v, int | float) and not isinstance(v, bool)]
        values.append(max(numbers) + 1 if numbers else "not-a-choice")
        return values
    if c.gt is not None:
        values.append(math.floor(c.gt) if is_int and float(c.gt).is_integer() else c.gt)
    if c.ge is not None:
        values.append(down(c.ge))
    if c.lt is not None:
        values.append(math.ceil(c.lt) if is_int and float(c.lt).is_integer() else c.lt)
    if c.le is not None:
        values.append(up(c.le))
    if c.integer:
        values.append(0.5)
    if c.finite:
        values.append(math.inf)
    return values


def _bound_cases() -> list[Any]:
    cases = []
    for cls, obj in CHECKED.items():
        hints = get_type_hints(cls)
        for f in dataclasses.fields(cls):
            c = f.metadata.get(CONSTRAINT_KEY)
            if c is None:
                continue
            annotation = hints[f.name]
            element = get_args(annotation)[0] if c.each and get_args(annotation) else annotation
            if not (_numeric(element) or (c.choices is not None and _numeric(annotation))):
                continue
            is_int = element is int or annotation is int or c.integer
            for value in _outside(c, is_int):
                bad = (value,) if c.each else value
                cases.append(pytest.param(obj, f.name, bad, id=f"{_name(cls)}.{f.name}={bad!r}"))
    return cases


BOUND_CASES = _bound_cases()


def test_the_enumeration_finds_the_registries_and_the_other_packages():
    names = {_name(cls) for cls in ALL_CLASSES}
    assert {"datasets.sim.params.SimParams", "datasets.sim.params.CloudParams"} <= names
    assert {"experiments.config.Split", "metrics.false_tracks.TrackParams"} <= names
    assert len(BOUND_CASES) > 200


@pytest.mark.parametrize("obj", list(ALL_CLASSES.values()), ids=[_name(c) for c in ALL_CLASSES])
def test_defaults_construct(obj):
    cls = type(obj)
    if all(
        f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        for f in dataclasses.fields(cls)
    ):
        cls()  # (an outer default may differ: MetricsOptions' AotMetricsParams(same_track=False))
    assert dataclasses.replace(obj) == obj  # __post_init__ accepts its own values


@pytest.mark.parametrize("cls", list(CHECKED), ids=[_name(c) for c in CHECKED])
def test_every_numeric_field_declares_a_constraint(cls):
    missing = [n for n in _unconstrained(cls) if f"{_name(cls)}.{n}" not in UNCONSTRAINED]
    assert not missing, f"{_name(cls)}: numeric fields without param(...) constraints: {missing}"


def _assert_refused_in_the_one_format(obj: Any, name: str, value: Any) -> None:
    with pytest.raises(ParamError) as caught:
        dataclasses.replace(obj, **{name: value})
    message = str(caught.value)
    assert message.startswith(f"{type(obj).__name__}.{name}: must be "), message
    assert message.endswith(f", got {value!r}"), message


@pytest.mark.parametrize(("obj", "name", "value"), BOUND_CASES)
def test_a_value_just_outside_the_bound_is_refused_in_the_one_format(obj, name, value):
    _assert_refused_in_the_one_format(obj, name, value)


def test_allow_list_entries_name_real_unconstrained_fields():
    for entry, reason in UNCONSTRAINED.items():
        module_class, field = entry.rsplit(".", 1)
        cls = next(c for c in ALL_CLASSES if _name(c) == module_class)
        assert field in _unconstrained(cls) and reason


def _type_cases() -> list[Any]:
    """A wrong-typed value for every bool field (``1``) and every nested Params
    field (``None``) of every class: `validate` checks both from the annotations."""
    cases = []
    for cls, obj in CHECKED.items():
        hints = get_type_hints(cls)
        for f in dataclasses.fields(cls):
            hint = hints[f.name]
            if hint is bool:
                bad: Any = 1
            elif isinstance(hint, type) and dataclasses.is_dataclass(hint):
                bad = None
            else:
                continue
            cases.append(pytest.param(obj, f.name, bad, id=f"{_name(cls)}.{f.name}={bad!r}"))
    return cases


TYPE_CASES = _type_cases()


@pytest.mark.parametrize(("obj", "name", "value"), TYPE_CASES)
def test_a_wrong_type_for_a_bool_or_nested_field_is_refused_in_the_one_format(obj, name, value):
    _assert_refused_in_the_one_format(obj, name, value)


def test_the_type_cases_cover_bools_and_nested_params():
    assert len(TYPE_CASES) > 50
