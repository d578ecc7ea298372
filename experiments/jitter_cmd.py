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
import math
import sys
import time
import tomllib
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

from experiments.config import ConfigError, ExperimentConfig, parse_config
from experiments.errors import CommandFailed, UsageError

DEFAULT_CONFIG = Path(__file__).parent / "configs" / "jitter.toml"
JITTER_KEYS = ("levels_px", "vibration_share", "vibration_hz", "airframe_corner_hz")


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


def _number(table: dict, key: str, default: float, lo: float, hi: float, source: str) -> float:
    value = table.get(key, default)
    if not (isinstance(value, int | float) and not isinstance(value, bool) and lo <= value <= hi):
        raise ConfigError(
            f"{source}: [jitter] {key} must be a number in [{lo:g}, {hi:g}], got {value!r}"
        )
    return float(value)


def parse_jitter(data: dict[str, Any], source: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Split a study config into the experiment part and the checked ``[jitter]`` table.

    Raises
    ------
    ConfigError
        Naming the file, the key and its valid range.
    """
    data = dict(data)
    table = data.pop("jitter", None)
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: a jitter study needs a [jitter] table with levels_px")
    unknown = sorted(set(table) - set(JITTER_KEYS))
    if unknown:
        raise ConfigError(
            f"{source}: unknown key {unknown[0]!r} in [jitter]; valid keys: "
            f"{', '.join(JITTER_KEYS)}"
        )
    levels = table.get("levels_px")
    if (
        not isinstance(levels, list)
        or not levels
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in levels)
        or any(not math.isfinite(v) or v < 0 for v in levels)
        or len(set(levels)) != len(levels)
    ):
        raise ConfigError(
            f"{source}: [jitter] levels_px must be a non-empty list of distinct numbers >= 0 "
            f"(pixels RMS), got {levels!r}"
        )
    spec = {
        "levels_px": sorted(float(v) for v in levels),
        "vibration_share": _number(table, "vibration_share", 0.5, 0.0, 1.0, source),
        "vibration_hz": _number(table, "vibration_hz", 5.0, 0.1, 1000.0, source),
        "airframe_corner_hz": _number(table, "airframe_corner_hz", 0.5, 0.01, 100.0, source),
    }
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
