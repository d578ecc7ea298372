"""The runner's side of the plugin contract: names defined twice, ``--quick``."""

import tomllib

import pytest

from experiments import runner
from experiments.config import ConfigError, parse_config
from tests.experiments.test_code_keys import DARK_BLOB

CONFIG = """
[experiment]
name = "contract"
[dataset]
name = "synthetic"
[dataset.params.sequence]
n_frames = 4
width = 64
height = 48
[detectors]
names = {names}
"""


@pytest.fixture
def impostor(plugin_dist):
    """A plugin that registers the in-tree name ``frame-diff`` a second time."""
    return plugin_dist(
        "airprox-impostor",
        {"impostor_plugin": DARK_BLOB},
        {"airprox.detectors": {"frame-diff": "impostor_plugin:DarkBlob"}},
    )


def _resolve(tmp_path, names):
    config = parse_config(tomllib.loads(CONFIG.format(names=names)), source="contract.toml")
    return runner.resolve(config, out=tmp_path / "out")


@pytest.mark.parametrize("names", ['"all"', '["frame-diff", "pf-saa"]'])
def test_a_name_defined_twice_is_reported_wherever_it_is_used(tmp_path, impostor, names):
    experiment = _resolve(tmp_path, names)
    assert "frame-diff" not in experiment.detectors and "pf-saa" in experiment.detectors
    error = experiment.load_errors["frame-diff"]
    assert "detector name 'frame-diff' is defined twice: by in-tree" in error
    assert "airprox-impostor 0.1.0 (impostor_plugin:DarkBlob)" in error


def test_a_variant_of_a_name_defined_twice_fails_to_load_too(tmp_path, impostor):
    text = CONFIG.format(names='["fd"]') + '[detectors.variants.fd]\nbase = "frame-diff"\n'
    experiment = runner.resolve(parse_config(tomllib.loads(text), "c.toml"), tmp_path / "out")
    assert "is defined twice" in experiment.load_errors["fd"]


def test_quick_applies_the_datasets_own_quick_params(plugin_dist):
    """--quick uses what the dataset declares, not a field named ``profile``."""
    plugin_dist(
        "airprox-tinyset",
        {
            "tinyset": """
from dataclasses import dataclass


@dataclass(frozen=True)
class P:
    n_frames: int = 1000


class Tiny:
    Params = P
    group_columns = ()
    quick_params = {"n_frames": 5}

    def __init__(self, params=None, *, seed=0):
        self.params = params

    def sequences(self):
        return []
"""
        },
        {"airprox.datasets": {"tinyset": "tinyset:Tiny"}},
    )
    config = parse_config({"dataset": {"name": "tinyset"}}, "c.toml").with_options(quick=True)
    assert config.dataset_params == {"n_frames": 5} and config.name == "paper-quick"


def test_quick_on_a_dataset_without_a_quick_version_says_so():
    config = parse_config({"dataset": {"name": "synthetic"}}, "c.toml")
    with pytest.raises(ConfigError, match="--quick: dataset 'synthetic' has no quick version"):
        config.with_options(quick=True)
    assert parse_config({}, "c.toml").with_options(quick=True).dataset_params == {
        "profile": "quick"
    }


def test_the_aot_scoring_options_come_from_the_config():
    from experiments.scoring import metrics_options

    assert metrics_options(None, "c.toml").aot.same_track is False  # no track ids: any box
    options = metrics_options({"aot": {"same_track": True, "detect_range_m": 250.0}}, "c.toml")
    assert options.aot.same_track is True and options.aot.detect_range_m == 250.0
    with pytest.raises(ConfigError, match="same_trak"):
        metrics_options({"aot": {"same_trak": True}}, "c.toml")
