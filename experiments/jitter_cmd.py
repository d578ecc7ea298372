"""``python -m experiments jitter``: the jitter study (README, "The jitter study").

The paper: "The effect of jitter was not considered in our tests and would be a
valuable topic for future work". The study runs one ordinary experiment per
jitter level (``[jitter] levels_px``, RMS per axis in pixels of the camera's
focal length) and puts the levels side by side (`reports.jitter`). The config
is an experiment config plus a ``[jitter]`` table::

    [jitter]
    levels_px = [0.0, 0.5, 1.0, 2.0, 4.0]   # >= 0, pixels RMS (pitch and yaw)
    vibration_share = 0.5     # fraction of the jitter power in engine vibration
    vibration_hz = 5.0        # below the frame rate's Nyquist frequency
    airframe_corner_hz = 0.5  # the rest: low-frequency airframe motion

A level of ``p`` px is an attitude jitter (`datasets.sim.jitter`) of RMS
``degrees(p / fx)`` per axis (roll at its default half weight), split between
airframe motion and vibration by power. Each level's results go to
``results/<name>[-quick]/<p>px/`` (resumable like ``run``); the side-by-side
tables and ``jitter-report.pdf`` to ``results/<name>[-quick]/``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
import tomllib
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

from experiments.config import ConfigError, ExperimentConfig, parse_config
from experiments.errors import CommandFailed, UsageError
from plumbing.params import ParamError, make_params, param, validate

DEFAULT_CONFIG = Path(__file__).parent / "configs" / "jitter.toml"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "jitter",
        help="the jitter study: every detector at several camera-jitter levels",
        description=__doc__.split("\n\n")[1],
    )
    p.add_argument("--config", default=str(DEFAULT_CONFIG), metavar="FILE.toml")
    p.add_argument("--quick", action="store_true", help="the quick profile (320x240, 50 frames)")
    p.add_argument("--jobs", type=int, default=1, help="local worker processes (default 1)")
    p.add_argument("--out", default=None, help="output directory (default results/<name>)")
    p.add_argument("--no-report", action="store_true", help="tables only, no PDF")
    p.set_defaults(func=jitter_command)


@dataclass(frozen=True)
class JitterStudy:
    """The ``[jitter]`` table of a jitter study.

    Attributes
    ----------
    levels_px : tuple of float
        Jitter levels, pixels RMS per axis at the camera's focal length (required:
        a non-empty list of distinct numbers >= 0).
    vibration_share : float
        Share of each level's power in the engine vibration (the rest is airframe
        motion), default 0.5.
    vibration_hz, airframe_corner_hz : float
        `datasets.sim.jitter.JitterParams` of every level, defaults 5 and 0.5 Hz.
    """

    levels_px: tuple[float, ...] = param((), ge=0, finite=True, each=True)
    vibration_share: float = param(0.5, ge=0.0, le=1.0)
    vibration_hz: float = param(5.0, ge=0.1, le=1000.0)
    airframe_corner_hz: float = param(0.5, ge=0.01, le=100.0)

    def __post_init__(self) -> None:
        distinct = len(set(self.levels_px)) == len(self.levels_px)
        # The empty default is the table's "not given"; `parse_jitter` requires levels.
        validate(self, [("levels_px", distinct, "a list of distinct levels (pixels RMS)")])


def parse_jitter(data: dict[str, Any], source: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a study config into the experiment part and the checked ``[jitter]`` table.

    Returns
    -------
    (dict, dict)
        The config without ``[jitter]``, and the `JitterStudy` as a dict (levels
        sorted).

    Raises
    ------
    ConfigError
        Naming the file, the key and its valid range.
    """
    data = dict(data)
    table = data.pop("jitter", None)
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: a jitter study needs a [jitter] table with levels_px")
    try:
        study = make_params(JitterStudy, table, where=f"{source}: [jitter]")
    except ParamError as exc:
        raise ConfigError(str(exc)) from None
    if not study.levels_px:
        raise ConfigError(
            f"{source}: [jitter]: JitterStudy.levels_px: must be a non-empty list of distinct "
            f"numbers >= 0 (pixels RMS), got {table.get('levels_px')!r}"
        )
    spec = {**dataclasses.asdict(study), "levels_px": sorted(study.levels_px)}
    return data, spec


def load_study(path: str | Path) -> tuple[ExperimentConfig, dict[str, Any]]:
    """Read a jitter-study config: the experiment and the checked ``[jitter]`` table.

    Raises
    ------
    ConfigError
        The file cannot be read, or a key is unknown or out of range (named).
    """
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"config file {path} cannot be read: {exc}") from None
    data, spec = parse_jitter(data, str(path))
    config = parse_config(data, str(path))
    if config.dataset != "sim":
        raise ConfigError(f"{path}: the jitter study needs [dataset] name = 'sim'")
    return config, spec


def level_params(config: ExperimentConfig, spec: dict[str, Any], level_px: float) -> dict:
    """The dataset parameters of one level: the attitude jitter whose RMS per
    axis is ``level_px`` pixels of the resolved camera's focal length."""
    from datasets.sim import SimParams
    from datasets.sim.scene import sim_camera
    from plumbing.params import make_params

    fx = sim_camera(make_params(SimParams, config.dataset_params, "dataset 'sim'")).fx
    deg = math.degrees(level_px / fx)
    share = spec["vibration_share"]
    jitter = {
        "airframe_deg_rms": deg * math.sqrt(1 - share),
        "airframe_corner_hz": spec["airframe_corner_hz"],
        "vibration_deg_rms": deg * math.sqrt(share),
        "vibration_hz": spec["vibration_hz"],
    }
    return {**config.dataset_params, "attitude_jitter": jitter}


def level_label(level_px: float) -> str:
    return f"{level_px:g}px"


def jitter_command(args: argparse.Namespace) -> int:
    from experiments import runner
    from experiments.executors import run_local
    from experiments.scoring import jitter_scores, load_results
    from reports.jitter import write_study

    if args.jobs < 1:
        raise UsageError(f"--jobs must be >= 1, got {args.jobs}")
    try:
        config, spec = load_study(args.config)
    except ConfigError as exc:
        raise UsageError(str(exc)) from exc
    base = config.with_options(quick=args.quick)
    root = Path(args.out) if args.out else Path("results") / base.name
    done = []
    start = time.perf_counter()
    for level in spec["levels_px"]:
        label = level_label(level)
        try:
            config = replace(
                base, name=f"{base.name}-{label}", dataset_params=level_params(base, spec, level)
            )
            experiment = runner.resolve(config, out=root / label)
        except (ConfigError, ValueError) as exc:
            raise UsageError(str(exc)) from exc
        jobs = runner.plan(experiment)
        print(f"jitter {label}: {len(jobs)} jobs", file=sys.stderr)
        summary = runner.execute(experiment, jobs, partial(run_local, n_workers=args.jobs))
        if summary.interrupted:
            print(f"interrupted: run the same command again to finish ({root})", file=sys.stderr)
            return 130
        if not summary.ok:
            raise CommandFailed(f"jitter {label}: some jobs failed; see {root / label}")
        done.append((level, load_results(root / label)))
    outputs = write_study(*jitter_scores(done), root, pdf=not args.no_report)
    print(f"done in {time.perf_counter() - start:.1f} s: " + ", ".join(map(str, outputs)))
    return 0
