"""The DAA experiment end to end on a tiny grid, its configs and its errors."""

import argparse
from pathlib import Path

import pandas as pd
import pytest

from experiments.cli import main
from experiments.config import load_config
from experiments.run_cmd import DAA_CONFIG, _configs
from experiments.runner import resolve

CONFIGS = Path(__file__).resolve().parents[2] / "experiments" / "configs"

TINY = """
[experiment]
name = "daa-tiny"
[dataset]
name = "sim"
[dataset.params]
profile = "quick"
encounters = "daa"
environments = ["ocean"]
clouds = ["no"]
scenarios = ["head-on", "climbing"]
altitudes = ["same"]
include_none = {none}
none_flights = {flights}
[dataset.params.quick]
frames = 24
[detectors]
names = ["frame-diff"]
[metrics.daa]
enabled = true
target_false_alarms_per_hour = {target}
"""


def _write(tmp_path, none="true", flights=2, target=0.5):
    path = tmp_path / "tiny.toml"
    path.write_text(
        TINY.format(none=none, flights=1 if none == "false" else flights, target=target)
    )
    return str(path)


def test_tiny_daa_run_writes_the_daa_tables(tmp_path):
    out = tmp_path / "out"
    code = main(["run", "all", "--config", _write(tmp_path), "--out", str(out), "--jobs", "1"])
    assert code == 0
    tables = out / "tables" / "daa"
    for name in ("operating_points", "false_alarms", "summary", "encounters", "aot_edr", "soc"):
        assert (tables / f"{name}.csv").exists(), name
    points = pd.read_csv(tables / "operating_points.csv")
    assert points["detector"].tolist() == ["frame-diff"]
    # 2 flights x 24 frames at 15 fps = 3.2 s of intruder-free footage.
    assert float(points["hours"].iloc[0]) == pytest.approx(2 * 24 / 15 / 3600, rel=1e-3)
    summary = pd.read_csv(tables / "summary.csv")
    # 24-frame quick windows: 12.5 s of warning is never possible.
    assert summary["encounters"].iloc[0] == 2 and summary["possible"].iloc[0] == 0
    assert (out / "figures" / "daa_soc.png").exists()
    # Not the paper's grid: no paper layouts, scores by group column instead.
    assert not (out / "tables" / "frame-diff" / "table1.csv").exists()
    assert (out / "tables" / "frame-diff" / "by_scenario.csv").exists()
    caption = (tables / "summary.md").read_text().splitlines()[0]
    assert "false track =" in caption and "censored" in caption


def test_operating_point_without_intruder_free_footage_is_a_usage_error(tmp_path, capsys):
    path = _write(tmp_path, none="false")
    assert main(["run", "all", "--config", path, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "[metrics.daa]" in err and "include_none" in err


@pytest.mark.parametrize("target", [0, -1.0])
def test_target_rate_must_be_positive(tmp_path, capsys, target):
    path = _write(tmp_path, target=target)
    assert main(["run", "all", "--config", path, "--out", str(tmp_path / "o")]) == 2
    assert "target_false_alarms_per_hour" in capsys.readouterr().err


def _args(**kw):
    base = dict(targets=["all"], config=None, out=None, seed=None, quick=False, no_daa=False)
    return argparse.Namespace(**{**base, **kw})


def test_run_all_is_the_paper_then_the_daa_experiment():
    names = [c.name for c, _ in _configs(_args())]
    assert names == ["paper", "daa"]
    assert [c.name for c, _ in _configs(_args(quick=True))] == ["paper-quick", "daa-quick"]
    assert [c.name for c, _ in _configs(_args(no_daa=True))] == ["paper"]
    outs = [o for _, o in _configs(_args(out=Path("r/x")))]
    assert outs == [Path("r/x"), Path("r/x-daa")]
    assert [c.name for c, _ in _configs(_args(targets=["frame-diff"]))] == ["paper"]


@pytest.mark.parametrize("name", ["daa", "daa-full"])
def test_daa_configs_resolve(tmp_path, name):
    experiment = resolve(load_config(CONFIGS / f"{name}.toml").with_options(quick=True), tmp_path)
    seqs = experiment.sequences
    nones = [s for s in seqs if s.scenario == "none"]
    assert len(seqs) - len(nones) == 4 * 3 * (7 + 7 + 5)
    assert len(nones) == 4 * (3 if name == "daa" else 12)
    assert experiment.metrics_options.daa.enabled
    assert DAA_CONFIG == CONFIGS / "daa.toml"
