"""Parameter dataclasses: overriding fields by name, type checking, hashing.

Every detector and dataset keeps its parameters in a frozen dataclass with a
default for every field. Configs (TOML) and ``create(name, **overrides)`` change
fields by name; this module turns such overrides into a new dataclass instance, and
refuses unknown names and wrong types with an error that names the field and the
valid choices. It lives in `plumbing` because datasets, detectors and experiments
all use it, and none of them should import another for it.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class P:
...     threshold: float = 0.5
...     size: tuple[int, int] = (3, 3)
>>> make_params(P, {"threshold": 1, "size": [5, 5]}, where="example")
P(threshold=1.0, size=(5, 5))
>>> make_params(P, {"treshold": 1}, where="example")
Traceback (most recent call last):
...
plumbing.params.ParamError: example: unknown parameter 'treshold'; valid names: size, threshold
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

import numpy as np


class ParamError(ValueError):
    """A parameter override has an unknown name or a value of the wrong type."""


def check_params_class(params_cls: type, where: str) -> None:
    """Check that ``params_cls`` is a frozen dataclass whose fields all have defaults."""
    if not (isinstance(params_cls, type) and dataclasses.is_dataclass(params_cls)):
        raise TypeError(f"{where}: Params must be a dataclass, got {params_cls!r}")
    if not params_cls.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        raise TypeError(f"{where}: Params dataclass {params_cls.__name__} must be frozen")
    missing = [
        f.name
        for f in dataclasses.fields(params_cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise TypeError(f"{where}: Params fields without a default: {missing}")


def make_params(params_cls: type, overrides: Mapping[str, Any] | None, where: str) -> Any:
    """Return ``params_cls()`` with the given fields replaced, type-checked.

    Parameters
    ----------
    params_cls : type
        A frozen dataclass with a default for every field.
    overrides : mapping of str to value, optional
        Field name to new value. Lists become tuples where the field is a tuple;
        ints become floats where the field is a float; a mapping becomes a nested
        dataclass where the field is one (its own fields overridable by name).
    where : str
        Names the owner (``"detector 'of-foe-dbscan'"``) in error messages.

    Raises
    ------
    ParamError
        For an unknown field name (the message lists the valid ones) or a value
        that does not fit the field's type.
    """
    base = params_cls()
    if not overrides:
        return base
    return _override(base, overrides, where)


def _override(base: Any, overrides: Mapping[str, Any], where: str) -> Any:
    cls = type(base)
    hints = get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for name, value in overrides.items():
        nested = name in names and dataclasses.is_dataclass(getattr(base, name))
        if name not in names or (nested and not isinstance(value, Mapping)):
            _refuse_renamed(cls, name, where)
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise ParamError(
            f"{where}: unknown parameter {unknown[0]!r}; valid names: {', '.join(sorted(names))}"
        )
    changes = {}
    for name, value in overrides.items():
        path = f"{where}: parameter '{name}'"
        current = getattr(base, name)
        if dataclasses.is_dataclass(current) and isinstance(value, Mapping):
            changes[name] = _override(current, value, f"{where}.{name}")
        else:
            changes[name] = coerce(value, hints[name], path)
    try:
        return dataclasses.replace(base, **changes)
    except (ValueError, TypeError) as exc:  # the dataclass's own range checks
        raise ParamError(f"{where}: {exc}") from exc


def _refuse_renamed(cls: type, name: str, where: str) -> None:
    """Raise `ParamError` naming the new (dotted) name if ``name`` is a former field
    name of ``cls``: a Params class may declare ``renamed_fields``, a class attribute
    mapping old names to dotted new ones (parameters regrouped into nested stages)."""
    new = getattr(cls, "renamed_fields", {}).get(name)
    if new is None:
        return
    head, _, rest = new.partition(".")
    toml = f"{head} = {{ {rest} = ... }}" if rest else f"{head} = ..."
    raise ParamError(
        f"{where}: parameter {name!r} is now {new!r} ({cls.__name__} nests its "
        f"parameters by stage: write {toml})"
    )


def coerce(value: Any, annotation: Any, path: str) -> Any:
    """Convert ``value`` to the type ``annotation`` or raise `ParamError`.

    Supports ``bool``, ``int``, ``float``, ``str``, ``Literal[...]``,
    ``tuple[T, ...]``, ``tuple[T1, T2]``, ``dict[str, T]`` (a table), ``X | None``
    and dataclasses (from a mapping).
    """
    origin = get_origin(annotation)
    args = get_args(annotation)
    if annotation is Any:
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for option in (a for a in args if a is not type(None)):
            try:
                return coerce(value, option, path)
            except ParamError as exc:
                errors.append(str(exc))
        options = " | ".join(_type_name(a) for a in args)
        raise ParamError(
            errors[0] if len(errors) == 1 else f"{path}: {value!r} fits none of {options}"
        )
    if origin is Literal:
        if value not in args:
            raise ParamError(f"{path}: {value!r} is not one of {', '.join(map(repr, args))}")
        return value
    if origin in (dict, Mapping):
        if not isinstance(value, Mapping):
            raise ParamError(f"{path}: expected a table, got {type(value).__name__} {value!r}")
        key_type, value_type = args or (Any, Any)
        return {
            coerce(k, key_type, f"{path} key {k!r}"): coerce(v, value_type, f"{path}[{k!r}]")
            for k, v in value.items()
        }
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ParamError(f"{path}: expected a list, got {type(value).__name__} {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(v, args[0], f"{path}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ParamError(f"{path}: expected {len(args)} values, got {len(value)}: {value!r}")
        return tuple(coerce(v, a, f"{path}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if dataclasses.is_dataclass(annotation):
        if isinstance(value, annotation):
            return value
        if isinstance(value, Mapping):
            return _override(annotation(), value, path)
        raise ParamError(f"{path}: expected a table of {annotation.__name__} fields, got {value!r}")
    if annotation is bool:
        if not isinstance(value, bool):
            raise ParamError(f"{path}: expected true or false, got {value!r}")
        return value
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParamError(f"{path}: expected an integer, got {type(value).__name__} {value!r}")
        return value
    if annotation is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParamError(f"{path}: expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):
            raise ParamError(f"{path}: expected a finite number, got {value!r}")
        return float(value)
    if annotation is str:
        if not isinstance(value, str):
            raise ParamError(f"{path}: expected a string, got {type(value).__name__} {value!r}")
        return value
    if isinstance(annotation, type) and isinstance(value, annotation):
        return value
    raise ParamError(f"{path}: cannot check a value against the type {annotation!r}")


def params_to_dict(params: Any) -> dict[str, Any]:
    """A JSON-ready dict of a parameter dataclass (tuples become lists)."""
    return json.loads(params_json(params))


def params_json(params: Any) -> str:
    """Canonical JSON of a parameter dataclass: sorted keys, no spaces."""
    if not dataclasses.is_dataclass(params):
        raise TypeError(f"expected a dataclass instance, got {params!r}")
    return json.dumps(dataclasses.asdict(params), sort_keys=True, separators=(",", ":"))


def params_hash(params: Any) -> str:
    """A short stable hash of a parameter dataclass (16 hex digits of SHA-256)."""
    text = f"{type(params).__qualname__}:{params_json(params)}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def field_docs(params_cls: type) -> dict[str, str]:
    """Field name to its type as text, for help output."""
    hints = typing.get_type_hints(params_cls)
    return {f.name: _type_name(hints[f.name]) for f in dataclasses.fields(params_cls)}


def _type_name(annotation: Any) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")


# --- Constraints -----------------------------------------------------------------
#
# A field's valid values are declared beside its default, with its search space
# when it has one, and one function (`validate`, called from ``__post_init__``)
# checks them all with one message format::
#
#     @dataclass(frozen=True)
#     class FarnebackParams:
#         pyr_scale: float = param(0.5, gt=0, lt=1)
#         levels: int = param(3, integer=True, ge=1, search=search(1, 5))
#         poly_n: int = param(5, choices=(5, 7))
#
#         def __post_init__(self) -> None:
#             validate(self)
#
# Hand-written rather than pydantic: the Params must stay plain frozen dataclasses
# (third-party plugins keep theirs, `dataclasses.replace` and hashing work as
# before), and the rules are few (bounds, integers, choices, finiteness).

#: The key of a field's metadata that holds its `Constraint`.
CONSTRAINT_KEY = "airprox.constraint"


@dataclass(frozen=True)
class Constraint:
    """The valid values of one parameter field.

    Attributes
    ----------
    gt, ge, lt, le : float or None
        Strict and inclusive bounds (None: unbounded on that side).
    choices : tuple or None
        The only valid values.
    integer : bool
        The value must be an integer (a Python or NumPy int, not a bool).
    finite : bool
        The value must be a finite number (implied by nothing else: a bound alone
        lets ``inf`` through where it is on the right side).
    each : bool
        The rules apply to every element of a tuple value instead of the value.
    allow_none : bool
        None is valid too.
    """

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[Any, ...] | None = None
    integer: bool = False
    finite: bool = False
    each: bool = False
    allow_none: bool = False

    def rule(self) -> str:
        """The rule in words, as it appears after "must be" in messages."""
        if self.choices is not None:
            words = "one of " + ", ".join(map(repr, self.choices))
        else:
            kind = "an integer" if self.integer else ("a finite number" if self.finite else "")
            low = (f"> {self.gt:g}" if self.gt is not None else None) or (
                f">= {self.ge:g}" if self.ge is not None else None
            )
            high = (f"< {self.lt:g}" if self.lt is not None else None) or (
                f"<= {self.le:g}" if self.le is not None else None
            )
            if low and high:
                left = "(" if self.gt is not None else "["
                right = ")" if self.lt is not None else "]"
                lo = self.gt if self.gt is not None else self.ge
                hi = self.lt if self.lt is not None else self.le
                bounds = f"in {left}{lo:g}, {hi:g}{right}"
            else:
                bounds = low or high or ""
            words = " ".join(w for w in (kind, bounds) if w) or "a number"
        if self.each:
            words = f"a tuple whose elements are each {words}"
        if self.allow_none:
            words += " or None"
        return words

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` satisfies the constraint."""
        if value is None:
            return self.allow_none
        if self.each:
            return isinstance(value, tuple) and all(self._accepts_one(v) for v in value)
        return self._accepts_one(value)

    def _accepts_one(self, value: Any) -> bool:
        if self.choices is not None:
            return value in self.choices
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            return False
        if self.integer and not isinstance(value, int | np.integer):
            return False
        if math.isnan(value) or (self.finite and not math.isfinite(value)):
            return False
        return (
            (self.gt is None or value > self.gt)
            and (self.ge is None or value >= self.ge)
            and (self.lt is None or value < self.lt)
            and (self.le is None or value <= self.le)
        )


def param(
    default: Any = dataclasses.MISSING,
    *,
    default_factory: Any = dataclasses.MISSING,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple[Any, ...] | None = None,
    integer: bool = False,
    finite: bool = False,
    each: bool = False,
    allow_none: bool = False,
    search: Mapping[str, Space] | Space | None = None,
) -> Any:
    """A dataclass field with its valid values (and optionally its search space).

    Parameters
    ----------
    default, default_factory
        As for `dataclasses.field`.
    gt, ge, lt, le, choices, integer, finite, each, allow_none
        The `Constraint`; `validate` checks it.
    search : SearchRange, SearchChoices or the mapping `search` returns, optional
        The field's search space for ``python -m experiments tune``.

    Examples
    --------
    >>> @dataclass(frozen=True)
    ... class P:
    ...     sigma: float = param(1.0, gt=0, search=search(0.5, 2.0))
    ...     def __post_init__(self) -> None:
    ...         validate(self)
    >>> P(sigma=0)
    Traceback (most recent call last):
    ...
    plumbing.params.ParamError: P.sigma: must be > 0, got 0
    >>> search_space(P)
    {'sigma': SearchRange(low=0.5, high=2.0, log=False, step=None)}
    """
    constraint = Constraint(
        gt=gt,
        ge=ge,
        lt=lt,
        le=le,
        choices=None if choices is None else tuple(choices),
        integer=integer,
        finite=finite,
        each=each,
        allow_none=allow_none,
    )
    metadata: dict[str, Any] = {CONSTRAINT_KEY: constraint}
    if search is not None:
        metadata[SEARCH_KEY] = search[SEARCH_KEY] if isinstance(search, Mapping) else search
    return dataclasses.field(default=default, default_factory=default_factory, metadata=metadata)


def fail(params: object, name: str, rule: str) -> typing.NoReturn:
    """Raise the one message format: ``<Params>.<field>: must be <rule>, got <value>``.

    ``name`` may be a dotted path into nested Params (``"intruder.speed_kt"``), for
    a rule of an outer class about a field of an inner one.
    """
    value = params
    for part in name.split("."):
        value = getattr(value, part)
    raise ParamError(f"{type(params).__name__}.{name}: must be {rule}, got {value!r}")


@functools.cache
def _typed_fields(cls: type) -> dict[str, type]:
    """The fields of ``cls`` whose type `validate` checks without being told: those
    annotated ``bool`` (``1`` is no bool) and those holding nested Params (a frozen
    dataclass). Read once per class; empty if the annotations cannot be resolved."""
    try:
        hints = get_type_hints(cls)
    except (NameError, TypeError):
        return {}
    return {
        f.name: hint
        for f in dataclasses.fields(cls)
        if (hint := hints.get(f.name)) is bool
        or (isinstance(hint, type) and dataclasses.is_dataclass(hint))
    }


def validate(
    params: object, checks: typing.Iterable[tuple[str, bool | typing.Callable[[], bool], str]] = ()
) -> None:
    """Check every declared `Constraint` of ``params``, then the cross-field ``checks``.

    Parameters
    ----------
    params : dataclass instance
        Usually ``self`` in ``__post_init__``.
    checks : iterable of (str, bool or callable, str)
        Rules that involve several fields: ``(field, valid, rule in words)``. Pass a
        callable (a ``lambda``) as ``valid`` when it must not run before the
        per-field constraints hold (or a generator of the triples, when a rule's
        words are computed from the fields). ``field`` may be a dotted path into
        nested Params (``"intruder.speed_kt"``).

    Besides the declared constraints, a field annotated ``bool`` must hold a bool
    and a field annotated with a Params dataclass an instance of it.

    Raises
    ------
    ParamError
        ``"<Params>.<field>: must be <rule>, got <value!r>"`` for the first rule
        that fails (fields in declaration order, then ``checks`` in order).

    Examples
    --------
    >>> @dataclass(frozen=True)
    ... class Band:
    ...     low: float = param(1.0, ge=0)
    ...     high: float = param(2.0, ge=0)
    ...     def __post_init__(self) -> None:
    ...         validate(self, [("high", lambda: self.high > self.low, "> low")])
    >>> Band(low=3.0)
    Traceback (most recent call last):
    ...
    plumbing.params.ParamError: Band.high: must be > low, got 2.0
    """
    typed = _typed_fields(type(params))
    for f in dataclasses.fields(params):  # type: ignore[arg-type]
        value = getattr(params, f.name)
        kind = typed.get(f.name)
        if kind is not None and not isinstance(value, kind):
            fail(params, f.name, "true or false" if kind is bool else f"a {kind.__name__}")
        constraint = f.metadata.get(CONSTRAINT_KEY)
        if constraint is not None and not constraint.accepts(value):
            fail(params, f.name, constraint.rule())
    for name, valid, rule in checks:
        if not (valid() if callable(valid) else valid):
            fail(params, name, rule)


# --- Search spaces ---------------------------------------------------------------
#
# A field's search space (for `python -m experiments tune`) is declared beside its
# default, in the field's metadata, so that the range and the validity checks live
# in one place::
#
#     threshold: float = field(default=18.0, metadata=search(10.0, 30.0))
#     box: str = field(default="silhouette", metadata=search_choices("silhouette", "cmo"))
#
# Third-party plugins do the same on their own frozen dataclasses.

#: The key of a field's metadata that holds its search space.
SEARCH_KEY = "airprox.search"


@dataclass(frozen=True)
class SearchRange:
    """A numeric search range of one parameter: ``[low, high]``, both included.

    Attributes
    ----------
    low, high : float
        The ends; ``low < high``. On an ``int`` field both must be integers.
    log : bool
        Sample on a log scale (for scales such as a probability or a rate);
        needs ``low > 0``.
    step : float or None
        Discretisation step (None: continuous for floats, 1 for ints).
    """

    low: float
    high: float
    log: bool = False
    step: float | None = None

    def __post_init__(self) -> None:
        for name in ("low", "high"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParamError(f"search range: {name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ParamError(f"search range: {name} must be finite, got {value!r}")
        if not self.low < self.high:
            raise ParamError(f"search range: low must be < high, got [{self.low}, {self.high}]")
        if self.log and self.low <= 0:
            raise ParamError(f"search range: log scale needs low > 0, got {self.low}")
        if self.step is not None and not (self.step > 0 and not self.log):
            raise ParamError(
                f"search range: step must be > 0 and not on a log scale, got {self.step}"
            )

    def ends(self) -> tuple[float, float]:
        return (self.low, self.high)

    def describe(self) -> str:
        return f"[{self.low:g}, {self.high:g}]" + (" (log)" if self.log else "")


@dataclass(frozen=True)
class SearchChoices:
    """A categorical search space of one parameter: one of ``choices``.

    Attributes
    ----------
    choices : tuple
        At least two distinct values, each a bool, int, float or str (what a
        sampler can store).
    """

    choices: tuple[Any, ...]

    def __post_init__(self) -> None:
        if len(self.choices) < 2 or len(set(self.choices)) != len(self.choices):
            raise ParamError(
                f"search choices: need at least two distinct values, got {list(self.choices)!r}"
            )
        bad = [c for c in self.choices if not isinstance(c, bool | int | float | str)]
        if bad:
            raise ParamError(f"search choices: {bad[0]!r} is not a bool, number or string")

    def ends(self) -> tuple[Any, ...]:
        return self.choices

    def describe(self) -> str:
        return "{" + ", ".join(map(repr, self.choices)) + "}"


Space = SearchRange | SearchChoices


def search(
    low: float, high: float, *, log: bool = False, step: float | None = None
) -> dict[str, Space]:
    """Field metadata declaring a numeric search range ``[low, high]``.

    Examples
    --------
    >>> from dataclasses import dataclass, field
    >>> @dataclass(frozen=True)
    ... class P:
    ...     jump: float = field(default=1e-3, metadata=search(1e-5, 1e-1, log=True))
    >>> search_space(P)
    {'jump': SearchRange(low=1e-05, high=0.1, log=True, step=None)}
    """
    return {SEARCH_KEY: SearchRange(low, high, log=log, step=step)}


def search_choices(*choices: Any) -> dict[str, Space]:
    """Field metadata declaring a categorical search space: one of ``choices``."""
    return {SEARCH_KEY: SearchChoices(tuple(choices))}


def search_space(params_cls: type, *, check: bool = True) -> dict[str, Space]:
    """The search space declared on ``params_cls``: dotted field name to its space.

    Nested Params (a field whose type is a dataclass) contribute their own fields
    as ``"stage.field"``. With ``check`` (default) every range is checked against
    the fields' validators (`check_search_space`).

    Raises
    ------
    ParamError
        A declared range outside its parameter's valid range (see `check_search_space`).
    """
    space = dict(_declared(params_cls, prefix=""))
    if check:
        check_search_space(params_cls, space)
    return space


def _declared(cls: type, prefix: str) -> typing.Iterator[tuple[str, Space]]:
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        name = f"{prefix}{f.name}"
        declared = f.metadata.get(SEARCH_KEY)
        if declared is not None:
            if not isinstance(declared, SearchRange | SearchChoices):
                raise ParamError(
                    f"{cls.__name__}: field '{f.name}' has search metadata {declared!r}; "
                    "declare it with plumbing.params.search() or search_choices()"
                )
            yield name, declared
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _declared(hints[f.name], prefix=f"{name}.")


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted names to nested override tables: ``{"a.b": 1}`` -> ``{"a": {"b": 1}}``."""
    out: dict[str, Any] = {}
    for dotted, value in flat.items():
        *parents, leaf = dotted.split(".")
        table = out
        for part in parents:
            table = table.setdefault(part, {})
        table[leaf] = value
    return out


def field_type(params_cls: type, dotted: str) -> Any:
    """The annotation of the field named ``dotted`` ("stage.field") of ``params_cls``.

    Raises
    ------
    ParamError
        No such field; the message names the class and lists its valid names.
    """
    cls = params_cls
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        hints = get_type_hints(cls) if dataclasses.is_dataclass(cls) else {}
        if part not in hints:
            new = getattr(cls, "renamed_fields", {}).get(part)
            if new is not None:
                prefix = ".".join([*parts[:i], new])
                raise ParamError(
                    f"{params_cls.__name__}: search space names {dotted!r}, now "
                    f"{prefix + dotted[len('.'.join(parts[: i + 1])) :]!r}"
                )
            where = ".".join(parts[:i]) or params_cls.__name__
            valid = ", ".join(sorted(hints)) or "(none: not a Params dataclass)"
            raise ParamError(
                f"{params_cls.__name__}: search space names unknown parameter {dotted!r} "
                f"('{part}' is not a field of {where}); valid names: {valid}"
            )
        cls = hints[part]
    return cls


def check_search_space(params_cls: type, space: Mapping[str, Space]) -> None:
    """Check every entry of ``space`` against ``params_cls``'s own validators.

    Each range's ends (each choice) are set, one parameter at a time, through
    `make_params`: the field's type check and the dataclass's ``__post_init__``
    then say whether the value is valid. A numeric range needs a numeric field
    (an integer one needs integer ends).

    Raises
    ------
    ParamError
        Naming the Params class, the field and the range: an unknown parameter, a
        range on a non-numeric field, or a range whose end is not a valid value.
    """
    for name, entry in space.items():
        annotation = field_type(params_cls, name)
        what = f"{params_cls.__name__}: search space of field '{name}' {entry.describe()}"
        if isinstance(entry, SearchRange):
            if annotation not in (int, float):
                raise ParamError(f"{what}: a range needs an int or float field, not {annotation!r}")
            if annotation is int and not all(float(v).is_integer() for v in entry.ends()):
                raise ParamError(f"{what}: an int field needs integer ends")
        for value in entry.ends():
            if annotation is int and isinstance(value, float) and value.is_integer():
                value = int(value)
            try:
                make_params(params_cls, nest({name: value}), where=params_cls.__name__)
            except ParamError as exc:
                raise ParamError(
                    f"{what} is outside the parameter's valid range: {value!r} is refused ({exc})"
                ) from None


def parse_space(table: Mapping[str, Any], where: str) -> dict[str, Space]:
    """A search space from a config table: ``name = {low, high, log, step}`` or
    ``name = {choices = [...]}``, dotted names for nested Params.

    Raises
    ------
    ParamError
        An entry that is not such a table, naming ``where`` and the entry.
    """
    space: dict[str, Space] = {}
    for name, entry in table.items():
        path = f"{where}: search space entry {name!r}"
        if not isinstance(entry, Mapping):
            raise ParamError(f"{path} must be a table {{low, high[, log, step]}} or {{choices}}")
        keys = set(entry)
        try:
            if keys == {"choices"}:
                if not isinstance(entry["choices"], list):
                    raise ParamError("choices must be a list")
                space[name] = SearchChoices(tuple(entry["choices"]))
            elif {"low", "high"} <= keys <= {"low", "high", "log", "step"}:
                log = entry.get("log", False)
                if not isinstance(log, bool):
                    raise ParamError(f"log must be true or false, got {log!r}")
                step = entry.get("step")
                space[name] = SearchRange(entry["low"], entry["high"], log=log, step=step)
            else:
                raise ParamError(
                    f"has keys {sorted(keys)}; valid: low, high, log, step, or choices alone"
                )
        except ParamError as exc:
            raise ParamError(f"{path}: {exc}") from None
    return space
