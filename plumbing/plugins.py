"""A plugin registry: in-tree classes registered by decorator, third-party ones by
entry point.

Modelled on flake8's plugin finder: *discovery* (which names exist and where they
come from) is kept apart from *loading* (importing the code). `Registry.available`
reads the entry points from the installed distributions' metadata and never imports
a third-party plugin; `Registry.get` loads one on use. A plugin that fails to load
is reported with its distribution name and does not affect the others; a name
defined in two places is an error for that name only.

This module is the generic machinery only; `detectors.registry` and
`datasets.registry` hold the two concrete registries (and the plugin protocol
each checks). It lives in `plumbing` so that both can use it without either
package depending on the other for it.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import inspect
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from plumbing.params import make_params

IN_TREE = "in-tree"


class PluginError(Exception):
    """Base class of registry errors."""


class UnknownPluginError(PluginError, LookupError):
    """No plugin of that name is registered."""

    def __str__(self) -> str:  # LookupError's str() would add quotes
        return str(self.args[0])


class PluginLoadError(PluginError):
    """A plugin was found but importing it, or checking what it exports, failed."""


class DuplicatePluginError(PluginError):
    """The same plugin name is defined in two places."""


@dataclass(frozen=True)
class PluginSpec:
    """Where a plugin comes from, known without importing it.

    Attributes
    ----------
    kind : str
        ``"detector"`` or ``"dataset"``.
    name : str
        The registered name.
    target : str
        ``"module:attribute"``.
    source : str
        ``"in-tree"`` or the providing distribution as ``"name version"``.
    """

    kind: str
    name: str
    target: str
    source: str

    @property
    def in_tree(self) -> bool:
        return self.source == IN_TREE


class Registry:
    """Registry of one kind of plugin.

    Parameters
    ----------
    kind : str
        ``"detector"`` or ``"dataset"``, used in messages.
    group : str
        The entry-point group third-party distributions declare.
    builtin_modules : iterable of str
        The project's own modules that register classes with `register`; imported
        on first discovery.
    validate : callable, optional
        ``validate(cls, where)`` raises `TypeError` if a loaded class does not
        satisfy the plugin protocol of this kind.
    """

    def __init__(
        self,
        kind: str,
        group: str,
        builtin_modules: Iterable[str],
        validate: Callable[[type, str], None] | None = None,
    ) -> None:
        self.kind = kind
        self.group = group
        self.builtin_modules = tuple(builtin_modules)
        self._validate = validate
        self._in_tree: dict[str, type] = {}
        self._loaded: dict[PluginSpec, type] = {}
        self._builtins_imported = False

    # -- registration ----------------------------------------------------------
    def register(self, name: str) -> Callable[[type], type]:
        """Class decorator registering an in-tree plugin under ``name``.

        Raises
        ------
        DuplicatePluginError
            If another in-tree class already has that name.
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name must be a non-empty string, got {name!r}")

        def decorate(cls: type) -> type:
            previous = self._in_tree.get(name)
            if previous is not None and _target(previous) != _target(cls):
                raise DuplicatePluginError(
                    f"{self.kind} name {name!r} is defined twice: by {_target(previous)} and "
                    f"by {_target(cls)}"
                )
            if self._validate is not None:
                self._validate(cls, f"{self.kind} {name!r} ({_target(cls)})")
            self._in_tree[name] = cls
            return cls

        return decorate

    # -- discovery -------------------------------------------------------------
    def _import_builtins(self) -> None:
        if not self._builtins_imported:
            self._builtins_imported = True
            for module in self.builtin_modules:
                importlib.import_module(module)

    def _entry_points(self) -> list[tuple[PluginSpec, importlib.metadata.EntryPoint]]:
        found: dict[tuple[str, str, str], tuple[PluginSpec, Any]] = {}
        for dist in importlib.metadata.distributions():
            for ep in dist.entry_points:
                if ep.group != self.group:
                    continue
                source = f"{dist.metadata['Name']} {dist.version}"
                spec = PluginSpec(self.kind, ep.name, ep.value, source)
                # The same distribution seen twice on sys.path is one definition.
                found.setdefault((ep.name, ep.value, dist.metadata["Name"]), (spec, ep))
        return sorted(found.values(), key=lambda pair: (pair[0].name, pair[0].source))

    def specs(self) -> list[PluginSpec]:
        """Every definition found, duplicates included, sorted by name."""
        self._import_builtins()
        specs = [
            PluginSpec(self.kind, name, _target(cls), IN_TREE)
            for name, cls in self._in_tree.items()
        ]
        specs += [spec for spec, _ in self._entry_points()]
        return sorted(specs, key=lambda s: (s.name, not s.in_tree, s.source))

    def available(self) -> dict[str, PluginSpec]:
        """Name to spec for every name defined exactly once. Imports no plugin.

        Names defined in two places are left out; `conflicts` reports them.
        """
        by_name: dict[str, list[PluginSpec]] = {}
        for spec in self.specs():
            by_name.setdefault(spec.name, []).append(spec)
        return {name: found[0] for name, found in by_name.items() if len(found) == 1}

    def duplicates(self) -> dict[str, DuplicatePluginError]:
        """Name to error for every name defined in more than one place, sorted."""
        by_name: dict[str, list[PluginSpec]] = {}
        for spec in self.specs():
            by_name.setdefault(spec.name, []).append(spec)
        return {
            name: _duplicate_error(self.kind, name, found)
            for name, found in sorted(by_name.items())
            if len(found) > 1
        }

    def conflicts(self) -> list[DuplicatePluginError]:
        """One error per name that is defined in more than one place."""
        return list(self.duplicates().values())

    # -- loading ---------------------------------------------------------------
    def get(self, name: str) -> type:
        """Load and return the plugin class registered as ``name``.

        Raises
        ------
        UnknownPluginError
            No such name; the message lists the available names.
        DuplicatePluginError
            The name is defined in two places; the message names both.
        PluginLoadError
            Importing the plugin failed, or it does not satisfy the protocol; the
            message names the distribution that provides it.
        """
        found = [spec for spec in self.specs() if spec.name == name]
        if not found:
            names = ", ".join(sorted({s.name for s in self.specs()})) or "(none)"
            raise UnknownPluginError(f"unknown {self.kind} {name!r}; available: {names}")
        if len(found) > 1:
            raise _duplicate_error(self.kind, name, found)
        spec = found[0]
        if spec.in_tree:
            return self._in_tree[name]
        if spec not in self._loaded:
            self._loaded[spec] = self._load_entry_point(spec)
        return self._loaded[spec]

    def _load_entry_point(self, spec: PluginSpec) -> type:
        ep = next(ep for s, ep in self._entry_points() if s == spec)
        where = f"{self.kind} plugin {spec.name!r} from package {spec.source} ({spec.target})"
        try:
            cls = ep.load()
        except Exception as exc:
            raise PluginLoadError(f"{where} failed to load: {type(exc).__name__}: {exc}") from exc
        if self._validate is not None:
            try:
                self._validate(cls, where)
            except TypeError as exc:
                raise PluginLoadError(str(exc)) from exc
        return cls

    def load_all(self) -> tuple[dict[str, type], list[PluginError]]:
        """Load every available plugin; return the loaded ones and the errors."""
        loaded: dict[str, type] = {}
        errors: list[PluginError] = list(self.conflicts())
        for name in self.available():
            try:
                loaded[name] = self.get(name)
            except PluginError as exc:
                errors.append(exc)
        return loaded, errors

    def create(self, name: str, *, seed: int = 0, **overrides: Any) -> Any:
        """Instantiate plugin ``name`` with its default parameters and ``overrides``.

        Raises
        ------
        plumbing.params.ParamError
            An override names no field of the plugin's ``Params`` (the message
            lists the valid names) or has the wrong type.
        """
        cls = self.get(name)
        params = make_params(cls.Params, overrides, where=f"{self.kind} {name!r}")
        return construct(cls, params, seed)

    def forget_loaded(self) -> None:
        """Drop the cache of loaded entry-point classes (for tests that install
        plugins at run time)."""
        self._loaded = {}


def takes_seed(cls: type) -> bool:
    """Whether the constructor of plugin class ``cls`` accepts a ``seed`` keyword.

    A plugin without randomness need not take one (its constructor is then
    ``cls(params)``).

    >>> class Plain:
    ...     def __init__(self, params=None): ...
    >>> class Seeded:
    ...     def __init__(self, params=None, *, seed=0): ...
    >>> takes_seed(Plain), takes_seed(Seeded)
    (False, True)
    """
    try:
        parameters = inspect.signature(cls).parameters.values()
    except (TypeError, ValueError):  # no signature to read (a C extension): assume it does
        return True
    return any(
        (p.name == "seed" and p.kind is not p.POSITIONAL_ONLY) or p.kind is p.VAR_KEYWORD
        for p in parameters
    )


def construct(cls: type, params: Any, seed: int) -> Any:
    """``cls(params, seed=seed)``, or ``cls(params)`` if it takes no seed (`takes_seed`)."""
    return cls(params, seed=seed) if takes_seed(cls) else cls(params)


def _target(obj: Any) -> str:
    return f"{obj.__module__}:{obj.__qualname__}"


def _duplicate_error(kind: str, name: str, found: list[PluginSpec]) -> DuplicatePluginError:
    places = " and ".join(f"{s.source} ({s.target})" for s in found)
    return DuplicatePluginError(f"{kind} name {name!r} is defined twice: by {places}")
