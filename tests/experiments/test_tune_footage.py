"""`tune` on recorded footage: splits by clip, class-aware objective, one tune per folder."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from datasets.halmstad import TEST_CLIPS, VALIDATION_CLIPS
from experiments.config import ConfigError, load_config, parse_config
from experiments.tune import StudyLock, TuneError, resolve_tune, score
from tests.experiments.test_tune import TINY

ROOT = Path(__file__).resolve().parents[2]
HALMSTAD = {
    "experiment": {"name": "footage"},
    "dataset": {"name": "halmstad", "params": {"root": str(ROOT / "datasets/data/halmstad")}},
    "tune": {"trials": 2, "batch": 1, "seed": 5},
}


def test_footage_splits_that_share_clips_are_refused(tmp_path):
    # The default splits differ by seed only, which recorded clips ignore: the test
    # clips would be tuned on.
    data = {**HALMSTAD, "dataset": {**HALMSTAD["dataset"]}}
    data["dataset"]["params"] = {**HALMSTAD["dataset"]["params"], "split": "test"}
    with pytest.raises(ConfigError) as caught:
        resolve_tune("frame-diff", parse_config(data, "footage.toml"), tmp_path / "s")
    message = str(caught.value)
    assert "recorded footage" in message
    assert "V_AIRPLANE_001, V_AIRPLANE_004, V_AIRPLANE_006" in message
    assert "sequences = [...]" in message


def test_footage_is_made_once_per_split_whatever_its_seeds(tmp_path):
    data = {
        **HALMSTAD,
        "splits": {
            "validation": {"seeds": [1, 2, 3], "sequences": ["V_AIRPLANE_010"]},
            "test": {"seeds": [0], "sequences": ["V_AIRPLANE_001"]},
        },
    }
    data["dataset"] = {"name": "halmstad", "params": {**HALMSTAD["dataset"]["params"]}}
    data["dataset"]["params"]["split"] = "all"
    spec = resolve_tune("frame-diff", parse_config(data, "footage.toml"), tmp_path / "s")
    assert not spec.validation.seeded
    assert {seed: [s.id for s in seqs] for seed, seqs in spec.validation.sequences.items()} == {
        1: ["V_AIRPLANE_010"]
    }


def test_the_shipped_footage_tune_config_separates_its_splits(tmp_path):
    spec = resolve_tune(
        "cmo-hmm", load_config(ROOT / "experiments/configs/tune-halmstad.toml"), tmp_path / "s"
    )
    validation = {s.id for seqs in spec.validation.sequences.values() for s in seqs}
    test = {s.id for seqs in spec.test.sequences.values() for s in seqs}
    # The shipped config's lists are the bundled clips' named splits.
    assert validation == set(VALIDATION_CLIPS)
    assert test == set(TEST_CLIPS)


def _tables():
    """Two 2-frame clips: an airplane hit in frame 0 only, a bird hit in both frames."""
    box = {"x0": 10.0, "y0": 10.0, "x1": 20.0, "y1": 20.0}
    truth = pd.DataFrame(
        [
            {
                "sequence": s,
                "frame": k,
                "t": k / 30,
                "target": 0,
                **box,
                "range_m": math.nan,
                "visible": 1.0,
                "ttc_s": math.nan,
                "collision": False,
            }
            for s in ("plane", "bird")
            for k in (0, 1)
        ]
    )
    frames = truth[["sequence", "frame", "t"]].copy()
    detections = pd.DataFrame(
        [
            {"detector": "frame-diff", "sequence": s, "frame": k, **box, "score": 1.0}
            for s, k in (("plane", 0), ("bird", 0), ("bird", 1))
        ]
    ).assign(track=pd.array([pd.NA] * 3, dtype="Int64"))
    return truth, detections, frames


def test_the_objective_on_labelled_footage_ignores_birds(tmp_path):
    spec = resolve_tune("frame-diff", parse_config(TINY, "tiny.toml"), tmp_path / "s")
    truth, detections, frames = _tables()
    labelled = pd.DataFrame({"sequence": ["plane", "bird"], "label": ["airplane", "bird"]})
    out = score(spec, spec.validation, truth, detections, frames, labelled)
    # Hand count: the plane gives TP 1, FN 1; the bird clip neither hits nor misses.
    assert (out["tp"], out["fp"], out["fn"]) == (1, 0, 1)
    assert out["objective"] == pytest.approx(2 / 3)
    # Without label classes every target counts: TP 3, FN 1, F = 6/7.
    plain = score(spec, spec.validation, truth, detections, frames, labelled[["sequence"]])
    assert (plain["tp"], plain["fn"]) == (3, 1)
    assert plain["objective"] == pytest.approx(6 / 7)


def test_one_tune_per_study_folder(tmp_path):
    busy = pytest.raises(TuneError, match=r"in use by another tune \(pid \d+\).*--out")
    with StudyLock(tmp_path / "study"), busy:
        StudyLock(tmp_path / "study")
    # Released on exit: the next tune may go on.
    StudyLock(tmp_path / "study").release()
