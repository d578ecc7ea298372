"""Tuning a detector on the validation split: ``python -m experiments tune``.

A study (Optuna, a seeded TPE sampler) searches the detector's declared search
space (`plumbing.params.search_space`, or the config's ``[tune.space.DETECTOR]``)
for the parameters that maximise the objective on the config's **validation
split** only (``[splits] validation``; default simulator seeds 1-3). Each trial
runs the detector with its parameters on every validation sequence through the
existing executors (local pool or Dask: `experiments.executors`) and scores it
with the metrics engine:

- ``objective = "f_score"`` (default): F on the paper protocol, Eq. 8 with the
  counts pooled over every validation sequence, the config's matching rule and
  counting convention (`metrics.matching.match`, `metrics.protocol.scores`);
- ``objective = "daa"``: the detect-and-avoid figure ``daa_metric`` (AOT EDR by
  default) at the matched false-alarm rate (`metrics.daa.evaluate`, its operating
  point on the split's intruder-free footage).

Trials run in batches of ``[tune] batch``: one job per sequence hands the rendered
frames to every trial of the batch (rendering the simulator costs more than most
detectors), and the jobs of a batch run in parallel on the executor. Sequences of
different seeds share ids, so each (trial, seed) gets its own cache key and the
results are told apart by it.

The study lives in ``OUT/study.db`` (SQLite). A tune that is stopped (Ctrl-C or
kill -9) resumes with its finished trials: trials left running are marked failed
("interrupted") and asked again. The sampler of each batch is seeded from the
study seed and the number of trials already done, so a resumed study asks what an
uninterrupted one would have asked. ``OUT/study.json`` records what the study is
(detector, search space, objective, split, dataset, metrics); a folder holding
another study is refused with an error naming it.

Fairness: trial 0 of a new study is the detector's **defaults** (the searched
fields' values with the config's overrides, `default_values`; enqueued, so the
seeded sampler asks the rest as before), so the best trial is never worse than
the defaults on validation. Defaults outside the search space are scored apart.

After the trials: ``best.toml`` (a config that ``python -m experiments run``
accepts: the best parameters, the test seed), ``history.csv`` and
``history.png`` (objective per trial, parameter importances by
`optuna.importance`), ``importances.csv``, and the **test split scored once
per parameter set** (the best trial's and the defaults', in one pass), beside
validation and the gap (``summary.md``, ``summary.csv``), with whether the best
generalises (its test objective no worse than the defaults').
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import math
import os
import pickle
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import optuna
import pandas as pd
from optuna.distributions import (
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
    distribution_to_json,
)
from optuna.trial import TrialState

from datasets.model import Sequence as DatasetSequence
from experiments.config import ConfigError, ExperimentConfig, Split
from experiments.jobs import OK, DetectorJob, Job, JobResult, derived_seed
from plumbing.params import (
    ParamError,
    SearchRange,
    Space,
    check_search_space,
    field_type,
    make_params,
    nest,
    params_hash,
    params_to_dict,
    parse_space,
    search_space,
)
from plumbing.plugins import takes_seed

Executor = Callable[[Iterable[Job]], Iterator[JobResult]]
#: Called after each finished trial with the study and the trial (Optuna's callback).
Callback = Callable[[optuna.Study, optuna.trial.FrozenTrial], None]

STUDY_NAME = "tune"
INTERRUPTED = "interrupted"
#: The user attribute that marks the trial of the detector's defaults (trial 0).
DEFAULTS = "defaults"


class TuneError(ValueError):
    """A tune cannot start or go on; the message names what and where."""


class LocalPool:
    """The local executor (`experiments.executors.run_local`) with its worker
    processes kept from one batch of trials to the next: no interpreter start-up
    per batch, and each worker keeps its caches (the simulator's scenes)."""

    def __init__(self, n_workers: int) -> None:
        self.n_workers = n_workers
        self.idle: list[Any] = []

    def __call__(self, jobs: Iterable[Job]) -> Iterator[JobResult]:
        from experiments.executors import run_local

        return run_local(jobs, self.n_workers, keep=self.idle)

    def close(self) -> None:
        from experiments.executors import close_workers

        close_workers(self.idle)

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: Per worker process, the truth tables `TruthOnce` computed (a worker of a
#: `LocalPool` serves every batch of a study).
_TRUTH: dict[str, pd.DataFrame] = {}


class TruthOnce(DatasetSequence):
    """A sequence of a split whose ground truth each worker process computes once
    per study, not once per batch of trials: the frames are rendered again for
    every batch, but the simulator's truth table (a projection per frame, about
    0.2 s of a 50-frame quick sequence) is the same every time.

    Parameters
    ----------
    sequence : datasets.model.Sequence
        The dataset's sequence (frames, camera, meta as it has them).
    key : str
        The sequence's identity: a digest of its pickle (the dataset's
        parameters, the seed's world, the id), so that no other sequence, of
        this study or of another on the same workers, gets its truth.
    """

    def __init__(self, sequence: DatasetSequence, key: str) -> None:
        self.sequence = sequence
        self.key = key
        self.id = sequence.id
        self.meta = sequence.meta
        self.camera = sequence.camera
        self.n_frames = sequence.n_frames

    def frames(self) -> Iterator[Any]:
        return self.sequence.frames()

    def truth(self) -> pd.DataFrame:
        if self.key not in _TRUTH:
            _TRUTH[self.key] = self.sequence.truth()
        return _TRUTH[self.key].copy()


@dataclass
class SplitData:
    """One split resolved: per seed, the sequences the detector runs on."""

    split: Split
    sequences: dict[int, list[Any]]
    metrics_options: Any
    #: Whether the dataset depends on the seed (False: recorded footage).
    seeded: bool = True


@dataclass
class TuneSpec:
    """A resolved, checked tune of one detector."""

    detector: str
    config: ExperimentConfig
    params_cls: type
    base_overrides: dict[str, Any]
    space: dict[str, Space]
    out: Path
    validation: SplitData
    test: SplitData

    @property
    def distributions(self) -> dict[str, BaseDistribution]:
        return {name: distribution(self.params_cls, name, s) for name, s in self.space.items()}

    def identity(self) -> dict[str, Any]:
        """What makes two studies the same study (``study.json``)."""
        c = self.config
        return {
            "detector": self.detector,
            "search_space": {
                k: json.loads(distribution_to_json(v))
                for k, v in sorted(self.distributions.items())
            },
            "objective": c.tune.objective
            + (f" ({c.tune.daa_metric})" if c.tune.objective == "daa" else ""),
            "validation": self.validation.split.describe(),
            "dataset": {"name": c.dataset, "params": _jsonable(c.dataset_params)},
            "base_params": _jsonable(self.base_overrides),
            "metrics": params_to_dict(self.validation.metrics_options),
            "batch": c.tune.batch,
            "seed": c.tune.seed,
        }


def distribution(params_cls: type, name: str, space: Space) -> BaseDistribution:
    """The Optuna distribution of one search-space entry (int fields sample ints)."""
    if isinstance(space, SearchRange):
        if field_type(params_cls, name) is int:
            step = 1 if space.step is None else int(space.step)
            return IntDistribution(int(space.low), int(space.high), log=space.log, step=step)
        return FloatDistribution(space.low, space.high, log=space.log, step=space.step)
    return CategoricalDistribution(space.choices)


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=list))


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def resolve_tune(detector: str, config: ExperimentConfig, out: Path) -> TuneSpec:
    """Check the detector, its search space and both splits before any work.

    Raises
    ------
    ConfigError
        Unknown detector (the valid ones listed), a search space naming an unknown
        parameter or a range outside a parameter's valid range (naming the Params
        class, the field and the range), a detector with no search space, a split
        naming a sequence the dataset does not have, or a bad config.
    """
    from detectors.registry import registry

    available = registry.available()
    if detector not in available:
        raise ConfigError(
            f"{config.source}: unknown detector {detector!r}; available: "
            f"{', '.join(sorted(available))}"
        )
    cls = registry.get(detector)
    where = f"{config.source}: detector {detector!r}"
    try:
        if detector in config.tune.space:
            space = parse_space(config.tune.space[detector], f"{where}: [tune.space.{detector}]")
            check_search_space(cls.Params, space)
        else:
            space = search_space(cls.Params)
    except ParamError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    if not space:
        raise ConfigError(
            f"{where}: {cls.Params.__name__} declares no search space; declare one on its "
            "fields (plumbing.params.search) or give [tune.space." + detector + "] in the config"
        )
    base = dict(config.detector_params.get(detector, {}))
    unknown_params = set(config.detector_params) - {detector}
    config = replace(
        config,
        detectors=(detector,),
        detector_params={detector: base},
        variants={},
    )
    if unknown_params:
        print(
            f"tune: ignoring [detectors.params] of {', '.join(sorted(unknown_params))} "
            f"(only {detector!r} is tuned)",
            file=sys.stderr,
        )
    if config.tune.objective == "daa":
        metrics = _merge(dict(config.metrics), {"daa": {"enabled": True}})
        config = replace(config, metrics=metrics)
    validation = resolve_split(config, config.splits.validation, "validation", out)
    test = resolve_split(config, config.splits.test, "test", out)
    if not validation.seeded:
        check_footage_splits(config, validation, test)
    return TuneSpec(
        detector=detector,
        config=config,
        params_cls=cls.Params,
        base_overrides=base,
        space=space,
        out=out,
        validation=validation,
        test=test,
    )


def resolve_split(config: ExperimentConfig, split: Split, name: str, out: Path) -> SplitData:
    """The sequences of ``split``: the dataset made with each of its seeds.

    A dataset that takes no seed (recorded footage: `takes_seed`)
    is the same whatever the seed, so it is made once, with the split's first seed:
    three seeds would score the same clips three times.
    """
    from datasets.registry import registry as datasets
    from experiments import runner

    seeded = takes_seed(datasets.get(config.dataset))
    sequences: dict[int, list[Any]] = {}
    options = None
    for seed in split.seeds if seeded else split.seeds[:1]:
        experiment = runner.resolve(replace(config, seed=seed), out=out)
        options = experiment.metrics_options
        seqs = experiment.sequences
        if split.sequences is not None:
            ids = {s.id for s in seqs}
            missing = [s for s in split.sequences if s not in ids]
            if missing:
                raise ConfigError(
                    f"{config.source}: [splits] {name} names sequence {missing[0]!r}, which "
                    f"dataset {config.dataset!r} does not have; it has: {', '.join(sorted(ids))}"
                )
            keep = set(split.sequences)
            seqs = [s for s in seqs if s.id in keep]
        sequences[seed] = [TruthOnce(s, _digest(s)) for s in seqs]
    return SplitData(split, sequences, options, seeded)


def _digest(sequence: DatasetSequence) -> str:
    return hashlib.sha256(pickle.dumps(sequence)).hexdigest()


def check_footage_splits(config: ExperimentConfig, validation: SplitData, test: SplitData) -> None:
    """Refuse validation and test splits of recorded footage that share a clip.

    On the simulator another seed is another world; recorded clips ignore the seed,
    so only the ``sequences`` lists can keep the test clips out of the tuning.

    Raises
    ------
    ConfigError
        Naming the dataset, the shared sequences and the fix.
    """
    ids = {
        name: {s.id for seqs in data.sequences.values() for s in seqs}
        for name, data in (("validation", validation), ("test", test))
    }
    shared = sorted(ids["validation"] & ids["test"])
    if shared:
        raise ConfigError(
            f"{config.source}: dataset {config.dataset!r} is recorded footage (its sequences "
            "do not change with the seed), so [splits] validation and test must list "
            f"different sequences; both hold {', '.join(shared)}. Give "
            "[splits] validation = { sequences = [...] } and test = { sequences = [...] }, "
            "e.g. experiments/configs/tune-halmstad.toml"
        )


# --- Running and scoring one batch of parameter sets ----------------------------


def evaluate(
    spec: TuneSpec,
    data: SplitData,
    param_sets: Sequence[Any],
    executor: Executor,
    progress: bool = False,
    desc: str = "tune",
) -> list[dict[str, Any]]:
    """Run ``param_sets`` (Params instances) on every sequence of ``data``; score each.

    Returns one dict per parameter set: ``objective`` and the pooled ``precision,
    recall, f_score, tp, fp, fn`` (and ``daa`` with the DAA objective), or
    ``error`` when the detector failed on a sequence.
    """
    det = spec.detector
    # Identical parameter sets (a sampler may repeat itself) run once.
    first: dict[str, int] = {}
    for i, params in enumerate(param_sets):
        first.setdefault(params_hash(params), i)
    keys: dict[str, tuple[int, int]] = {}  # cache key -> (parameter set, seed)
    jobs = []
    for seed, sequences in data.sequences.items():
        detectors = []
        for digest, i in first.items():
            key = f"tune-{digest}-seed{seed}"
            keys[key] = (i, seed)
            detectors.append(DetectorJob(det, det, param_sets[i], key))
        jobs += [
            Job(sequence, tuple(detectors), seed, spec.config.job_timeout_s)
            for sequence in sequences
        ]
    truth, frames, meta = [], [], []
    detections: dict[int, list[pd.DataFrame]] = {i: [] for i in first.values()}
    errors: dict[int, str] = {}
    from experiments.progress import progress as make_progress

    bar = make_progress(len(jobs), desc, "jobs", enabled=progress, heartbeat=True)
    try:
        results = list(_collect(executor(jobs), bar))
    finally:
        bar.close()
    for result in results:
        if result.error:
            raise TuneError(f"tune: {result.error}")
        seeds = {keys[o.key][1] for o in result.outcomes}
        if len(seeds) != 1:  # pragma: no cover - every job holds one seed's keys
            raise TuneError(f"tune: a result of sequence {result.sequence} mixes seeds")
        (seed,) = seeds
        name = f"seed{seed}-{result.sequence}"
        if result.decoded:
            truth.append(result.truth.assign(sequence=name))
            frames.append(result.frames.assign(sequence=name))
        for outcome in result.outcomes:
            index = keys[outcome.key][0]
            if outcome.status != OK:
                errors.setdefault(index, outcome.error or outcome.status)
            detections[index].append(outcome.detections.assign(sequence=name))
    for seed, sequences in data.sequences.items():
        meta += [{"sequence": f"seed{seed}-{s.id}", **dict(s.meta)} for s in sequences]
    scored: dict[int, dict[str, Any]] = {}
    if len(errors) < len(first):
        truth_t = pd.concat(truth, ignore_index=True)
        frames_t = pd.concat(frames, ignore_index=True)
        meta_t = pd.DataFrame(meta).fillna("").astype(str)
        for i in first.values():
            if i not in errors:
                dets = pd.concat(detections[i], ignore_index=True)
                scored[i] = score(spec, data, truth_t, dets, frames_t, meta_t)
    out = []
    for params in param_sets:
        i = first[params_hash(params)]
        out.append({"error": errors[i]} if i in errors else scored[i])
    return out


def _collect(results: Iterator[JobResult], bar: Any) -> Iterator[JobResult]:
    for result in results:
        bar.update(1)
        yield result


def score(
    spec: TuneSpec,
    data: SplitData,
    truth: pd.DataFrame,
    detections: pd.DataFrame,
    frames: pd.DataFrame,
    meta: pd.DataFrame,
) -> dict[str, Any]:
    """The objective and the pooled paper-protocol scores of one parameter set."""
    from metrics import daa
    from metrics.classes import class_counts, label_classes
    from metrics.counting import count_matches
    from metrics.matching import match
    from metrics.protocol import scores

    det = spec.detector
    options = data.metrics_options
    classes = label_classes(meta)
    if classes is None:
        counts = count_matches(match(truth, detections, frames, options.match, detectors=[det]))
    else:
        # Real footage is scored as the report scores it (`metrics.classes`): a
        # detection on a bird is neither hit nor false alarm, so a tune cannot gain
        # by learning to fire on birds, nor lose by ignoring them.
        counts, _ = class_counts(truth, detections, frames, classes, options.match, detectors=[det])
    pooled = scores(counts)
    out: dict[str, Any] = {
        k: pooled[k] for k in ("precision", "recall", "f_score", "tp", "fp", "fn")
    }
    if spec.config.tune.objective == "daa":
        finished = {det: sorted(set(frames["sequence"]))}
        tables = daa.evaluate(
            truth, detections, frames, meta, finished, options.match, options.encounter, options.daa
        )
        row = tables.soc[tables.soc["operating"]].iloc[0]
        out["daa"] = float(row[spec.config.tune.daa_metric])
        out["false_tracks_per_hour"] = float(row["false_tracks_per_hour"])
        value = out["daa"]
    else:
        value = out["f_score"]
    # Nothing to find and nothing found (F = NaN) is no success: count it as 0.
    out["objective"] = 0.0 if value is None or math.isnan(value) else float(value)
    return {k: (float(v) if isinstance(v, float) else int(v)) for k, v in out.items()}


# --- The study --------------------------------------------------------------------


class StudyLock:
    """An exclusive lock on a study folder, held while one tune works in it.

    Two tunes in one folder would each ask the sampler for the same batch and
    write ``best.toml`` over each other. The lock is an advisory ``flock`` on
    ``study.lock``: the kernel drops it when its process dies (even by kill -9),
    so a killed tune never leaves the folder locked.

    Raises
    ------
    TuneError
        Another process holds the lock (the message names the folder and its pid).
    """

    def __init__(self, out: Path) -> None:
        out.mkdir(parents=True, exist_ok=True)
        path = out / "study.lock"
        self._file = path.open("a+")
        try:
            fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._file.seek(0)
            holder = self._file.read().strip() or "unknown"
            self._file.close()
            raise TuneError(
                f"{out} is in use by another tune (pid {holder}); wait for it to finish or "
                "give another --out"
            ) from None
        self._file.seek(0)
        self._file.truncate()
        self._file.write(f"{os.getpid()}\n")
        self._file.flush()

    def release(self) -> None:
        if not self._file.closed:
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()

    def __enter__(self) -> StudyLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def open_study(spec: TuneSpec) -> optuna.Study:
    """Create the study in ``spec.out`` or open the one there (refusing another's).

    Trials a stopped tune left running are marked failed (``interrupted``).

    Raises
    ------
    TuneError
        ``spec.out`` holds a study of another detector, search space, objective,
        split, dataset or metrics (the message names the folder and what differs),
        or files that are not a study.
    """
    out = spec.out
    out.mkdir(parents=True, exist_ok=True)
    identity = spec.identity()
    marker, db = out / "study.json", out / "study.db"
    if marker.exists():
        stored = json.loads(marker.read_text())
        differ = [k for k in identity if stored.get(k) != identity[k]]
        if differ:
            k = differ[0]
            raise TuneError(
                f"{out} holds the study of detector {stored.get('detector')!r}, which differs "
                f"from this tune of {spec.detector!r} in its {k.replace('_', ' ')} "
                f"({stored.get(k)!r} there, {identity[k]!r} here); give another --out or "
                "remove the folder"
            )
    elif db.exists() or (out / "manifest.json").exists():
        raise TuneError(
            f"{out} holds files that are not a study of `tune` (no study.json); give another --out"
        )
    else:
        marker.write_text(json.dumps(identity, indent=1, sort_keys=True) + "\n")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = optuna.storages.RDBStorage(f"sqlite:///{db.resolve()}")
    study = optuna.create_study(
        study_name=STUDY_NAME, storage=storage, direction="maximize", load_if_exists=True
    )
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        storage.set_trial_user_attr(trial._trial_id, INTERRUPTED, True)
        storage.set_trial_state_values(trial._trial_id, TrialState.FAIL)
    return study


def completed(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    return study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))


def _attempted(study: optuna.Study) -> int:
    """Trials done or refused, not counting those a stopped tune left behind."""
    return sum(
        1
        for t in study.get_trials(deepcopy=False)
        if t.state in (TrialState.COMPLETE, TrialState.FAIL) and not t.user_attrs.get(INTERRUPTED)
    )


def trial_params(spec: TuneSpec, values: dict[str, Any]) -> Any:
    """The detector's Params of a trial: the config's overrides, then the trial's."""
    overrides = _merge(spec.base_overrides, nest(values))
    return make_params(spec.params_cls, overrides, where=f"detector {spec.detector!r}")


def default_values(spec: TuneSpec) -> dict[str, Any]:
    """The searched fields' values in the detector's defaults (with the config's
    ``[detectors.params]`` overrides): what the tune is measured against."""
    params = trial_params(spec, {})
    out = {}
    for name in spec.space:
        value = params
        for part in name.split("."):
            value = getattr(value, part)
        out[name] = value
    return out


def in_space(spec: TuneSpec, values: dict[str, Any]) -> bool:
    """Whether every value lies in its search-space distribution."""
    for name, dist in spec.distributions.items():
        try:
            if not dist._contains(dist.to_internal_repr(values[name])):
                return False
        except (ValueError, TypeError):  # e.g. a choice the space does not offer
            return False
    return True


def _enqueue_defaults(spec: TuneSpec, study: optuna.Study) -> None:
    """Make the defaults the study's next trial unless it has them (done, refused or
    waiting): the first trial of a new study, and again after a tune was killed
    in the middle of it. Defaults outside the search space are not a trial (the
    sampler's model must not see them); `defaults_scores` scores them apart."""
    values = default_values(spec)
    if not in_space(spec, values):
        return
    for trial in study.get_trials(deepcopy=False):
        if trial.user_attrs.get(DEFAULTS) and not trial.user_attrs.get(INTERRUPTED):
            return
    study.enqueue_trial(values, user_attrs={DEFAULTS: True})


def run_study(
    spec: TuneSpec,
    n_trials: int,
    executor: Executor,
    callbacks: Sequence[Callback] = (),
    log: Callable[[str], None] | None = None,
    progress: bool = False,
) -> optuna.Study:
    """Run trials until the study has ``n_trials`` finished trials.

    The first trial is the detector's defaults (`default_values`; when they lie in
    the search space), so the best trial is never worse on validation than the
    parameters the tune is meant to improve on.

    Raises
    ------
    KeyboardInterrupt
        Passed on after marking the trials in flight failed (``interrupted``): the
        finished ones stay in the study.
    TuneError
        When more than ``2 n_trials + 10`` trials were refused (their parameters
        together break a Params check) or the executor could not run.
    """
    study = open_study(spec)
    dists = spec.distributions
    tune = spec.config.tune
    refused = 0
    while (done := len(completed(study))) < n_trials:
        _enqueue_defaults(spec, study)
        attempted = _attempted(study)
        study.sampler = optuna.samplers.TPESampler(
            seed=derived_seed(tune.seed, "tune", str(attempted)), constant_liar=True
        )
        asked = [study.ask(dists) for _ in range(min(tune.batch, n_trials - done))]
        try:
            valid, sets = [], []
            for trial in asked:
                try:
                    sets.append(trial_params(spec, trial.params))
                    valid.append(trial)
                except ParamError as exc:
                    refused += 1
                    trial.set_user_attr("error", str(exc))
                    study.tell(trial, state=TrialState.FAIL)
                    if log:
                        log(f"trial {trial.number}: refused: {exc}")
            first = asked[0].number
            desc = f"trials {first}-{first + len(asked) - 1}"
            results = (
                evaluate(spec, spec.validation, sets, executor, progress, desc) if sets else []
            )
            for trial, result in zip(valid, results, strict=True):
                for key, value in result.items():
                    trial.set_user_attr(key, value)
                if "error" in result:
                    study.tell(trial, state=TrialState.FAIL)
                else:
                    study.tell(trial, result["objective"])
                frozen = study.get_trials(deepcopy=False)[trial.number]
                if log:
                    log(_trial_line(study, frozen))
                for callback in callbacks:
                    callback(study, frozen)
        except BaseException:
            for trial in asked:
                state = study.get_trials(deepcopy=False)[trial.number].state
                if state == TrialState.RUNNING:
                    trial.set_user_attr(INTERRUPTED, True)
                    study.tell(trial, state=TrialState.FAIL)
            raise
        if refused > 2 * n_trials + 10:
            raise TuneError(
                f"tune: {refused} trials were refused by {spec.params_cls.__name__}'s checks "
                "(the last error is in history.csv); narrow the search space"
            )
    return study


def _trial_line(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> str:
    if trial.state != TrialState.COMPLETE:
        return f"trial {trial.number}: failed: {trial.user_attrs.get('error', '')}"
    a = trial.user_attrs
    params = ", ".join(f"{k}={_fmt(v)}" for k, v in trial.params.items())
    return (
        f"trial {trial.number}: objective {trial.value:.4f} (P {a['precision']:.3f}, "
        f"R {a['recall']:.3f}, F {a['f_score']:.3f}); best {study.best_value:.4f} "
        f"(trial {study.best_trial.number}); {params}"
    )


def _fmt(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


# --- Outputs ----------------------------------------------------------------------


def best_config(spec: TuneSpec, study: optuna.Study) -> dict[str, Any]:
    """The config ``best.toml`` holds: the experiment on the test split's first seed,
    the detector with the best trial's parameters."""
    c = spec.config
    best = study.best_trial
    params = _merge(spec.base_overrides, nest(best.params))
    data: dict[str, Any] = {
        "experiment": {"name": f"{c.name}-{spec.detector}-tuned", "seed": c.splits.test.seeds[0]},
        "dataset": {"name": c.dataset, "params": _jsonable(c.dataset_params)},
        "detectors": {"names": [spec.detector], "params": {spec.detector: _jsonable(params)}},
        "metrics": _jsonable(c.metrics),
        "run": {"job_timeout_s": c.job_timeout_s},
        "splits": {
            name: {
                "seeds": list(s.seeds),
                **({"sequences": list(s.sequences)} if s.sequences is not None else {}),
            }
            for name, s in (("validation", c.splits.validation), ("test", c.splits.test))
        },
    }
    if not data["dataset"]["params"]:
        del data["dataset"]["params"]
    return data


def write_best(spec: TuneSpec, study: optuna.Study, command: str) -> Path:
    """Write ``best.toml``; return its path."""
    import tomli_w

    best = study.best_trial
    header = (
        f"# Written by: {command}\n"
        f"# Best of {len(completed(study))} trials: trial {best.number}, validation "
        f"objective {best.value:.6g} ({spec.config.tune.objective}) on "
        f"{spec.validation.split.describe()}.\n"
        f"#   python -m experiments run {spec.detector} --config {spec.out / 'best.toml'}\n"
    )
    path = spec.out / "best.toml"
    path.write_text(header + tomli_w.dumps(best_config(spec, study)))
    return path


def history(study: optuna.Study) -> pd.DataFrame:
    """Every trial: number, state, objective, parameters and scores."""
    frame = study.trials_dataframe(attrs=("number", "state", "value", "params", "user_attrs"))
    frame.columns = [
        c.replace("params_", "param.").replace("user_attrs_", "") for c in frame.columns
    ]
    return frame


def importances(study: optuna.Study, seed: int) -> pd.Series:
    """Parameter importances (fANOVA, seeded); empty below two distinct objectives."""
    finished = completed(study)
    if len(finished) < 2 or len({t.value for t in finished}) < 2:
        return pd.Series(dtype=float)
    evaluator = optuna.importance.FanovaImportanceEvaluator(seed=seed)
    values = optuna.importance.get_param_importances(study, evaluator=evaluator)
    return pd.Series(values, dtype=float)


def history_figure(study: optuna.Study, importance: pd.Series, title: str):
    """Objective per trial (best so far as a line) and parameter importances."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 4), layout="constrained")
    left, right = figure.subplots(1, 2, width_ratios=(3, 2))
    finished = completed(study)
    numbers = [t.number for t in finished]
    values = [t.value for t in finished]
    left.plot(numbers, values, "o", ms=4, label="trial")
    best = pd.Series(values).cummax()
    left.step(numbers, best, where="post", label="best so far")
    left.set_xlabel("trial")
    left.set_ylabel("objective (validation)")
    left.set_title(title)
    left.legend(loc="best")
    if len(importance):
        order = importance.sort_values()
        right.barh(order.index, order.to_numpy())
        right.set_xlabel("importance (fANOVA)")
    else:
        right.text(0.5, 0.5, "importances need two trials\nwith different objectives",
                   ha="center", va="center", transform=right.transAxes)  # fmt: skip
        right.set_axis_off()
    right.set_title("parameter importances")
    return figure


def defaults_trial(study: optuna.Study) -> optuna.trial.FrozenTrial | None:
    """The finished trial of the detector's defaults, if the study has one."""
    for trial in completed(study):
        if trial.user_attrs.get(DEFAULTS):
            return trial
    return None


def _cached_scores(path: Path, params: Any) -> dict[str, Any] | None:
    if path.exists():
        stored = json.loads(path.read_text())
        if stored.get("params_hash") == params_hash(params):
            return stored["scores"]
    return None


def _store_scores(path: Path, params: Any, scores: dict[str, Any]) -> None:
    path.write_text(
        json.dumps({"params_hash": params_hash(params), "scores": scores}, indent=1) + "\n"
    )


def defaults_scores(
    spec: TuneSpec, study: optuna.Study, executor: Executor, progress: bool = False
) -> dict[str, Any]:
    """The defaults' validation scores: their trial's, or (defaults outside the
    search space) scored apart once and kept in ``defaults.json``."""
    trial = defaults_trial(study)
    if trial is not None:
        return dict(trial.user_attrs)
    params = trial_params(spec, {})
    path = spec.out / "defaults.json"
    cached = _cached_scores(path, params)
    if cached is not None:
        return cached
    (result,) = evaluate(spec, spec.validation, [params], executor, progress, "defaults")
    if "error" in result:
        raise TuneError(f"tune: the defaults failed on the validation split: {result['error']}")
    _store_scores(path, params, result)
    return result


def score_test(
    spec: TuneSpec, study: optuna.Study, executor: Executor, progress: bool = False
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The test split scored once per parameter set, after the search: the best
    trial's and the defaults' (one pass: the jobs render each test sequence once
    for both). Kept in ``test.json`` and ``test-defaults.json``, scored again only
    when the best parameters change. Returns (best, defaults)."""
    best = trial_params(spec, study.best_trial.params)
    defaults = trial_params(spec, {})
    paths = (spec.out / "test.json", spec.out / "test-defaults.json")
    cached = [_cached_scores(path, params) for path, params in zip(paths, (best, defaults))]
    missing = [i for i, c in enumerate(cached) if c is None]
    if missing:
        sets = [(best, defaults)[i] for i in missing]
        results = evaluate(spec, spec.test, sets, executor, progress, "test split")
        for i, params, result in zip(missing, sets, results, strict=True):
            if "error" in result:
                which = ("best", "default")[i]
                raise TuneError(
                    f"tune: the {which} parameters failed on the test split: {result['error']}"
                )
            _store_scores(paths[i], params, result)
            cached[i] = result
    return cached[0], cached[1]


def summary_table(
    spec: TuneSpec,
    study: optuna.Study,
    test: dict[str, Any],
    defaults_validation: dict[str, Any],
    defaults_test: dict[str, Any],
) -> pd.DataFrame:
    """The defaults and the best trial side by side: validation (the search's
    split), test (scored once, after the search) and the gap, per score."""
    best = study.best_trial
    columns = ["objective", "f_score", "precision", "recall"]
    if "daa" in test:
        columns.insert(1, "daa")
    rows = []
    for name, validation, tested in (
        ("defaults", defaults_validation, defaults_test),
        (f"best (trial {best.number})", best.user_attrs, test),
    ):
        row: dict[str, Any] = {"parameters": name}
        for c in columns:
            row[f"validation_{c}"] = float(validation[c])
            row[f"test_{c}"] = float(tested[c])
        row["gap_objective"] = row["validation_objective"] - row["test_objective"]
        rows.append(row)
    return pd.DataFrame(rows)


def generalises(table: pd.DataFrame) -> bool:
    """Whether the best trial's test objective is no worse than the defaults'."""
    return bool(table["test_objective"].iloc[1] >= table["test_objective"].iloc[0])


def verdict(table: pd.DataFrame) -> str:
    """One sentence: does the best trial generalise (test no worse than the defaults')?"""
    d, b = table["test_objective"].iloc[0], table["test_objective"].iloc[1]
    if generalises(table):
        return (
            f"The best trial generalises: its test objective {b:.4f} is no worse than the "
            f"defaults' {d:.4f} ({b - d:+.4f})."
        )
    return (
        f"The best trial does not generalise: its test objective {b:.4f} is below the "
        f"defaults' {d:.4f} ({b - d:+.4f}); keep the defaults."
    )


def write_outputs(
    spec: TuneSpec, study: optuna.Study, executor: Executor, command: str, progress: bool = False
) -> dict[str, Path]:
    """best.toml, history.csv/.png, importances.csv, test.json (and the defaults'
    test-defaults.json), summary.md/.csv."""
    out = spec.out
    paths = {"best": write_best(spec, study, command)}
    history(study).to_csv(out / "history.csv", index=False)
    paths["history"] = out / "history.csv"
    importance = importances(study, spec.config.tune.seed)
    importance.rename_axis("parameter").rename("importance").to_csv(out / "importances.csv")
    figure = history_figure(study, importance, f"{spec.detector}: {spec.config.tune.objective}")
    figure.savefig(out / "history.png", dpi=120)
    paths["figure"] = out / "history.png"
    defaults_validation = defaults_scores(spec, study, executor, progress)
    test, defaults_test = score_test(spec, study, executor, progress)
    table = summary_table(spec, study, test, defaults_validation, defaults_test)
    table.to_csv(out / "summary.csv", index=False)
    best = study.best_trial
    where = (
        f"trial {defaults_trial(study).number}"  # type: ignore[union-attr]
        if defaults_trial(study) is not None
        else "outside the search space, scored apart"
    )
    lines = [
        f"# Tuned {spec.detector}: the defaults and the best trial, validation and test",
        "",
        f"{len(completed(study))} trials, objective {spec.config.tune.objective}, validation "
        f"{spec.validation.split.describe()}, test {spec.test.split.describe()}. Best trial "
        f"{best.number}: "
        + ", ".join(f"`{k}` = {_fmt(v)}" for k, v in best.params.items())
        + ". Defaults ("
        + where
        + "): "
        + ", ".join(f"`{k}` = {_fmt(v)}" for k, v in default_values(spec).items())
        + ". The test split was scored once per parameter set, after the search.",
        "",
        table.to_markdown(index=False, floatfmt=".4f"),
        "",
        verdict(table),
        "",
    ]
    (out / "summary.md").write_text("\n".join(lines))
    paths["summary"] = out / "summary.md"
    return paths
