"""The jitter study command: config checks, the level's jitter in
pixels, an end-to-end run on a tiny grid."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from datasets.sim import SimParams
from datasets.sim.jitter import make_jitter
from datasets.sim.scene import sim_camera
from experiments.cli import main
from experiments.config import ConfigError, parse_config
from experiments.jitter_cmd import level_params, load_study, parse_jitter
from plumbing.params import make_params

SHIPPED = Path(__file__).resolve().parents[2] / "experiments" / "configs" / "jitter.toml"

TINY = """
[experiment]
name = "jitter-tiny"
[dataset]
name = "sim"
[dataset.params]
scenarios = ["crossing"]
environments = ["ocean"]
clouds = ["no"]
altitudes = ["same"]
[detectors]
names = ["frame-diff"]
[jitter]
levels_px = [3.0, 0.0]
"""


def test_shipped_study_has_five_levels_to_4px_and_every_detector_with_registration():
    config, spec = load_study(SHIPPED)
    assert len(spec["levels_px"]) >= 5 and spec["levels_px"][0] == 0
    assert spec["levels_px"][-1] >= 4
    assert set(config.dataset_params["scenarios"]) == {"head-on", "crossing"}
    assert {"cmo-hmm-registered", "cmo-viterbi-registered", "pf-saa"} <= set(config.detectors)


def test_a_level_is_its_rms_in_pixels_of_the_focal_length():
    """The attitude jitter of a 2 px level, drawn over a long span, moves the
    image centre by 2 px RMS in pitch (fx times the angle) within 5 %."""
    config, spec = load_study(SHIPPED)
    config = config.with_options(quick=True)
    params = make_params(SimParams, level_params(config, spec, 2.0), "t")
    fx = sim_camera(params).fx
    jit = make_jitter(params.attitude_jitter, 0.0, 3000.0, 15.0, np.random.default_rng(0))
    pitch = jit.at(np.arange(0, 3000.0, 1 / 15.0))[:, 1]
    assert fx * pitch.std() == pytest.approx(2.0, rel=0.05)
    a, v = params.attitude_jitter.airframe_deg_rms, params.attitude_jitter.vibration_deg_rms
    assert a == pytest.approx(v)  # half the power each
    assert math.hypot(a, v) == pytest.approx(math.degrees(2.0 / fx))


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({}, "needs a \\[jitter\\] table"),
        (
            {"jitter": {"levels_px": [0.0, -1.0]}},
            r"\[jitter\]: JitterStudy\.levels_px: must be a tuple whose elements are each a "
            r"finite number >= 0, got \(0\.0, -1\.0\)",
        ),
        (
            {"jitter": {"levels_px": [1.0, 1.0]}},
            r"JitterStudy\.levels_px: must be a list of distinct",
        ),
        ({"jitter": {"levels_px": []}}, r"JitterStudy\.levels_px: must be a non-empty list"),
        ({"jitter": {}}, r"JitterStudy\.levels_px: must be a non-empty list"),
        (
            {"jitter": {"levels_px": [1.0], "vibration_share": 2}},
            r"JitterStudy\.vibration_share: must be in \[0, 1\], got 2\.0",
        ),
        (
            {"jitter": {"levels_px": [1.0], "colour": 1}},
            r"\[jitter\]: unknown parameter 'colour'; valid names: airframe_corner_hz, levels_px",
        ),
    ],
)
def test_bad_jitter_tables_name_the_key_and_range(table, message):
    with pytest.raises(ConfigError, match=message):
        parse_jitter({"experiment": {"name": "x"}, **table}, "study.toml")


def test_a_vibration_above_nyquist_is_refused_by_the_dataset():
    data, spec = parse_jitter({"jitter": {"levels_px": [1.0], "vibration_hz": 40.0}}, "study.toml")
    config = parse_config(data, "study.toml")
    with pytest.raises(ValueError, match=r"vibration_hz.*Nyquist"):
        make_params(SimParams, level_params(config, spec, 1.0), "dataset 'sim'")


def test_tiny_study_runs_end_to_end_and_resumes(tmp_path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    out = tmp_path / "out"
    args = ["jitter", "--config", str(path), "--quick", "--out", str(out), "--no-report"]
    assert main(args) == 0
    summary = pd.read_csv(out / "jitter_summary.csv")
    assert list(summary["level_px"]) == [0.0, 3.0]
    assert set(summary["detector"]) == {"frame-diff"}
    assert {"f_score", "warning_s", "detected"} <= set(summary.columns)
    by_range = pd.read_csv(out / "jitter_pd_range.csv")
    assert set(by_range["level_px"]) == {0.0, 3.0}
    first = (out / "jitter_summary.csv").read_bytes()
    assert main(args) == 0  # a second run takes everything from the store
    assert (out / "jitter_summary.csv").read_bytes() == first
    assert "0 jobs" in capsys.readouterr().err


def test_unknown_config_file_is_a_usage_error(tmp_path):
    assert main(["jitter", "--config", str(tmp_path / "none.toml")]) == 2
