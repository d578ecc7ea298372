"""The shipped experiment configs load, resolve and (Halmstad) run end to end."""

from pathlib import Path

import pandas as pd
import pytest

from experiments.cli import main
from experiments.config import ConfigError, load_config
from experiments.jitter_cmd import load_study
from experiments.runner import resolve

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "experiments" / "configs").glob("*.toml"))


def test_there_is_a_config_per_use():
    assert {p.stem for p in CONFIGS} >= {
        "halmstad",
        "aot-example",
        "paper",
        "sweep-ofdbscan",
        "video-example",
    }


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_every_shipped_config_parses(path):
    # The jitter study adds its [jitter] table to an experiment config.
    study = path.stem == "jitter" or path.stem.endswith("-jitter")
    config = load_study(path)[0] if study else load_config(path)
    assert config.source == str(path)


def test_halmstad_config_resolves_to_the_bundled_clips(tmp_path):
    experiment = resolve(
        load_config(CONFIGS[[p.stem for p in CONFIGS].index("halmstad")]), out=tmp_path
    )
    assert [s.id for s in experiment.sequences] == [
        "V_AIRPLANE_001",
        "V_AIRPLANE_004",
        "V_AIRPLANE_006",
    ]
    assert experiment.group_columns == ("label", "clip")


def test_aot_example_without_data_names_the_missing_file(tmp_path):
    path = CONFIGS[[p.stem for p in CONFIGS].index("aot-example")]
    with pytest.raises(ConfigError, match=r"groundtruth\.json"):
        resolve(load_config(path), out=tmp_path)


def test_halmstad_clip_runs_end_to_end_grouped_by_label_and_clip(tmp_path):
    config = tmp_path / "one-clip.toml"
    config.write_text(
        '[experiment]\nname = "halmstad-one"\n[dataset]\nname = "halmstad"\n'
        '[dataset.params]\nclips = ["V_AIRPLANE_004"]\n'
        '[detectors]\nnames = ["frame-diff", "cmo-hmm"]\n'
    )
    out = tmp_path / "out"
    assert main(["run", "all", "--config", str(config), "--out", str(out)]) == 0
    for name in (
        "comparison",
        "frame-diff/by_label",
        "frame-diff/by_clip",
        "cmo-hmm/by_clip",
        "false_alarms",
        "detection_probability_size",
        "timing",
        "clips",
        "clip_summary",
        "false_alarms_by_class",
    ):
        assert (out / "tables" / f"{name}.csv").is_file(), name
    by_clip = pd.read_csv(out / "tables" / "frame-diff" / "by_clip.csv")
    assert list(by_clip["clip"]) == ["V_AIRPLANE_004"] and by_clip["frames"].iloc[0] == 319
    # An airplane clip has no ignored class: the class-aware counts are the plain ones.
    clips = pd.read_csv(out / "tables" / "clips.csv").set_index("detector")
    assert clips.loc["frame-diff", "label"] == "airplane"
    for column in ("tp", "fp", "fn"):
        assert clips.loc["frame-diff", column] == by_clip[column].iloc[0], column
    assert (out / "figures" / "f_score_by_label.png").is_file()
    assert (out / "figures" / "examples.png").is_file()
    assert (out / "report.pdf").is_file()


def test_paper_config_is_what_run_all_runs_without_a_config():
    """paper.toml writes out the defaults, the paper's counting convention
    (min_target_px; README "What it finds") included."""
    from experiments.config import ExperimentConfig
    from experiments.scoring import metrics_options

    written = load_config(Path(CONFIGS[0]).parent / "paper.toml")
    default = ExperimentConfig()
    assert (written.name, written.seed, written.dataset) == (default.name, 0, default.dataset)
    ours = metrics_options(written.metrics, "paper.toml")
    assert ours == metrics_options(default.metrics, "defaults")
    assert ours.match.min_target_px == 8.0
    assert written.splits == default.splits  # validation seeds 1-3, test seed 0
