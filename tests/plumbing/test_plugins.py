"""The registries with real throw-away plugin distributions on sys.path."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from detectors.registry import registry
from detectors.testing import check_detector, conformance_sequences, run_detector
from plumbing.params import ParamError
from plumbing.plugins import DuplicatePluginError, PluginLoadError, UnknownPluginError

REPO = Path(__file__).resolve().parents[2]

PLUGIN_SOURCE = '''
from dataclasses import dataclass

from detectors.base import Detection

IMPORTED = True


@dataclass(frozen=True)
class CornerParams:
    size: float = 10.0


class CornerDetector:
    """Reports one box in the top-left corner of every frame."""

    Params = CornerParams

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else CornerParams()
        self.seed = seed

    def reset(self, camera):
        pass

    def process(self, frame):
        return [Detection(0.0, 0.0, self.params.size, self.params.size, score=1.0)]
'''


def _install_corner(plugin_dist, dist="airprox-corner", module="corner_plugin"):
    return plugin_dist(
        dist,
        {module: PLUGIN_SOURCE},
        {"airprox.detectors": {"corner": f"{module}:CornerDetector"}},
    )


def test_third_party_plugin_is_listed_without_import_then_created_and_run(plugin_dist):
    _install_corner(plugin_dist)
    specs = registry.available()
    assert "corner" in specs
    assert specs["corner"].source == "airprox-corner 0.1.0"
    assert specs["corner"].target == "corner_plugin:CornerDetector"
    assert "corner_plugin" not in sys.modules, "discovery must not import the plugin"

    detector = registry.create("corner", size=4)
    assert detector.params.size == 4.0
    sequence, _ = conformance_sequences()
    detections = run_detector(detector, sequence)
    assert len(detections) == sequence.n_frames
    assert detections[0][0].x1 == 4.0
    check_detector(registry.get("corner"))


def test_unknown_override_lists_valid_names(plugin_dist):
    _install_corner(plugin_dist)
    with pytest.raises(
        ParamError, match=r"detector 'corner': unknown parameter 'sise'; valid names: size"
    ):
        registry.create("corner", sise=3)


def test_broken_plugin_is_reported_with_its_package_and_others_still_work(plugin_dist):
    _install_corner(plugin_dist)
    plugin_dist(
        "airprox-broken",
        {"broken_plugin": "import does_not_exist_anywhere\n"},
        {"airprox.detectors": {"broken": "broken_plugin:Detector"}},
        version="2.0",
    )
    assert {"broken", "corner", "frame-diff"} <= set(registry.available())
    with pytest.raises(PluginLoadError) as info:
        registry.get("broken")
    message = str(info.value)
    assert "airprox-broken 2.0" in message and "ModuleNotFoundError" in message
    loaded, errors = registry.load_all()
    assert {"corner", "frame-diff"} <= set(loaded) and "broken" not in loaded
    assert any("airprox-broken" in str(e) for e in errors)


def test_plugin_that_is_not_a_detector_is_refused_at_load(plugin_dist):
    plugin_dist(
        "airprox-shapeless",
        {"shapeless_plugin": "class NotADetector:\n    pass\n"},
        {"airprox.detectors": {"shapeless": "shapeless_plugin:NotADetector"}},
    )
    with pytest.raises(PluginLoadError, match=r"airprox-shapeless.*Params must be a dataclass"):
        registry.get("shapeless")


def test_same_name_from_two_places_is_an_error_naming_both(plugin_dist):
    _install_corner(plugin_dist)
    plugin_dist(
        "airprox-impostor",
        {"impostor_plugin": PLUGIN_SOURCE},
        {
            "airprox.detectors": {
                "frame-diff": "impostor_plugin:CornerDetector",
                "corner": "impostor_plugin:CornerDetector",
            }
        },
    )
    assert "frame-diff" not in registry.available()
    with pytest.raises(DuplicatePluginError) as info:
        registry.get("frame-diff")
    assert "in-tree" in str(info.value) and "airprox-impostor" in str(info.value)
    with pytest.raises(DuplicatePluginError, match=r"airprox-corner.*airprox-impostor"):
        registry.get("corner")
    assert len(registry.conflicts()) == 2


def test_in_tree_name_registered_twice_is_an_error():
    from detectors.registry import register

    class Other:
        Params = registry.get("frame-diff").Params

        def reset(self, camera): ...

        def process(self, frame): ...

    with pytest.raises(DuplicatePluginError, match="'frame-diff' is defined twice"):
        register("frame-diff")(Other)


def test_unknown_name_lists_the_available_ones():
    with pytest.raises(
        UnknownPluginError, match=r"unknown detector 'nope'; available: .*frame-diff"
    ):
        registry.get("nope")


def _run_cli(*args, extra_path=None):
    env = dict(os.environ)
    if extra_path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(extra_path), str(REPO)])
    return subprocess.run(
        [sys.executable, "-m", "experiments", *args],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_cli_list_shows_in_tree_and_installed_plugins_with_their_source(plugin_dist):
    root = _install_corner(plugin_dist)
    result = _run_cli("list", extra_path=root)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    corner = next(line for line in lines if line.strip().startswith("corner"))
    assert "airprox-corner 0.1.0" in corner and "corner_plugin:CornerDetector" in corner
    assert any("frame-diff" in line and "in-tree" in line for line in lines)
    assert any("synthetic" in line and "in-tree" in line for line in lines)


def test_cli_list_reports_a_broken_plugin_on_stderr_and_lists_the_rest(plugin_dist):
    root = plugin_dist(
        "airprox-broken",
        {"broken_plugin2": "raise RuntimeError('boom at import')\n"},
        {"airprox.detectors": {"broken2": "broken_plugin2:Detector"}},
    )
    result = _run_cli("list", extra_path=root)
    assert result.returncode == 1
    assert "frame-diff" in result.stdout and "broken2" in result.stdout
    assert "airprox-broken 0.1.0" in result.stderr and "boom at import" in result.stderr


DATASET_SOURCE = """
from dataclasses import dataclass

import numpy as np

from datasets.memory import InMemorySequence
from datasets.model import Camera


@dataclass(frozen=True)
class BlankParams:
    n_frames: int = 3


class BlankDataset:
    Params = BlankParams
    group_columns = ("kind",)

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else BlankParams()
        self.seed = seed

    def sequences(self):
        cam = Camera.from_fov(32, 24, 50.0, 10.0)
        images = [np.zeros((24, 32, 3), np.uint8)] * self.params.n_frames
        return [InMemorySequence("blank-0", cam, images, meta={"kind": "blank"})]
"""


def test_third_party_dataset_plugin_is_listed_and_created(plugin_dist):
    from datasets.registry import registry as datasets

    plugin_dist(
        "airprox-blank",
        {"blank_dataset": DATASET_SOURCE},
        {"airprox.datasets": {"blank": "blank_dataset:BlankDataset"}},
    )
    assert datasets.available()["blank"].source == "airprox-blank 0.1.0"
    assert "blank_dataset" not in sys.modules
    (sequence,) = datasets.create("blank", n_frames=5).sequences()
    assert [f.index for f in sequence.frames()] == [0, 1, 2, 3, 4]
    assert sequence.meta == {"kind": "blank"}
    with pytest.raises(ParamError, match="valid names: n_frames"):
        datasets.create("blank", frames=2)
