"""The README's examples are the files the tests run, and the plugin example works."""

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from datasets.memory import InMemorySequence
from datasets.model import Camera
from detectors.registry import registry
from detectors.testing import check_detector, run_detector
from plumbing.params import ParamError, search_space

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "airprox-spot"
BLOCK = re.compile(r"<!-- file: (?P<path>\S+) -->\n```\w*\n(?P<body>.*?)```", re.DOTALL)


def _readme_blocks() -> dict[str, str]:
    text = (REPO / "README.md").read_text()
    return {m["path"]: m["body"] for m in BLOCK.finditer(text)}


def test_readme_shows_the_two_quick_start_commands():
    text = (REPO / "README.md").read_text()
    assert "python -m experiments run all" in text
    assert "python -m tox" in text


@pytest.mark.parametrize(
    "path", ["examples/airprox-spot/airprox_spot.py", "examples/airprox-spot/pyproject.toml"]
)
def test_readme_example_is_the_tested_file(path):
    blocks = _readme_blocks()
    assert path in blocks, f"README.md has no block marked <!-- file: {path} -->"
    assert blocks[path] == (REPO / path).read_text()


def test_plugin_example_installs_lists_conforms_and_runs(plugin_dist):
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text())
    entry_points = project["project"]["entry-points"]
    plugin_dist(
        project["project"]["name"],
        {"airprox_spot": (EXAMPLE / "airprox_spot.py").read_text()},
        entry_points,
        version=project["project"]["version"],
    )
    spec = registry.available()["spot"]
    assert spec.source == "airprox-spot 0.1.0"
    cls = registry.get("spot")
    check_detector(cls)
    # A bright 3x3 spot on a flat frame is found where it is; a flat frame gives nothing.
    image = np.full((48, 64, 3), 90, np.uint8)
    spot = image.copy()
    spot[20:23, 30:33] = 200
    sequence = InMemorySequence("s", Camera.from_fov(64, 48, 50.0, 10.0), [image, spot])
    flat, (found,) = run_detector(registry.create("spot"), sequence)
    assert flat == []
    # The box (kernel_px = 9 wide) holds the spot, pixels 30-32 x 20-22.
    assert found.x0 <= 30 and found.x1 >= 33 and found.y0 <= 20 and found.y1 >= 23
    assert found.width == found.height == 9.0
    namespace: dict = {}
    exec((EXAMPLE / "test_spot.py").read_text(), namespace)  # the example's own test
    namespace["test_spot_detector_conforms"]()
    # Its declared constraints refuse bad values in the one format, its search
    # space is the declared one.
    with pytest.raises(ParamError, match=r"SpotParams\.kernel_px: must be an integer >= 1, got 0$"):
        registry.create("spot", kernel_px=0)
    with pytest.raises(ParamError, match=r"SpotParams\.kernel_px: must be odd, got 8$"):
        registry.create("spot", kernel_px=8)
    with pytest.raises(ParamError, match=r"SpotParams\.min_contrast: must be in \[0, 255\]"):
        registry.create("spot", min_contrast=300.0)
    assert search_space(cls.Params)["kernel_px"].ends() == (3, 21)


def test_a_plain_frozen_dataclass_still_works_as_params(plugin_dist):
    """The README: a plugin's Params need not use `param`; overrides are still
    type-checked, and the conformance suite passes."""
    source = (EXAMPLE / "airprox_spot.py").read_text()
    start, end = source.index("@dataclass(frozen=True)"), source.index("class SpotDetector")
    plain = (
        "@dataclass(frozen=True)\n"
        "class SpotParams:\n"
        "    kernel_px: int = 9\n"
        "    min_contrast: float = 40.0\n\n\n"
    )
    plugin_dist(
        "airprox-plain-spot",
        {"airprox_plain_spot": source[:start] + plain + source[end:]},
        {"airprox.detectors": {"plain-spot": "airprox_plain_spot:SpotDetector"}},
    )
    cls = registry.get("plain-spot")
    assert not hasattr(cls.Params, "__post_init__")
    check_detector(cls)
    assert registry.create("plain-spot", kernel_px=5).params.kernel_px == 5
    with pytest.raises(ParamError, match="parameter 'kernel_px': expected an integer"):
        registry.create("plain-spot", kernel_px="five")
