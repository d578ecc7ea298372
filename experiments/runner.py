"""The runner: resolve an experiment, plan the missing jobs, run them, store results.

1. `resolve` checks everything before any work: the dataset and detector names
   against the registries (unknown names list the valid ones), every parameter
   override by name and type, the metrics options, and that the output directory is
   writable. A detector plugin that fails to load is not fatal: it is recorded and
   the others run.
2. `plan` compares the cache keys of the stored files with the experiment's and
   makes one job per sequence that still misses something (its truth, or some
   detector's results).
3. `execute` runs the jobs on an executor and stores each result as it arrives,
   updating the manifest each time: a run that is stopped keeps all finished work,
   and the next run does only what is missing.
"""

from __future__ import annotations

import hashlib
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from datasets.model import DataWarning, Sequence, validate_sequence_id
from experiments.code_keys import class_code_hash
from experiments.config import ConfigError, ExperimentConfig, check_name
from experiments.jobs import FAILED, OK, DetectorJob, Job, JobResult
from experiments.manifest import (
    DatasetEntry,
    DetectorEntry,
    ErrorEntry,
    ExperimentEntry,
    JobEntry,
    Manifest,
    ManifestError,
)
from experiments.progress import is_terminal
from experiments.progress import progress as make_progress
from experiments.store import ResultStore, write_table
from plumbing.params import ParamError, make_params, params_hash, params_to_dict
from plumbing.plugins import IN_TREE, PluginError, UnknownPluginError, construct

#: The code that runs a job besides the dataset and the detectors (decoding, the
#: truth table, crops, result checks); part of the dataset key and so of every key.
JOB_MODULES = ("experiments.jobs",)


@dataclass(frozen=True)
class DetectorInfo:
    """A resolved detector: class, parameters, where it comes from, cache key."""

    name: str
    base: str
    cls: type
    params: Any
    source: str
    key: str
    code: str = ""


@dataclass
class Experiment:
    """A resolved, checked experiment."""

    config: ExperimentConfig
    out: Path
    dataset_params: Any
    dataset_key: str
    sequences: list[Sequence]
    group_columns: tuple[str, ...]
    detectors: dict[str, DetectorInfo]
    load_errors: dict[str, str]
    metrics_options: Any
    code_version: str
    dataset_warnings: dict[str, list[str]] = field(default_factory=dict)

    @property
    def store(self) -> ResultStore:
        return ResultStore(self.out)


def plugin_code(cls: type, source: str, also: tuple[str, ...] = ()) -> str:
    """Code hash of a registered class (`experiments.code_keys`): its module's import
    closure (with the modules ``also``), and for a plugin from a distribution
    (``source`` ``"name version"``) that distribution's files."""
    distribution = None if source == IN_TREE else source.rsplit(" ", 1)[0]
    return class_code_hash(cls, distribution, also)


def _key(*parts: str) -> str:
    return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()[:24]


def resolve(config: ExperimentConfig, out: Path | None = None) -> Experiment:
    """Check ``config`` against the registries and create the dataset.

    Raises
    ------
    ConfigError
        Unknown dataset or detector name (the message lists the valid ones), a
        bad parameter or metrics option, or an output directory that cannot be
        written.
    """
    from datasets.registry import registry as datasets
    from detectors.registry import registry as detectors
    from experiments.scoring import metrics_options

    where = config.source
    try:
        dataset_cls = datasets.get(config.dataset)
    except PluginError as exc:
        raise ConfigError(f"{where}: {exc}") from exc
    try:
        dataset_params = make_params(
            dataset_cls.Params, config.dataset_params, where=f"{where}: dataset {config.dataset!r}"
        )
        dataset = construct(dataset_cls, dataset_params, config.seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DataWarning)
            sequences = list(dataset.sequences())
    except (ParamError, ValueError, OSError) as exc:
        raise ConfigError(str(exc)) from exc
    dataset_warnings = [str(w.message) for w in caught if issubclass(w.category, DataWarning)]
    try:
        ids = [validate_sequence_id(s.id) for s in sequences]
    except ValueError as exc:
        raise ConfigError(f"{where}: dataset {config.dataset!r}: {exc}") from exc
    if len(set(ids)) != len(ids):
        raise ConfigError(f"dataset {config.dataset!r} has duplicate sequence ids")
    if not sequences:
        raise ConfigError(f"dataset {config.dataset!r} with these parameters has no sequences")

    # The dataset's key covers its own code and the job's, not the detectors': a
    # detector's edit leaves the truth and every other detector's results valid.
    dataset_source = datasets.available()[config.dataset].source
    version = plugin_code(dataset_cls, dataset_source, JOB_MODULES)
    dataset_key = _key(config.dataset, params_hash(dataset_params), str(config.seed), version)

    available = detectors.available()
    # A name defined twice is run like any other and fails to load, with the
    # registry's message naming both definitions: never skipped, never "unknown".
    registered = sorted({*available, *detectors.duplicates()})
    for name, (base, _) in config.variants.items():
        if name in registered:
            raise ConfigError(
                f"{where}: variant {name!r} has the name of a registered detector; rename it"
            )
        if base not in registered:
            valid = ", ".join(registered) or "(none)"
            raise ConfigError(
                f"{where}: variant {name!r}: unknown base detector {base!r}; available: {valid}"
            )
    if config.detectors is not None:
        names = list(config.detectors)
    else:
        names = registered + sorted(config.variants)
    for name in names:
        if name not in registered and name not in config.variants:
            valid = ", ".join([*registered, *sorted(config.variants)]) or "(none)"
            raise ConfigError(f"{where}: unknown detector {name!r}; available: {valid}")
        check_name(name, f"{where}: detector name")
    for name in config.detector_params:
        if name not in names:
            raise ConfigError(
                f"{where}: [detectors.params.{name}] configures a detector that is not run; "
                f"running: {', '.join(names)}"
            )
    infos: dict[str, DetectorInfo] = {}
    load_errors: dict[str, str] = {}
    for name in names:
        base, overrides = config.variants.get(name, (name, config.detector_params.get(name)))
        try:
            cls = detectors.get(base)
        except UnknownPluginError as exc:  # pragma: no cover - checked above
            raise ConfigError(str(exc)) from exc
        except PluginError as exc:
            load_errors[name] = str(exc)
            continue
        try:
            params = make_params(cls.Params, overrides, where=f"{where}: detector {name!r}")
        except ParamError as exc:
            raise ConfigError(str(exc)) from exc
        source = available[base].source
        if base != name:
            source = f"{source}, variant of {base}"
        code = plugin_code(cls, available[base].source)
        key = _key(name, base, params_hash(params), source, code, dataset_key)
        infos[name] = DetectorInfo(name, base, cls, params, source, key, code)

    options = metrics_options(config.metrics, where=f"{where}: [metrics]")
    if options.daa.enabled and not any(
        getattr(s, "meta", {}).get("scenario") == "none" for s in sequences
    ):
        raise ConfigError(
            f"{where}: [metrics.daa] enabled asks for an operating point at a matched "
            "false-alarm rate, which needs intruder-free footage, but dataset "
            f"{config.dataset!r} has no 'none' sequence; add [dataset.params] include_none = "
            "true (and none_flights), or set [metrics.daa] enabled = false"
        )
    out = Path(out) if out is not None else Path("results") / config.name
    try:
        ResultStore(out).check_writable()
    except OSError as exc:
        raise ConfigError(f"output directory {out} is not writable: {exc}") from exc
    return Experiment(
        config=config,
        out=out,
        dataset_params=dataset_params,
        dataset_key=dataset_key,
        sequences=sequences,
        group_columns=tuple(dataset_cls.group_columns),
        detectors=infos,
        load_errors=load_errors,
        metrics_options=options,
        code_version=version,
        dataset_warnings={"(dataset)": dataset_warnings} if dataset_warnings else {},
    )


def plan(experiment: Experiment, force: bool = False) -> list[Job]:
    """The jobs still to run: one per sequence missing its truth or a detector."""
    store = experiment.store
    jobs = []
    for sequence in experiment.sequences:
        missing = tuple(
            DetectorJob(info.name, info.base, info.params, info.key)
            for info in experiment.detectors.values()
            if force or not store.detector_done(info.name, sequence.id, info.key)
        )
        if missing or force or not store.sequence_done(sequence.id, experiment.dataset_key):
            jobs.append(
                Job(sequence, missing, experiment.config.seed, experiment.config.job_timeout_s)
            )
    return jobs


@dataclass
class RunSummary:
    """What a run did."""

    jobs: int = 0
    computed: list[str] = field(default_factory=list)
    cached: list[str] = field(default_factory=list)
    failures: dict[str, str] = field(default_factory=dict)
    warnings: dict[str, list[str]] = field(default_factory=dict)
    seconds: float = 0.0
    interrupted: bool = False

    @property
    def ok(self) -> bool:
        return not self.failures and not self.interrupted


def manifest(experiment: Experiment) -> Manifest:
    """The manifest of ``experiment``, merged with what the store already holds.

    A stored manifest that cannot be read is replaced: the job entries are
    rebuilt from the stored files (`ResultStore.outcome_entry`), which are the
    record of finished work.
    """
    store = experiment.store
    previous: Manifest | None = None
    if store.manifest_path.exists():
        try:
            previous = store.read_manifest()
        except ManifestError:
            previous = None
    old_jobs = previous.jobs if previous is not None else {}
    jobs: dict[str, JobEntry] = {}
    for sequence in experiment.sequences:
        for info in experiment.detectors.values():
            entry_id = f"{info.name}/{sequence.id}"
            old = old_jobs.get(entry_id)
            stored = store.outcome_entry(info.name, sequence.id, info.key)
            if stored is None:
                jobs[entry_id] = JobEntry(status="pending", key=info.key)
            elif old is not None and old.status == OK and old.key == info.key:
                jobs[entry_id] = old
            else:
                jobs[entry_id] = stored
        for name, error in experiment.load_errors.items():
            jobs[f"{name}/{sequence.id}"] = JobEntry(status=FAILED, error=error)
    kept, kept_jobs = kept_from_earlier_runs(experiment, previous)
    jobs.update(kept_jobs)
    config = experiment.config
    return Manifest(
        experiment=ExperimentEntry(config.name, config.seed, config.source),
        dataset=DatasetEntry(
            name=config.dataset,
            params=params_to_dict(experiment.dataset_params),
            params_hash=params_hash(experiment.dataset_params),
            key=experiment.dataset_key,
            code=experiment.code_version,
            group_columns=tuple(experiment.group_columns),
            sequences=tuple(s.id for s in experiment.sequences),
            meta={s.id: dict(s.meta) for s in experiment.sequences},
        ),
        detectors={
            info.name: DetectorEntry(
                params=params_to_dict(info.params),
                params_hash=params_hash(info.params),
                base=info.base,
                source=info.source,
                code=info.code,
                key=info.key,
            )
            for info in experiment.detectors.values()
        }
        | kept,
        metrics=params_to_dict(experiment.metrics_options),
        jobs=jobs,
        failed_to_load=dict(experiment.load_errors),
        warnings={
            **(previous.warnings if previous is not None else {}),
            **experiment.dataset_warnings,
        },
        # Kept until the sequence runs again (it is planned again, being unfinished).
        dataset_errors=dict(previous.dataset_errors) if previous is not None else {},
    )


def kept_from_earlier_runs(
    experiment: Experiment, previous: Manifest | None
) -> tuple[dict[str, DetectorEntry], dict[str, JobEntry]]:
    """The detectors of earlier runs into the same directory that this run does
    not name, with their finished jobs: kept, so that running detectors in
    several runs (``run A B``, later ``run C``) gives one report of all.

    Kept only on the same dataset (its cache key: same parameters, seed and
    code) and only the jobs whose stored files still carry the detector's key;
    a detector with none left is dropped.
    """
    if previous is None or previous.dataset.key != experiment.dataset_key:
        return {}, {}
    store = experiment.store
    detectors: dict[str, DetectorEntry] = {}
    jobs: dict[str, JobEntry] = {}
    for name, entry in previous.detectors.items():
        if name in experiment.detectors or name in experiment.load_errors:
            continue
        finished = {
            f"{name}/{sequence.id}": stored
            for sequence in experiment.sequences
            if (stored := store.outcome_entry(name, sequence.id, entry.key)) is not None
        }
        if finished:
            detectors[name] = entry
            jobs.update(finished)
    return detectors, jobs


def store_result(experiment: Experiment, result: JobResult, record: Manifest) -> None:
    """Write one job's results to the store and record them in ``record`` (the
    manifest). Detector files are written crops and timings first, detections last."""
    store = experiment.store
    sequence = result.sequence
    if not result.error and result.decoded:
        if result.example_jpg is not None:
            store.write_example(sequence, result.example_frame, result.example_jpg)
        if result.crops is not None:
            write_table(store.target_crops_path(sequence), result.crops, experiment.dataset_key)
        write_table(store.frames_path(sequence), result.frames, experiment.dataset_key)
        write_table(store.truth_path(sequence), result.truth, experiment.dataset_key)
    for outcome in result.outcomes:
        if outcome.status == OK:
            if outcome.crops is not None:
                write_table(store.crops_path(outcome.name, sequence), outcome.crops, outcome.key)
            write_table(store.timings_path(outcome.name, sequence), outcome.timings, outcome.key)
            write_table(
                store.detections_path(outcome.name, sequence), outcome.detections, outcome.key
            )
            entry = JobEntry(
                status=OK,
                key=outcome.key,
                frames=len(outcome.timings),
                detections=len(outcome.detections),
                seconds=round(float(outcome.timings["seconds"].sum()), 3),
            )
        else:
            entry = JobEntry(
                status=outcome.status,
                key=outcome.key,
                error=outcome.error,
                traceback=outcome.traceback,
            )
        record.jobs[f"{outcome.name}/{sequence}"] = entry
    if result.warnings:
        record.warnings[sequence] = result.warnings
    else:
        record.warnings.pop(sequence, None)
    if result.error:
        record.dataset_errors[sequence] = ErrorEntry(result.error, result.traceback or "")
    else:
        record.dataset_errors.pop(sequence, None)
    store.write_manifest(record)


def execute(
    experiment: Experiment,
    jobs: list[Job],
    executor: Callable[[Iterable[Job]], Iterator[JobResult]],
    progress: bool = True,
) -> RunSummary:
    """Run ``jobs`` with ``executor`` and store every result as it arrives."""
    start = time.perf_counter()
    record = manifest(experiment)
    experiment.store.write_manifest(record)
    summary = RunSummary(jobs=len(jobs))
    for entry_id, entry in record.jobs.items():
        if entry.status == OK and entry_id.split("/", 1)[0] in experiment.detectors:
            summary.cached.append(entry_id)
    kept = sorted(set(record.detectors) - set(experiment.detectors))
    if kept and progress:
        print(
            f"kept the stored results of {len(kept)} detector{'s' * (len(kept) != 1)} of "
            f"earlier runs in {experiment.out} (not in this run, same dataset): "
            f"{', '.join(kept)}; the tables and report include them",
            file=sys.stderr,
        )
    for name, error in experiment.load_errors.items():
        summary.failures[f"{name} (failed to load)"] = error
    total_frames = sum(job.sequence.n_frames or 0 for job in jobs)
    # A terminal gets tqdm's bar over frames; a log a line per finished job.
    terminal = is_terminal(sys.stderr)
    bar = make_progress(
        total_frames if terminal else len(jobs),
        "frames" if terminal else "run",
        "frame" if terminal else "jobs",
        per_item=True,
        enabled=progress,
        heartbeat=True,
    )
    frames_done = 0
    try:
        for done, result in enumerate(executor(jobs), start=1):
            store_result(experiment, result, record)
            frames_done += len(result.frames)
            if terminal:
                bar.set_postfix_str(f"jobs {done}/{len(jobs)}")
                bar.update(len(result.frames))
            else:
                bar.set_postfix_str(f"frames {frames_done}/{total_frames}, {result.sequence}")
                bar.update(1)
            if result.error:
                summary.failures[f"dataset/{result.sequence}"] = result.error
            for outcome in result.outcomes:
                entry_id = f"{outcome.name}/{result.sequence}"
                if outcome.status == OK:
                    summary.computed.append(entry_id)
                else:
                    summary.failures[entry_id] = outcome.error
            if result.warnings:
                summary.warnings[result.sequence] = result.warnings
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        bar.close()
    summary.seconds = time.perf_counter() - start
    return summary
