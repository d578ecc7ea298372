"""Helpers of the README parameter-table tests: a package's README documents each
parameter in a row ``| `name` | `default` | ...`` with the code's default."""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import ModuleType

import pytest

#: A table row's first two cells: the field name and its default, both in backticks.
ROW = re.compile(r"^\| `(\w+)` \| `([^`]+)` \|", flags=re.MULTILINE)


def readme_text(package: ModuleType) -> str:
    """The ``README.md`` beside ``package``'s ``__init__``."""
    return Path(package.__file__).with_name("README.md").read_text()


def readme_rows(package: ModuleType) -> dict[str, str]:
    """Field name -> default as the README's tables show it."""
    return dict(ROW.findall(readme_text(package)))


def documented_fields(
    params: object, groups: Sequence[str] | None = None
) -> Iterator[tuple[str, str, object]]:
    """``(dotted path, field name, default)`` of every parameter of ``params`` (a
    dataclass instance): the fields of its nested parameter groups (only ``groups``
    when given), its plain fields as themselves."""
    for top in dataclasses.fields(params):
        if groups is not None and top.name not in groups:
            continue
        value = getattr(params, top.name)
        if dataclasses.is_dataclass(value):
            for inner in dataclasses.fields(value):
                yield f"{top.name}.{inner.name}", inner.name, getattr(value, inner.name)
        else:
            yield top.name, top.name, value


def check_row(rows: dict[str, str], path: str, name: str, default: object) -> None:
    """Assert that ``rows`` has ``name`` with ``default`` (a string as JSON, as the
    READMEs quote it; anything else as its repr)."""
    assert name in rows, f"README.md has no row for {path}"
    shown = json.dumps(default) if isinstance(default, str) else repr(default)
    assert rows[name] == shown, f"README.md gives {path} = {rows[name]}, the code {shown}"


def readme_table_tests(package: ModuleType, params: object, groups: Sequence[str] | None = None):
    """The two tests of a package's README tables, for a test module to bind:
    every field of ``params`` (`documented_fields`) has a row with its default, and
    no field name stands in two groups (rows are keyed by name)."""
    rows = readme_rows(package)
    fields = list(documented_fields(params, groups))

    @pytest.mark.parametrize(("path", "name", "default"), fields, ids=lambda v: str(v))
    def test_every_parameter_is_in_the_readme_with_its_default(path, name, default):
        check_row(rows, path, name, default)

    def test_field_names_are_unique_across_stages():
        names = [name for _, name, _ in fields]
        assert len(names) == len(set(names)), f"field names in two groups of {type(params)}"

    return (
        test_every_parameter_is_in_the_readme_with_its_default,
        test_field_names_are_unique_across_stages,
    )
