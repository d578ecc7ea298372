"""The README beside the package documents every parameter with its true default."""

import dataclasses
import json
import re
from pathlib import Path

import pytest

import detectors.egodiff
from detectors.egodiff import EgoDiffParams

README = Path(detectors.egodiff.__file__).with_name("README.md").read_text()
ROWS = dict(re.findall(r"^\| `(\w+)` \| `([^`]+)` \|", README, flags=re.MULTILINE))


def _documented_fields():
    for top in dataclasses.fields(EgoDiffParams):
        value = getattr(EgoDiffParams(), top.name)
        if dataclasses.is_dataclass(value):
            for inner in dataclasses.fields(value):
                yield f"{top.name}.{inner.name}", inner.name, getattr(value, inner.name)
        else:
            yield top.name, top.name, value


@pytest.mark.parametrize(
    ("path", "name", "default"), list(_documented_fields()), ids=lambda v: str(v)
)
def test_every_parameter_is_in_the_readme_with_its_default(path, name, default):
    assert name in ROWS, f"README.md has no row for {path}"
    shown = json.dumps(default) if isinstance(default, str) else repr(default)
    assert ROWS[name] == shown, f"README.md gives {path} = {ROWS[name]}, the code {shown}"


def test_field_names_are_unique_across_stages():
    names = [name for _, name, _ in _documented_fields()]
    assert len(names) == len(set(names))


def test_the_readme_cites_the_method():
    assert "Fast and robust UAV to UAV detection and tracking" in README
    assert "IROS 2016" in README
