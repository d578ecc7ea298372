import pytest

from experiments.config import ConfigError, ExperimentConfig, load_config, parse_config


def _write(tmp_path, text):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    return path


def test_full_config_is_read(tmp_path):
    path = _write(
        tmp_path,
        """
[experiment]
name = "tiny"
seed = 3
[dataset]
name = "synthetic"
[dataset.params]
motions = ["diagonal"]
[detectors]
names = ["frame-diff"]
[detectors.params.frame-diff]
threshold = 20.0
[detectors.variants.frame-diff-strict]
base = "frame-diff"
params = { threshold = 40.0 }
[metrics]
rule = "aot"
[run]
job_timeout_s = 60
""",
    )
    config = load_config(path)
    assert config == ExperimentConfig(
        name="tiny",
        seed=3,
        dataset="synthetic",
        dataset_params={"motions": ["diagonal"]},
        detectors=("frame-diff",),
        detector_params={"frame-diff": {"threshold": 20.0}},
        variants={"frame-diff-strict": ("frame-diff", {"threshold": 40.0})},
        metrics={"rule": "aot"},
        job_timeout_s=60.0,
        source=str(path),
    )


def test_defaults_are_the_paper_experiment():
    config = parse_config({}, source="x")
    assert (config.name, config.dataset, config.detectors) == ("paper", "sim", None)
    quick = config.with_options(quick=True, seed=5)
    assert quick.name == "paper-quick" and quick.seed == 5
    assert quick.dataset_params == {"profile": "quick"}


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[experimnt]\nname='x'", "unknown key 'experimnt' in top level; valid keys: dataset"),
        ("[dataset]\nnmae='sim'", "unknown key 'nmae' in [dataset]; valid keys: name, params"),
        ("[experiment]\nseed='one'", "[experiment] seed must be an integer, got str 'one'"),
        ("[experiment]\nseed=true", "[experiment] seed must be an integer, got bool"),
        ("[experiment]\nname='../up'", "must be a plain file name"),
        ("[detectors]\nnames='some'", 'names must be "all" or a non-empty list'),
        ("[detectors]\nnames=[]", 'names must be "all" or a non-empty list'),
        ("[detectors.params]\nframe-diff=3", "[detectors.params.frame-diff] must be a table"),
        ("[run]\njob_timeout_s=0", "job_timeout_s must be > 0"),
        ("dataset = 3", "[dataset] must be a table"),
        ("[dataset\nname='x'", "is not valid TOML"),
    ],
)
def test_bad_configs_name_the_file_and_key(tmp_path, text, fragment):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(path) in str(info.value)
    assert fragment in str(info.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
