"""The README beside the package documents every `ownship` and `horizon` parameter
with its true default."""

import dataclasses
import json
import re
from pathlib import Path

import pytest

import detectors.ofownship
from detectors.ofownship import OFOwnshipParams

README = Path(detectors.ofownship.__file__).with_name("README.md").read_text()
ROWS = dict(re.findall(r"^\| `(\w+)` \| `([^`]+)` \|", README, flags=re.MULTILINE))


def _fields():
    params = OFOwnshipParams()
    for group in ("ownship", "horizon"):
        value = getattr(params, group)
        for inner in dataclasses.fields(value):
            yield inner.name, getattr(value, inner.name)


@pytest.mark.parametrize(("name", "default"), list(_fields()), ids=lambda v: str(v))
def test_every_parameter_is_in_the_readme_with_its_default(name, default):
    assert name in ROWS, f"README.md has no row for `{name}`"
    shown = ROWS[name]
    expected = json.dumps(default) if isinstance(default, str) else repr(default)
    assert shown == expected, f"README.md shows `{name}` = {shown}, the code has {expected}"


def test_the_fallback_parameters_are_of_foe_dbscans():
    from detectors.ofdbscan import OFDBSCANParams

    assert OFOwnshipParams().ofdbscan == OFDBSCANParams()
