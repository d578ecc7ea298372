"""Which source code a result depends on, as a hash: the code part of the cache keys.

A stored result is stale when the code that produced it changed, and only then.
The code of a class is its module and, transitively, every module of the project
(or of a third-party plugin's own top-level package) that it imports. The imports
are read from the source with `ast`, nothing is imported, so a module imported
inside a function counts as well. Third-party libraries (numpy, OpenCV, ...) are
not followed: their versions are the environment's, not the project's.

The package ``__init__`` files on the way to a module are hashed (Python runs
them) but their own imports are followed only when a name is imported from the
package itself: ``from metrics.matching import match`` depends on
``metrics/matching.py`` and ``metrics/__init__.py``, not on every module that
``metrics/__init__.py`` re-exports. So editing one detector's module changes the
key of that detector only.

For a plugin installed from a distribution, the files the distribution lists
(`importlib.metadata.Distribution.files`: its modules, data files and ``RECORD``)
are hashed too; an editable install lists only a path file, which is why the
import closure of the plugin's module is hashed as well.

>>> closure = module_files("experiments.code_keys")
>>> sorted(closure)
['experiments', 'experiments.code_keys']
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import sys
from collections.abc import Iterable, Mapping
from functools import lru_cache
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]

#: Modules left out of every closure: they map plugin names to classes and compute
#: nothing (a name mapped to another class shows up as that class's own code), and
#: every detector and dataset imports them, so adding a plugin would otherwise
#: invalidate all stored results.
WIRING_MODULES = frozenset({"detectors.registry", "datasets.registry", "plumbing.plugins"})


def project_packages(root: Path | None = None) -> dict[str, Path]:
    """Top-level package name to the directory holding it, for the project's
    packages (the directories of ``root``, default `PROJECT_ROOT`, with an
    ``__init__.py``)."""
    root = PROJECT_ROOT if root is None else root
    return {d.name: root for d in sorted(root.iterdir()) if (d / "__init__.py").is_file()}


def _locate(name: str, roots: Mapping[str, Path]) -> tuple[Path, bool] | None:
    """The source file of module ``name`` and whether it is a package, if its
    top-level package is one of ``roots``."""
    root = roots.get(name.partition(".")[0])
    if root is None:
        return None
    base = root.joinpath(*name.split("."))
    if (base / "__init__.py").is_file():
        return base / "__init__.py", True
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py"), False
    return None


@lru_cache(maxsize=4096)
def _imports(
    path: Path, stamp: tuple[int, int], module: str, is_package: bool
) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """``(module, names)`` of every import statement of ``path``: names empty for
    ``import a.b``, the imported names for ``from a.b import x, y``. ``stamp``
    (mtime, size) only invalidates the cache when the file changes."""
    tree = ast.parse(path.read_bytes(), filename=str(path))
    package = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - (node.level - 1)]
                base = ".".join([*parts, node.module] if node.module else parts)
            else:
                base = node.module or ""
            found.append((base, tuple(alias.name for alias in node.names)))
    return tuple(found)


def module_files(module: str, roots: Mapping[str, Path] | None = None) -> dict[str, Path]:
    """Module name to source file of ``module`` and of every module it depends on.

    Parameters
    ----------
    module : str
        Dotted name, e.g. ``"detectors.framediff"``.
    roots : mapping, optional
        Top-level package name to the directory that holds it: the packages whose
        modules are followed. Default: the project's (`project_packages`).

    Raises
    ------
    ValueError
        ``module`` is not found under ``roots``.
    """
    roots = project_packages() if roots is None else roots
    if _locate(module, roots) is None:
        raise ValueError(f"module {module!r} has no source file under {dict(roots)}")
    files: dict[str, Path] = {}
    followed: set[str] = set()
    todo = [module]

    def add_parents(name: str) -> None:
        parts = name.split(".")
        for i in range(1, len(parts)):
            parent = ".".join(parts[:i])
            located = _locate(parent, roots)
            if located is not None:
                files.setdefault(parent, located[0])

    while todo:
        name = todo.pop()
        if name in followed or (name in WIRING_MODULES and name != module):
            continue
        located = _locate(name, roots)
        if located is None:
            continue
        followed.add(name)
        path, is_package = located
        files[name] = path
        add_parents(name)
        stat = path.stat()
        for target, names in _imports(path, (stat.st_mtime_ns, stat.st_size), name, is_package):
            target_located = _locate(target, roots)
            if target_located is None:
                continue
            add_parents(target)
            submodules = [f"{target}.{n}" for n in names if _locate(f"{target}.{n}", roots)]
            todo += submodules
            if len(submodules) < len(names) or not names or not target_located[1]:
                todo.append(target)  # a name defined in the module itself
            else:
                files.setdefault(target, target_located[0])
    return files


def _digest(items: Iterable[tuple[str, bytes]]) -> str:
    digest = hashlib.sha256()
    for label, data in sorted(items):
        digest.update(label.encode())
        digest.update(b"\0")
        digest.update(hashlib.sha256(data).digest())
    return digest.hexdigest()[:16]


def code_hash(modules: Iterable[str], roots: Mapping[str, Path] | None = None) -> str:
    """Hash (16 hex digits) of the code of ``modules`` and all they depend on.

    Files are labelled by module name, not path, so two checkouts of the same
    code in different directories give the same hash.
    """
    files: dict[str, Path] = {}
    for module in modules:
        files.update(module_files(module, roots))
    return _digest((name, path.read_bytes()) for name, path in files.items())


def plugin_roots(module: str) -> dict[str, Path]:
    """The project's packages plus the top-level package of ``module`` (imported)."""
    top = module.partition(".")[0]
    roots = project_packages()
    loaded = sys.modules.get(top)
    file = getattr(loaded, "__file__", None)
    if file is not None:
        path = Path(file).resolve()
        # A package's __init__ sits one level deeper than a single-file module.
        roots[top] = path.parents[1] if path.name == "__init__.py" else path.parent
    return roots


def distribution_hash(name: str) -> str:
    """Hash of the files installed distribution ``name`` lists (its ``RECORD``),
    byte code left out; ``""`` if there is no such distribution."""
    try:
        dist = importlib.metadata.distribution(name)
    except importlib.metadata.PackageNotFoundError:
        return ""
    items = []
    for file in dist.files or ():
        if file.suffix == ".pyc":
            continue
        path = Path(str(file.locate()))
        if path.is_file():
            items.append((str(file), path.read_bytes()))
    return _digest(items)


def class_code_hash(cls: type, distribution: str | None = None, also: Iterable[str] = ()) -> str:
    """Code hash of plugin class ``cls``: the import closure of its module and of
    the project modules ``also``, and for a plugin of a distribution (its name,
    ``distribution``) the distribution's files."""
    module = cls.__module__
    roots = project_packages()
    if _locate(module, roots) is None:  # a third-party plugin's own package
        roots = plugin_roots(module)
    closure = code_hash([module, *also], roots)
    if distribution is None:
        return closure
    dist = distribution_hash(distribution)
    return _digest([("closure", closure.encode()), ("distribution", dist.encode())])
