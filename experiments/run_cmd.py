"""``python -m experiments run`` and ``python -m experiments report``."""

from __future__ import annotations

import argparse
import sys
import time
from functools import partial
from pathlib import Path

from experiments.config import ConfigError, ExperimentConfig, load_config
from experiments.errors import CommandFailed, UsageError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    run = subparsers.add_parser(
        "run",
        help="run detectors over a dataset, score them and write the report",
        description=(
            "Run detectors over a dataset (by default the simulator's 36-sequence paper "
            "grid), score them with the metrics engine and write tables and report.pdf to "
            "results/<experiment>/. 'run all' without --config then runs the "
            "detect-and-avoid experiment (experiments/configs/daa.toml) into results/daa/. "
            "Finished work is kept: an interrupted run started again does only what is "
            "missing."
        ),
    )
    run.add_argument(
        "targets",
        nargs="+",
        metavar="all|DETECTOR",
        help="'all' (every registered detector, or the config's list) or detector names",
    )
    run.add_argument("--config", type=Path, metavar="FILE.toml", help="experiment config")
    run.add_argument(
        "--quick",
        action="store_true",
        help="the dataset's quick profile (whole grid, small and short); name gets '-quick'",
    )
    run.add_argument("--out", type=Path, metavar="DIR", help="output directory")
    run.add_argument(
        "--jobs", type=int, metavar="N", help="local worker processes (default: the cores)"
    )
    run.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on a Dask distributed scheduler instead"
    )
    run.add_argument("--seed", type=int, help="override the experiment seed")
    run.add_argument(
        "--force",
        action="store_true",
        help="redo every job, ignoring the cache; replace another experiment's results in --out",
    )
    run.add_argument(
        "--no-report", action="store_true", help="store results and tables but skip report.pdf"
    )
    run.add_argument(
        "--no-daa",
        action="store_true",
        help="'run all' without --config: the paper experiment only, not the detect-and-avoid one",
    )
    run.set_defaults(func=run_command)

    report = subparsers.add_parser(
        "report",
        help="regenerate tables and report.pdf from stored results",
        description=(
            "Regenerate the tables and report.pdf of an experiment directory from its "
            "stored results only (nothing is run or rendered)."
        ),
    )
    report.add_argument("directory", type=Path, metavar="DIR", help="e.g. results/paper")
    report.set_defaults(func=report_command)


#: The detect-and-avoid experiment `run all` runs after the paper's (without --config).
DAA_CONFIG = Path(__file__).parent / "configs" / "daa.toml"


def _configs(args: argparse.Namespace) -> list[tuple[ExperimentConfig, Path | None]]:
    """The experiments to run, with their output directories.

    ``run all`` without ``--config`` is the paper experiment, then the
    detect-and-avoid one (`DAA_CONFIG`; with ``--out DIR`` it goes to
    ``DIR-daa``, with ``--no-daa`` it is left out); otherwise the one experiment
    of the config (or of the defaults, for named detectors).
    """
    targets = list(args.targets)
    if "all" in targets and len(targets) > 1:
        raise UsageError("give either 'all' or detector names, not both")
    detectors = None if targets == ["all"] else tuple(targets)
    if args.config:
        configs = [(load_config(args.config), args.out)]
    else:
        configs = [(ExperimentConfig(), args.out)]
        if targets == ["all"] and not args.no_daa:
            daa_out = None if args.out is None else args.out.with_name(f"{args.out.name}-daa")
            configs.append((load_config(DAA_CONFIG), daa_out))
    return [
        (config.with_options(detectors=detectors, seed=args.seed, quick=args.quick), out)
        for config, out in configs
    ]


def run_command(args: argparse.Namespace) -> int:
    from experiments import runner

    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    if args.jobs is not None and args.scheduler:
        raise UsageError("--jobs and --scheduler exclude each other")
    try:
        experiments = [runner.resolve(config, out=out) for config, out in _configs(args)]
    except ConfigError as exc:
        raise UsageError(str(exc)) from exc
    code = 0
    for experiment in experiments:
        code = max(code, _run_one(experiment, args))
        if code == 130:
            break
    return code


def _run_one(experiment, args: argparse.Namespace) -> int:
    from experiments import runner, scoring
    from experiments.executors import default_jobs, run_dask, run_local

    store, config = experiment.store, experiment.config
    try:
        store.claim(config.name, config.dataset, config.source, force=args.force)
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    for path in store.remove_stale_temporaries():
        print(f"removed {path}, left by a run that was stopped", file=sys.stderr)
    jobs = runner.plan(experiment, force=args.force)
    if args.scheduler:
        executor = partial(run_dask, address=args.scheduler)
        where = f"Dask scheduler {args.scheduler}"
    else:
        n = args.jobs or default_jobs()
        executor = partial(run_local, n_workers=n)
        where = f"{n} local worker{'s' if n > 1 else ''}"
    n_det = len(experiment.detectors)
    print(
        f"experiment {experiment.config.name!r}: dataset {experiment.config.dataset!r} "
        f"({len(experiment.sequences)} sequences), {n_det} detector{'s' * (n_det != 1)}; "
        f"{len(jobs)} job{'s' * (len(jobs) != 1)} to run on {where}",
        file=sys.stderr,
    )
    try:
        summary = runner.execute(experiment, jobs, executor)
    except RuntimeError as exc:  # executor set-up, e.g. no scheduler
        raise CommandFailed(str(exc)) from exc
    if summary.interrupted:
        print(
            f"interrupted: finished work is stored in {experiment.out}; run the same "
            "command again to do the rest",
            file=sys.stderr,
        )
        return 130
    # The failures first: a report that cannot be built must not hide why.
    _print_summary(experiment, summary)
    start = time.perf_counter()
    if summary.computed or summary.cached:
        pdf = not args.no_report
        outputs = None if args.force else scoring.current_outputs(experiment.out, pdf=pdf)
        if outputs is not None:
            what = "tables and report unchanged (built from these results and this code)"
        else:
            outputs = scoring.write_outputs(experiment.out, pdf=pdf)
            what = f"tables and report in {time.perf_counter() - start:.1f} s"
        print(f"{what}; " + _outputs_line(experiment.out, outputs), file=sys.stderr)
    else:
        print(
            f"no detector finished on any sequence: no tables or report written "
            f"(manifest {experiment.out}/manifest.json)",
            file=sys.stderr,
        )
    return exit_code(summary)


def exit_code(summary) -> int:
    """0 when everything ran, 2 when an input (a sequence's video, images or labels)
    could not be read, else 1 when a detector failed or did not load."""
    if summary.ok:
        return 0
    if any(entry.startswith("dataset/") for entry in summary.failures):
        return 2
    return 1


def _print_summary(experiment, summary) -> None:
    lines = [
        f"done in {summary.seconds:.1f} s: "
        f"{len(summary.computed)} detector runs computed, "
        f"{len(summary.cached)} taken from the cache",
    ]
    for sequence, messages in sorted(summary.warnings.items()):
        for message in messages:
            lines.append(f"warning: {sequence}: {message}")
    for entry, error in sorted(summary.failures.items()):
        lines.append(f"FAILED {entry}: {error.splitlines()[0] if error else ''}")
    if summary.failures:
        lines.append(
            f"{len(summary.failures)} failed (tracebacks in {experiment.out}/manifest.json)"
        )
    print("\n".join(lines), file=sys.stderr)


def _outputs_line(root: Path, outputs: list[Path]) -> str:
    n_tables = sum(1 for p in outputs if p.suffix == ".csv")
    n_figures = sum(1 for p in outputs if p.suffix == ".png")
    parts = [f"{n_tables} tables (CSV, Markdown, LaTeX) in {root}/tables/"]
    if n_figures:
        parts.append(f"{n_figures} figures in {root}/figures/")
    if any(p.name == "report.pdf" for p in outputs):
        parts.append(f"the report {root}/report.pdf")
    return "outputs: " + "; ".join(parts) + f"; manifest {root}/manifest.json"


def report_command(args: argparse.Namespace) -> int:
    from experiments import scoring

    if not (args.directory / "manifest.json").exists():
        raise UsageError(
            f"{args.directory} holds no experiment results (no manifest.json); "
            "run `python -m experiments run ...` first"
        )
    from experiments.store import ResultStore

    try:
        jobs = ResultStore(args.directory).read_manifest().jobs
    except (OSError, ValueError) as exc:
        raise UsageError(f"{args.directory}/manifest.json cannot be read: {exc}") from exc
    if not any(j.status == "ok" for j in jobs.values()):
        raise CommandFailed(
            f"{args.directory}: no detector finished on any sequence, so there is nothing "
            f"to report (the failures are in {args.directory}/manifest.json)"
        )
    start = time.perf_counter()
    outputs = scoring.write_outputs(args.directory, pdf=True)
    print(f"report regenerated in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    print(_outputs_line(args.directory, outputs), file=sys.stderr)
    return 0
