"""The code part of the cache keys: a detector's key follows its own code only."""

import shutil
import textwrap
import tomllib
from pathlib import Path

import pytest

from experiments import code_keys, runner
from experiments.code_keys import code_hash, module_files
from experiments.config import parse_config

REPO = Path(__file__).resolve().parents[2]

#: The in-tree detectors by the module that defines them.
DETECTOR_MODULES = {
    "frame-diff": "detectors.framediff",
    "of-foe-dbscan": "detectors.ofdbscan.detector",
    "pf-saa": "detectors.pfsaa.detector",
    "cmo-hmm": "detectors.tbd.detectors",
}


def _tree(root: Path, files: dict[str, str]) -> dict[str, Path]:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return {"pkg": root}


def test_module_files_follow_imports_but_not_what_a_package_reexports(tmp_path):
    roots = _tree(
        tmp_path,
        {
            "pkg/__init__.py": "from pkg.heavy import everything\n",
            "pkg/heavy.py": "everything = 1\n",
            "pkg/a.py": "import numpy\nfrom pkg.b import f\nfrom . import c\n",
            "pkg/b.py": "def f():\n    from .sub.d import g\n    return g\n",
            "pkg/c.py": "",
            "pkg/sub/__init__.py": "",
            "pkg/sub/d.py": "from pkg import heavy_name_in_init\n",
            "pkg/unused.py": "",
        },
    )
    files = module_files("pkg.a", roots)
    # pkg.heavy only through pkg/__init__.py, which `from pkg import <name>` (in
    # pkg.sub.d, inside a function of pkg.b) follows: the name is defined there.
    assert sorted(files) == ["pkg", "pkg.a", "pkg.b", "pkg.c", "pkg.heavy", "pkg.sub", "pkg.sub.d"]
    files = module_files("pkg.c", roots)
    assert sorted(files) == ["pkg", "pkg.c"]  # the package's re-exports are not followed


def test_relative_imports_resolve_against_the_package(tmp_path):
    roots = _tree(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/x/__init__.py": "from .y import z\n",
            "pkg/x/y.py": "from ..w import v\nz = 1\n",
            "pkg/w.py": "v = 1\n",
        },
    )
    assert sorted(module_files("pkg.x", roots)) == ["pkg", "pkg.w", "pkg.x", "pkg.x.y"]


def test_an_unknown_module_is_refused():
    with pytest.raises(ValueError, match=r"'detectors\.nope' has no source file"):
        module_files("detectors.nope")


def _copy_project(dest: Path) -> Path:
    for package in sorted(set(code_keys.project_packages(REPO)) - {"tests"}):
        shutil.copytree(
            REPO / package, dest / package, ignore=shutil.ignore_patterns("__pycache__", "data")
        )
    return dest


@pytest.fixture
def project_copy(tmp_path, monkeypatch):
    """A copy of the project's packages that `code_keys` reads instead of the tree."""
    copy = _copy_project(tmp_path / "copy")
    monkeypatch.setattr(code_keys, "PROJECT_ROOT", copy)
    return copy


def test_a_one_line_change_to_one_detector_changes_only_its_code_hash(project_copy):
    before = {name: code_hash([module]) for name, module in DETECTOR_MODULES.items()}
    dataset_before = code_hash(["datasets.sim.dataset", *runner.JOB_MODULES])
    with (project_copy / "detectors" / "pfsaa" / "particles.py").open("a") as handle:
        handle.write("# one more line\n")
    after = {name: code_hash([module]) for name, module in DETECTOR_MODULES.items()}
    assert after["pf-saa"] != before["pf-saa"]
    assert {n: h for n, h in after.items() if n != "pf-saa"} == {
        n: h for n, h in before.items() if n != "pf-saa"
    }
    assert code_hash(["datasets.sim.dataset", *runner.JOB_MODULES]) == dataset_before


def test_a_change_to_shared_detector_code_changes_the_detectors_that_use_it(project_copy):
    before = {name: code_hash([module]) for name, module in DETECTOR_MODULES.items()}
    with (project_copy / "detectors" / "base.py").open("a") as handle:
        handle.write("# one more line\n")
    after = {name: code_hash([module]) for name, module in DETECTOR_MODULES.items()}
    assert all(after[n] != before[n] for n in DETECTOR_MODULES)


def test_registering_another_detector_changes_no_key(project_copy):
    before = {name: code_hash([module]) for name, module in DETECTOR_MODULES.items()}
    registry = project_copy / "detectors" / "registry.py"
    registry.write_text(registry.read_text().replace('"detectors.tbd",', '"detectors.tbd",\n"x",'))
    assert {name: code_hash([m]) for name, m in DETECTOR_MODULES.items()} == before


def test_a_dataset_change_changes_the_dataset_key_and_so_every_detector_key(project_copy):
    before = code_hash(["datasets.sim.dataset", *runner.JOB_MODULES])
    with (project_copy / "datasets" / "sim" / "sky.py").open("a") as handle:
        handle.write("# one more line\n")
    assert code_hash(["datasets.sim.dataset", *runner.JOB_MODULES]) != before


CONFIG = """
[experiment]
name = "keys"
[dataset]
name = "synthetic"
[dataset.params.sequence]
n_frames = 4
width = 64
height = 48
[detectors]
names = ["frame-diff", "of-foe-dbscan", "dark-blob"]
"""

DARK_BLOB = """
from dataclasses import dataclass


@dataclass(frozen=True)
class P:
    level: int = 25


class DarkBlob:
    Params = P

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else P()

    def reset(self, camera):
        pass

    def process(self, frame):
        return []
"""


def _keys(tmp_path) -> tuple[str, dict[str, str]]:
    config = parse_config(tomllib.loads(CONFIG), source="keys.toml")
    experiment = runner.resolve(config, out=tmp_path / "out")
    return experiment.dataset_key, {n: i.key for n, i in experiment.detectors.items()}


def test_the_runner_keys_each_detector_on_its_own_code(tmp_path, plugin_dist, monkeypatch):
    root = plugin_dist(
        "airprox-keys",
        {"dark_blob": DARK_BLOB},
        {"airprox.detectors": {"dark-blob": "dark_blob:DarkBlob"}},
    )
    dataset_key, keys = _keys(tmp_path)
    # The same code in another directory gives the same keys.
    copy = _copy_project(tmp_path / "copy")
    monkeypatch.setattr(code_keys, "PROJECT_ROOT", copy)
    assert _keys(tmp_path) == (dataset_key, keys)

    with (copy / "detectors" / "framediff.py").open("a") as handle:
        handle.write("# one more line\n")
    changed_dataset_key, changed = _keys(tmp_path)
    assert changed_dataset_key == dataset_key
    assert changed["frame-diff"] != keys["frame-diff"]
    assert {n: changed[n] for n in ("of-foe-dbscan", "dark-blob")} == {
        n: keys[n] for n in ("of-foe-dbscan", "dark-blob")
    }

    # Editing a plugin's source (as in an editable install) changes its key only.
    with (root / "dark_blob.py").open("a") as handle:
        handle.write("# one more line\n")
    _, plugin_changed = _keys(tmp_path)
    assert plugin_changed["dark-blob"] != changed["dark-blob"]
    assert plugin_changed["frame-diff"] == changed["frame-diff"]


def test_a_plugin_key_covers_its_distribution_files(tmp_path, plugin_dist):
    root = plugin_dist(
        "airprox-keys",
        {"dark_blob": DARK_BLOB},
        {"airprox.detectors": {"dark-blob": "dark_blob:DarkBlob"}},
    )
    info = next(root.glob("*.dist-info"))
    (info / "RECORD").write_text("blob_data/weights.bin,,\n")
    (root / "blob_data").mkdir()
    (root / "blob_data" / "weights.bin").write_bytes(b"\x00" * 8)
    _, keys = _keys(tmp_path)
    (root / "blob_data" / "weights.bin").write_bytes(b"\x01" * 8)
    _, changed = _keys(tmp_path)
    assert changed["dark-blob"] != keys["dark-blob"]
    assert changed["frame-diff"] == keys["frame-diff"]
