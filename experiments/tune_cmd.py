"""``python -m experiments tune DETECTOR``: tune a detector on the validation split.

See `experiments.tune` for what a study is and what it writes.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from contextlib import nullcontext
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from experiments.config import ConfigError, ExperimentConfig, load_config
from experiments.errors import CommandFailed, UsageError

if TYPE_CHECKING:
    from experiments.tune import TuneSpec


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "tune",
        help="tune a detector's parameters on the validation split (Optuna), score test once",
        description=(
            "Search the detector's declared search space with a seeded TPE sampler "
            "(Optuna) for the parameters that maximise the config's [tune] objective "
            "(F on the paper protocol by default) on the validation split "
            "([splits] validation; default simulator seeds 1-3) only; then score the "
            "test split ([splits] test; default seed 0) once with the best parameters. "
            "Writes OUT/best.toml (a config `run` accepts), history.csv, history.png, "
            "importances.csv and summary.md (validation, test and the gap). The study is "
            "kept in OUT/study.db: a stopped tune started again resumes with its "
            "finished trials."
        ),
    )
    parser.add_argument("detector", metavar="DETECTOR", help="a registered detector")
    parser.add_argument("--config", type=Path, metavar="FILE.toml", help="experiment config")
    parser.add_argument(
        "--quick", action="store_true", help="the dataset's quick profile (small and short)"
    )
    parser.add_argument(
        "--trials", type=int, metavar="N", help="finished trials to reach (default: [tune] trials)"
    )
    parser.add_argument(
        "--jobs", type=int, metavar="N", help="local worker processes (default: the cores)"
    )
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="run the trials on a Dask distributed scheduler"
    )
    parser.add_argument(
        "--out", type=Path, metavar="DIR", help="study folder (default results/tune/<name>)"
    )
    parser.set_defaults(func=tune_command)


def executor_for(jobs: int | None, scheduler: str | None):
    """The executor of ``--jobs`` / ``--scheduler`` (a context manager) and a
    description of it."""
    from experiments.executors import default_jobs, run_dask
    from experiments.tune import LocalPool

    if scheduler:
        return nullcontext(partial(run_dask, address=scheduler)), f"Dask scheduler {scheduler}"
    n = jobs or default_jobs()
    return LocalPool(n), f"{n} local worker{'s' * (n > 1)}"


def tune_command(args: argparse.Namespace) -> int:
    from experiments import tune

    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    if args.jobs is not None and args.scheduler:
        raise UsageError("--jobs and --scheduler exclude each other")
    if args.trials is not None and args.trials < 1:
        raise UsageError(f"--trials must be >= 1, got {args.trials}")
    try:
        config = load_config(args.config) if args.config else ExperimentConfig()
        config = config.with_options(quick=args.quick)
        out = args.out or Path("results") / "tune" / f"{config.name}-{args.detector}"
        spec = tune.resolve_tune(args.detector, config, out)
        lock = tune.StudyLock(out)
    except (ConfigError, tune.TuneError) as exc:
        raise UsageError(str(exc)) from exc
    with lock:
        return _tune(args, config, spec, out)


def _tune(args: argparse.Namespace, config: ExperimentConfig, spec: TuneSpec, out: Path) -> int:
    """The tune itself, with the study folder locked."""
    from experiments import tune

    try:
        study = tune.open_study(spec)
    except tune.TuneError as exc:
        raise UsageError(str(exc)) from exc
    n_trials = args.trials or config.tune.trials
    pool, where = executor_for(args.jobs, args.scheduler)
    done = len(tune.completed(study))
    n_val = sum(len(s) for s in spec.validation.sequences.values())
    print(
        f"tune {args.detector!r}: {len(spec.space)} parameters "
        f"({', '.join(spec.space)}), objective {config.tune.objective}, validation "
        f"{spec.validation.split.describe()} ({n_val} sequences); {done} of {n_trials} "
        f"trials done, the rest in batches of {config.tune.batch} on {where}; study in {out}",
        file=sys.stderr,
    )
    start = time.perf_counter()
    log = partial(print, file=sys.stderr, flush=True)
    with pool as executor:
        try:
            study = tune.run_study(spec, n_trials, executor, log=log, progress=True)
        except KeyboardInterrupt:
            print(
                f"interrupted: the finished trials are kept in {out}/study.db; run the same "
                "command again to go on",
                file=sys.stderr,
            )
            return 130
        except (RuntimeError, tune.TuneError) as exc:  # e.g. no scheduler
            raise CommandFailed(str(exc)) from exc
        seconds = time.perf_counter() - start
        command = "python -m experiments " + shlex.join(sys.argv[1:] or ["tune"])
        paths = tune.write_outputs(spec, study, executor, command, progress=True)
    print(
        f"{len(tune.completed(study)) - done} trials in {seconds:.1f} s; best trial "
        f"{study.best_trial.number}, validation objective {study.best_value:.4f}",
        file=sys.stderr,
    )
    print((out / "summary.md").read_text(), file=sys.stderr)
    print("outputs: " + ", ".join(str(p) for p in paths.values()), file=sys.stderr)
    return 0
