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
        ("[experimnt]\nname='x'", "unknown table [experimnt]; valid tables: dataset, detectors"),
        ("[dataset]\nnmae='sim'", "[dataset]: unknown parameter 'nmae'; valid names: name, params"),
        (
            "[experiment]\nseed='one'",
            "[experiment]: parameter 'seed': expected an integer, got str",
        ),
        (
            "[experiment]\nseed=true",
            "[experiment]: parameter 'seed': expected an integer, got bool",
        ),
        (
            "[experiment]\nname='../up'",
            "[experiment]: ExperimentTable.name: must be a plain file name: letters, digits",
        ),
        (
            "[detectors]\nnames='some'",
            '[detectors]: DetectorsTable.names: must be "all" or a non-empty list of detector '
            "names, got 'some'",
        ),
        ("[detectors]\nnames=[]", 'DetectorsTable.names: must be "all" or a non-empty list'),
        (
            "[detectors.params]\nframe-diff=3",
            "[detectors]: parameter 'params'['frame-diff']: expected a table, got int 3",
        ),
        (
            "[detectors.variants.v]\nparams={}",
            '[detectors.variants.v]: VariantTable.base: must be given: base = "<detector>"',
        ),
        (
            "[detectors.variants.v]\nbase='frame-diff'\nparam={}",
            "[detectors]: parameter 'variants'['v']: unknown parameter 'param'; valid names: base",
        ),
        ("[run]\njob_timeout_s=0", "[run]: RunTable.job_timeout_s: must be > 0, got 0.0"),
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


# --- [splits] and [tune] -----------------------------------------------------------


def test_default_splits_are_seeds_1_to_3_and_seed_0():
    from experiments.config import Split

    config = parse_config({}, "x.toml")
    assert config.splits.validation == Split((1, 2, 3))
    assert config.splits.test == Split((0,))


def test_splits_with_seeds_and_sequences():
    from experiments.config import Split

    config = parse_config(
        {
            "splits": {
                "validation": {"seeds": [0], "sequences": ["clip-a", "clip-b"]},
                "test": {"seeds": [0], "sequences": ["clip-c"]},
            }
        },
        "x.toml",
    )
    assert config.splits.validation == Split((0,), ("clip-a", "clip-b"))
    assert config.splits.test == Split((0,), ("clip-c",))


def test_overlapping_seed_splits_name_both():
    with pytest.raises(ConfigError) as info:
        parse_config({"splits": {"validation": {"seeds": [0, 1]}}}, "x.toml")
    message = str(info.value)
    assert "[splits]: Splits.validation: must be disjoint from [splits] test (seed 0)" in message
    assert "both hold seed 0: tuning must not see the test split" in message
    assert message.endswith("got Split(seeds=(0, 1), sequences=None)")


def test_overlapping_sequence_splits_name_the_shared_sequence():
    with pytest.raises(ConfigError, match="both hold seed 0 sequence clip-b"):
        parse_config(
            {
                "splits": {
                    "validation": {"seeds": [0], "sequences": ["clip-a", "clip-b"]},
                    "test": {"seeds": [0], "sequences": ["clip-b"]},
                }
            },
            "x.toml",
        )
    # a test split of every sequence overlaps any validation list on its seed
    with pytest.raises(ConfigError, match=r"Splits\.validation: must be disjoint"):
        parse_config({"splits": {"validation": {"seeds": [0], "sequences": ["a"]}}}, "x.toml")


@pytest.mark.parametrize(
    "splits, message",
    [
        (
            {"validation": {"seeds": []}},
            r"\[splits\]\.validation: Split\.seeds: must be a non-empty list of distinct "
            r"integers, got \(\)",
        ),
        (
            {"validation": {"seeds": [1, 1]}},
            r"Split\.seeds: must be a non-empty list of distinct integers, got \(1, 1\)",
        ),
        ({"validation": {"seeds": [1.5]}}, r"parameter 'seeds'\[0\]: expected an integer"),
        (
            {"validation": {"seed": [1]}},
            r"\[splits\]\.validation: unknown parameter 'seed'; valid names: seeds, sequences",
        ),
        ({"test": {"sequences": "a"}}, r"\[splits\]\.test: parameter 'sequences': expected a list"),
        (
            {"test": {"sequences": []}},
            r"Split\.sequences: must be a non-empty list of distinct sequence ids",
        ),
        ({"train": {"seeds": [4]}}, r"\[splits\]: unknown parameter 'train'; valid names: test"),
    ],
)
def test_bad_splits(splits, message):
    with pytest.raises(ConfigError, match=message):
        parse_config({"splits": splits}, "x.toml")


def test_tune_table_is_checked():
    config = parse_config({"tune": {"trials": 7, "objective": "daa", "batch": 3}}, "x.toml")
    assert (config.tune.trials, config.tune.objective, config.tune.batch) == (7, "daa", 3)
    with pytest.raises(
        ConfigError,
        match=r"^x\.toml: \[tune\]: TuneOptions\.objective: must be one of 'f_score', 'daa', "
        r"got 'fscore'$",
    ):
        parse_config({"tune": {"objective": "fscore"}}, "x.toml")
    with pytest.raises(ConfigError, match=r"TuneOptions\.trials: must be an integer >= 1, got 0$"):
        parse_config({"tune": {"trials": 0}}, "x.toml")
    with pytest.raises(ConfigError, match=r"\[tune\]: unknown parameter 'trails'; valid names"):
        parse_config({"tune": {"trails": 3}}, "x.toml")
