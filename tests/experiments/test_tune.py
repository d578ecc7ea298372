"""`python -m experiments tune`: studies on tiny synthetic sequences.

Trials run in this process (`run_job` one job after the other) except where the
command line is tested; the known answers are the study's own records (resumed
and uninterrupted studies must agree trial by trial) and the metrics engine's
scores of a normal `run`.
"""

from __future__ import annotations

import json
from dataclasses import replace

import pandas as pd
import pytest

from experiments.cli import main
from experiments.config import ConfigError, load_config, parse_config
from experiments.jobs import run_job
from experiments.tune import (
    DEFAULTS,
    INTERRUPTED,
    TruthOnce,
    TuneError,
    completed,
    default_values,
    evaluate,
    generalises,
    open_study,
    resolve_tune,
    run_study,
    trial_params,
    write_outputs,
)

TINY = {
    "experiment": {"name": "tiny"},
    "dataset": {
        "name": "synthetic",
        "params": {"sequence": {"n_frames": 6, "width": 64, "height": 48}},
    },
    "splits": {"validation": {"seeds": [1, 2]}, "test": {"seeds": [0]}},
    "tune": {"trials": 4, "batch": 1, "seed": 5},
}
TINY_TOML = """
[experiment]
name = "tiny"
[dataset]
name = "synthetic"
[dataset.params.sequence]
n_frames = 6
width = 64
height = 48
[splits]
validation = { seeds = [1, 2] }
test = { seeds = [0] }
[tune]
trials = 2
batch = 2
seed = 5
"""


class Serial:
    """Runs jobs in this process, one after the other; remembers their seeds."""

    def __init__(self):
        self.seeds = set()

    def __call__(self, jobs):
        for job in jobs:
            self.seeds.add(job.seed)
            yield run_job(job)


def spec_for(tmp_path, name="study", detector="frame-diff", **tune):
    data = {**TINY, "tune": {**TINY["tune"], **tune}}
    return resolve_tune(detector, parse_config(data, "tiny.toml"), tmp_path / name)


def trials_of(study):
    return [(t.number, t.params, t.value) for t in completed(study)]


def test_tuning_sees_the_validation_split_only(tmp_path):
    spec = spec_for(tmp_path)
    executor = Serial()
    study = run_study(spec, 2, executor)
    assert executor.seeds == {1, 2}
    assert len(completed(study)) == 2
    paths = write_outputs(spec, study, executor, "test")
    assert executor.seeds == {0, 1, 2}  # the test split, once, after tuning
    summary = pd.read_csv(paths["summary"].with_suffix(".csv"))
    best = study.best_trial
    assert list(summary["parameters"]) == ["defaults", f"best (trial {best.number})"]
    gap = summary["validation_objective"] - summary["test_objective"]
    assert summary["gap_objective"].tolist() == pytest.approx(gap.tolist())
    assert summary["validation_objective"].iloc[1] == pytest.approx(study.best_value)
    assert summary["validation_objective"].iloc[0] == pytest.approx(study.trials[0].value)
    history = pd.read_csv(paths["history"])
    assert list(history["number"]) == [0, 1]
    assert {"param.threshold", "param.min_area", "f_score", "precision"} <= set(history.columns)
    assert paths["figure"].stat().st_size > 0


def test_trial_0_is_the_defaults_and_the_summary_sets_them_beside_the_best(tmp_path):
    # FrameDiffParams' defaults, written out, with the config's override of one
    data = {**TINY, "detectors": {"params": {"frame-diff": {"threshold": 30.0}}}}
    spec = resolve_tune("frame-diff", parse_config(data, "t.toml"), tmp_path / "s")
    expected = {"threshold": 30.0, "blur_sigma": 1.0, "merge_px": 2, "min_area": 16}
    assert default_values(spec) == expected
    executor = Serial()
    study = run_study(spec, 3, executor)
    first = study.trials[0]
    assert first.params == expected and first.user_attrs[DEFAULTS] is True
    assert not any(t.user_attrs.get(DEFAULTS) for t in study.trials[1:])
    # its objective is the defaults' F on validation, scored directly
    (direct,) = evaluate(spec, spec.validation, [trial_params(spec, {})], Serial())
    assert first.value == direct["objective"]
    assert study.best_value >= first.value
    paths = write_outputs(spec, study, executor, "test")
    summary = pd.read_csv(paths["summary"].with_suffix(".csv"))
    (test_defaults,) = evaluate(spec, spec.test, [trial_params(spec, {})], Serial())
    (test_best,) = evaluate(spec, spec.test, [trial_params(spec, study.best_params)], Serial())
    assert summary["validation_objective"].tolist() == pytest.approx(
        [direct["objective"], study.best_value]
    )
    assert summary["test_objective"].tolist() == pytest.approx(
        [test_defaults["objective"], test_best["objective"]]
    )
    assert summary["test_f_score"].iloc[0] == pytest.approx(test_defaults["f_score"])
    text = paths["summary"].read_text()
    said = "The best trial generalises" if generalises(summary) else "does not generalise"
    assert said in text
    assert generalises(summary) == (test_best["objective"] >= test_defaults["objective"])


def test_defaults_outside_the_search_space_are_scored_apart(tmp_path):
    data = {**TINY, "tune": {**TINY["tune"], "space": {"frame-diff": {
        "threshold": {"low": 40.0, "high": 50.0}}}}}  # fmt: skip
    spec = resolve_tune("frame-diff", parse_config(data, "t.toml"), tmp_path / "s")
    executor = Serial()
    study = run_study(spec, 2, executor)
    assert not any(t.user_attrs.get(DEFAULTS) for t in study.trials)
    assert all(40.0 <= t.params["threshold"] <= 50.0 for t in study.trials)
    paths = write_outputs(spec, study, executor, "test")
    summary = pd.read_csv(paths["summary"].with_suffix(".csv"))
    (direct,) = evaluate(spec, spec.validation, [trial_params(spec, {})], Serial())
    assert summary["validation_objective"].iloc[0] == pytest.approx(direct["objective"])
    assert "outside the search space" in paths["summary"].read_text()


def test_a_split_sequence_computes_its_truth_once_per_process(tmp_path):
    spec = spec_for(tmp_path)
    one, two = spec.validation.sequences[1][0], spec.validation.sequences[2][0]
    assert one.id == two.id and one.key != two.key  # same id, other seed's world
    calls = []
    inner = one.sequence

    class Counting(type(inner)):
        def truth(self):
            calls.append(1)
            return super().truth()

    counted = TruthOnce(inner, one.key + "-counted")
    counted.sequence = Counting.__new__(Counting)
    counted.sequence.__dict__.update(inner.__dict__)
    first = counted.truth()
    first.loc[:, "x0"] = -1.0  # a caller's change does not reach the next caller
    second = counted.truth()
    assert len(calls) == 1
    pd.testing.assert_frame_equal(second, inner.truth())
    assert [f.index for f in counted.frames()] == [f.index for f in inner.frames()]


def test_same_seed_same_trials_other_seed_other_trials(tmp_path):
    a = run_study(spec_for(tmp_path, "a"), 3, Serial())
    b = run_study(spec_for(tmp_path, "b"), 3, Serial())
    c = run_study(spec_for(tmp_path, "c", seed=6), 3, Serial())
    assert trials_of(a) == trials_of(b)
    assert [t[1] for t in trials_of(a)] != [t[1] for t in trials_of(c)]


def test_interrupted_tune_resumes_with_its_finished_trials(tmp_path):
    uninterrupted = trials_of(run_study(spec_for(tmp_path, "whole"), 4, Serial()))

    def stop_after_two(study, trial):
        if len(completed(study)) == 2:
            raise KeyboardInterrupt

    spec = spec_for(tmp_path, "stopped")
    with pytest.raises(KeyboardInterrupt):
        run_study(spec, 4, Serial(), callbacks=[stop_after_two])
    first = trials_of(open_study(spec))
    assert first == uninterrupted[:2]
    # kill -9 in the middle of a trial leaves it running in the database
    open_study(spec).ask(spec.distributions)
    resumed = run_study(spec, 4, Serial())
    assert trials_of(resumed)[:2] == first
    assert len(completed(resumed)) == 4
    left = [t for t in resumed.trials if t.user_attrs.get(INTERRUPTED)]
    assert len(left) == 1 and left[0].state.name == "FAIL"
    # the sampler is seeded by the trials done, so the resumed study asks what the
    # uninterrupted one asked
    assert [(p, v) for _, p, v in trials_of(resumed)] == [(p, v) for _, p, v in uninterrupted]


def test_study_folder_of_another_detector_is_refused(tmp_path):
    run_study(spec_for(tmp_path), 1, Serial())
    other = spec_for(tmp_path, detector="cmo-hmm")
    with pytest.raises(TuneError) as info:
        open_study(other)
    message = str(info.value)
    assert str(tmp_path / "study") in message
    assert "detector 'frame-diff'" in message and "'cmo-hmm'" in message


def test_study_folder_of_another_search_space_is_refused(tmp_path):
    run_study(spec_for(tmp_path), 1, Serial())
    narrower = spec_for(tmp_path, space={"frame-diff": {"threshold": {"low": 10, "high": 20}}})
    with pytest.raises(
        TuneError, match="differs from this tune of 'frame-diff' in its search space"
    ):
        open_study(narrower)


def test_unknown_parameter_in_a_configured_space(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown parameter 'treshold'.*valid names: "):
        spec_for(tmp_path, space={"frame-diff": {"treshold": {"low": 10, "high": 20}}})


def test_configured_range_outside_the_valid_range(tmp_path):
    with pytest.raises(ConfigError) as info:
        spec_for(tmp_path, space={"frame-diff": {"threshold": {"low": 10, "high": 300}}})
    message = str(info.value)
    assert "FrameDifferenceParams" in message and "'threshold' [10, 300]" in message


def test_split_naming_an_unknown_sequence(tmp_path):
    data = {**TINY, "splits": {"validation": {"seeds": [1], "sequences": ["synthetic-nope"]}}}
    with pytest.raises(ConfigError, match=r"names sequence 'synthetic-nope'.*synthetic-diagonal"):
        resolve_tune("frame-diff", parse_config(data, "tiny.toml"), tmp_path / "s")


def test_daa_objective_needs_intruder_free_footage(tmp_path):
    with pytest.raises(ConfigError, match="intruder-free footage"):
        spec_for(tmp_path, objective="daa")


def test_refused_parameter_combinations_fail_and_the_study_goes_on(tmp_path):
    # cmo-hmm refuses snr * (z_max - z_norm) > 60: with z_max = 35 every snr > 60/29
    # breaks it, though each range end alone is valid for the default z_max
    data = {
        **TINY,
        "detectors": {"params": {"cmo-hmm": {"measurement": {"z_max": 35.0}}}},
        "tune": {
            "trials": 3,
            "batch": 1,
            "seed": 0,
            "space": {"cmo-hmm": {"measurement.snr": {"low": 1.0, "high": 4.0}}},
        },
    }
    spec = resolve_tune("cmo-hmm", parse_config(data, "t.toml"), tmp_path / "s")
    study = run_study(spec, 3, Serial())
    refused = [t for t in study.trials if t.state.name == "FAIL"]
    assert refused and len(completed(study)) == 3
    assert all(t.params["measurement.snr"] > 60 / 29 for t in refused)
    assert all("snr * (z_max - z_norm) <= 60" in t.user_attrs["error"] for t in refused)
    assert all(t.params["measurement.snr"] <= 60 / 29 for t in completed(study))


def test_cli_tune_then_run_best_toml(tmp_path, capsys):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_TOML)
    out = tmp_path / "study"
    code = main(["tune", "frame-diff", "--config", str(config), "--out", str(out), "--jobs", "1"])
    assert code == 0, capsys.readouterr().err
    best = load_config(out / "best.toml")
    study = open_study(resolve_tune("frame-diff", load_config(config), out))
    assert best.seed == 0 and best.detectors == ("frame-diff",)
    expected = trial_params(resolve_tune("frame-diff", load_config(config), out), study.best_params)
    assert best.detector_params["frame-diff"] == {
        k: getattr(expected, k) for k in study.best_params
    }
    assert best.splits == load_config(config).splits
    # `run` accepts best.toml, and the metrics engine's F of that run on the test
    # seed is the tune's test figure
    run_out = tmp_path / "run"
    code = main(["run", "frame-diff", "--config", str(out / "best.toml"), "--out", str(run_out),
                 "--jobs", "1", "--no-report"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    manifest = json.loads((run_out / "manifest.json").read_text())
    assert manifest["detectors"]["frame-diff"]["params"]["threshold"] == expected.threshold
    comparison = pd.read_csv(run_out / "tables" / "comparison.csv")
    test = json.loads((out / "test.json").read_text())["scores"]
    assert comparison["f_score"].iloc[0] == pytest.approx(test["f_score"])


def test_cli_refuses_bad_input_with_exit_code_2(tmp_path, capsys):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY_TOML + "\n[tune.space.frame-diff]\nthreshold = { low = -5, high = 9 }\n")
    code = main(["tune", "frame-diff", "--config", str(config), "--out", str(tmp_path / "o")])
    assert code == 2
    assert "'threshold' [-5, 9] is outside" in capsys.readouterr().err
    code = main(["tune", "frame-diff", "--jobs", "1", "--scheduler", "tcp://x:1"])
    assert code == 2
    assert "exclude each other" in capsys.readouterr().err


def test_best_params_merge_over_the_config_overrides(tmp_path):
    data = {**TINY, "detectors": {"params": {"frame-diff": {"max_detections": 3}}}}
    spec = resolve_tune("frame-diff", parse_config(data, "t.toml"), tmp_path / "s")
    params = trial_params(spec, {"threshold": 30.0})
    assert (params.threshold, params.max_detections) == (30.0, 3)
    assert replace(params, threshold=25.0) == trial_params(spec, {})


def test_bench_tune_quick_times_both_worker_counts():
    import subprocess
    import sys
    from pathlib import Path

    result = subprocess.run(
        [sys.executable, "-m", "experiments", "bench", "tune", "--quick", "--json"],
        cwd=Path(__file__).resolve().parents[2],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert [r["workers"] for r in rows] == [1, 2]
    for row in rows:
        assert row["trials_per_minute"] == pytest.approx(60 * row["trials"] / row["seconds"])
    assert rows[1]["speedup"] == pytest.approx(rows[0]["seconds"] / rows[1]["seconds"])


def test_trials_on_a_dask_cluster_equal_the_local_ones(tmp_path):
    from functools import partial

    from distributed import LocalCluster

    from experiments.executors import run_dask

    local = trials_of(run_study(spec_for(tmp_path, "local"), 2, Serial()))
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        executor = partial(run_dask, address=cluster.scheduler_address)
        remote = trials_of(run_study(spec_for(tmp_path, "dask"), 2, executor))
    assert remote == local
