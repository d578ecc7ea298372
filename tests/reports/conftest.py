"""A tiny experiment, run once, whose report the report tests look at."""

from pathlib import Path

import pytest

from experiments.cli import main

CONFIG = """
[experiment]
name = "tiny-report"
seed = 1
[dataset]
name = "synthetic"
[dataset.params]
motions = ["left-to-right", "diagonal", "top-to-bottom"]
[dataset.params.sequence]
n_frames = 30
width = 160
height = 120
blob_size = [12.0, 8.0]
blob_speed = 2.0
[detectors]
names = ["frame-diff", "cmo-hmm"]
"""


@pytest.fixture(scope="session")
def tiny_report(tmp_path_factory) -> Path:
    """The results directory of a run of two detectors on three synthetic clips
    (no ranges: the synthetic dataset has none), report included."""
    root = tmp_path_factory.mktemp("tiny-report")
    config = root / "tiny.toml"
    config.write_text(CONFIG)
    out = root / "out"
    assert main(["run", "all", "--config", str(config), "--out", str(out), "--jobs", "1"]) == 0
    return out
