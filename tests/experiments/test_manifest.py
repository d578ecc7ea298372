"""The typed manifest: written and read by the store, old versions read or refused."""

import json

import pytest

from experiments.cli import main
from experiments.manifest import (
    MANIFEST_VERSION,
    DatasetEntry,
    DetectorEntry,
    ErrorEntry,
    ExperimentEntry,
    JobEntry,
    Manifest,
    ManifestError,
)
from experiments.store import ResultStore

#: A manifest as the code before the version field wrote it (version 1).
VERSION_1 = {
    "code_version": "0123456789abcdef",
    "dataset": {
        "group_columns": ["motion"],
        "key": "datasetkey",
        "meta": {"s1": {"motion": "diagonal"}},
        "name": "synthetic",
        "params": {"n": 1},
        "params_hash": "ph",
        "sequences": ["s1"],
    },
    "detectors": {
        "frame-diff": {
            "base": "frame-diff",
            "key": "detkey",
            "params": {"threshold": 25.0},
            "params_hash": "dh",
            "source": "in-tree",
        }
    },
    "experiment": {"config": "tiny.toml", "name": "tiny", "seed": 1},
    "failed_to_load": {},
    "jobs": {
        "frame-diff/s1": {
            "detections": 3,
            "frames": 10,
            "key": "detkey",
            "seconds": 0.5,
            "status": "ok",
        }
    },
    "metrics": {"pr_points": 21},
    "warnings": {"s1": ["a warning"]},
}


def _manifest() -> Manifest:
    return Manifest(
        experiment=ExperimentEntry("tiny", 1, "tiny.toml"),
        dataset=DatasetEntry("synthetic", {"n": 1}, "ph", "dk", "code", ("m",), ("s1",), {}),
        detectors={"d": DetectorEntry({"a": 1}, "h", "d", "in-tree", "c0de", "k")},
        metrics={"pr_points": 21},
        jobs={
            "d/s1": JobEntry(status="ok", key="k", frames=10, detections=2, seconds=0.1),
            "d/s2": JobEntry(status="failed", key="k", error="boom", traceback="tb"),
        },
        dataset_errors={"s3": ErrorEntry("unreadable", "tb")},
    )


def test_the_store_writes_and_reads_the_same_manifest(tmp_path):
    store = ResultStore(tmp_path)
    manifest = _manifest()
    store.write_manifest(manifest)
    data = json.loads(store.manifest_path.read_text())
    assert data["version"] == MANIFEST_VERSION
    assert data["jobs"]["d/s2"] == {
        "status": "failed",
        "key": "k",
        "error": "boom",
        "traceback": "tb",
    }
    assert store.read_manifest() == manifest


def test_a_version_1_manifest_is_read(tmp_path):
    store = ResultStore(tmp_path)
    store.manifest_path.write_text(json.dumps(VERSION_1))
    manifest = store.read_manifest()
    assert manifest.version == MANIFEST_VERSION  # written back as the current version
    assert manifest.dataset.code == "0123456789abcdef"  # its code_version
    assert manifest.detectors["frame-diff"].code == ""  # version 1 had none
    assert manifest.jobs["frame-diff/s1"] == JobEntry(
        status="ok", key="detkey", frames=10, detections=3, seconds=0.5
    )
    assert manifest.warnings == {"s1": ["a warning"]}
    assert store.owner() == {
        "name": "tiny",
        "seed": 1,
        "config": "tiny.toml",
        "dataset": "synthetic",
    }


def test_another_version_is_refused_naming_the_file_and_the_readable_versions(tmp_path, capsys):
    store = ResultStore(tmp_path)
    store.manifest_path.write_text(json.dumps({**VERSION_1, "version": 99}))
    with pytest.raises(
        ManifestError,
        match=r"manifest.json: manifest has version 99; this airprox reads versions 1, 2",
    ):
        store.read_manifest()
    # The report command says so; a run refuses to overwrite it without --force.
    assert main(["report", str(tmp_path)]) == 2
    assert "manifest has version 99" in capsys.readouterr().err
    with pytest.raises(ManifestError, match="version 99"):
        store.claim("tiny", "synthetic", "tiny.toml")
    store.claim("tiny", "synthetic", "tiny.toml", force=True)
    assert not store.manifest_path.exists()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda m: m["dataset"].pop("key"), r"dataset: missing field 'key'"),
        (
            lambda m: m["experiment"].update(seed="one"),
            r"experiment\.seed: expected int, got 'one'",
        ),
        (
            lambda m: m["jobs"]["frame-diff/s1"].update(colour=1),
            r"jobs\['frame-diff/s1'\]: unknown field\(s\) \['colour'\]",
        ),
        (lambda m: m.pop("code_version"), r"manifest has no version field"),
    ],
)
def test_a_damaged_manifest_names_the_field(tmp_path, edit, message):
    data = json.loads(json.dumps(VERSION_1))
    edit(data)
    path = tmp_path / "manifest.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ManifestError, match=message):
        ResultStore(tmp_path).read_manifest()
