"""``python -m experiments bench NAME``: named benchmarks that print their figures.

A benchmark is a function registered with `benchmark`; it takes `BenchOptions` and
returns rows (flat dicts, column name to value) that the command prints as a table,
or with ``--json`` as a JSON list. Benchmarks live in the modules of
`BENCHMARK_MODULES` and measure on one core (OpenCV and BLAS threads limited to one)
so that their figures compare across machines with different core counts.

Benchmarks are measurements, not tests: nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from experiments.errors import UsageError
from plumbing.params import param, validate

#: Modules that register benchmarks (imported when the command runs).
BENCHMARK_MODULES: tuple[str, ...] = (
    "experiments.benchmarks.detectors",
    "experiments.benchmarks.footage",
    "experiments.benchmarks.fusion",
    "experiments.benchmarks.horizon",
    "experiments.benchmarks.libraries",
    "experiments.benchmarks.metrics",
    "experiments.benchmarks.ownship",
    "experiments.benchmarks.realism",
    "experiments.benchmarks.runner",
    "experiments.benchmarks.sim",
    "experiments.benchmarks.tbd",
    "experiments.benchmarks.tune",
)

Row = dict[str, Any]


@dataclass(frozen=True)
class BenchOptions:
    """Options every benchmark receives.

    Attributes
    ----------
    quick : bool
        Measure on very few frames: checks that the benchmark runs (for tests),
        the figures are not meaningful.
    repeat : int
        How many times to repeat each measurement (the fastest is kept).
    """

    quick: bool = False
    repeat: int = param(3, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class Benchmark:
    name: str
    description: str
    func: Callable[[BenchOptions], list[Row]]


_BENCHMARKS: dict[str, Benchmark] = {}


def benchmark(name: str, description: str) -> Callable[[Callable], Callable]:
    """Register the decorated function as the benchmark ``name``."""

    def decorate(func: Callable[[BenchOptions], list[Row]]) -> Callable:
        if name in _BENCHMARKS and _BENCHMARKS[name].func is not func:
            raise ValueError(f"benchmark {name!r} is registered twice")
        _BENCHMARKS[name] = Benchmark(name, description, func)
        return func

    return decorate


def best_ms(func: Callable[[], object], calls: int, repeat: int) -> float:
    """Milliseconds per call of ``func``: the best of ``repeat`` timings of ``calls``
    calls each (the minimum is the least disturbed by other work on the machine)."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            func()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e3


def benchmarks() -> dict[str, Benchmark]:
    """All registered benchmarks, by name."""
    for module in BENCHMARK_MODULES:
        importlib.import_module(module)
    return dict(sorted(_BENCHMARKS.items()))


def format_table(rows: list[Row]) -> str:
    """Rows as an aligned text table (floats with 4 significant digits)."""
    if not rows:
        return "(no rows)"
    columns: list[str] = []
    for row in rows:
        columns += [c for c in row if c not in columns]

    def cell(value: Any) -> str:
        if isinstance(value, float):
            return "nan" if math.isnan(value) else f"{value:.4g}"
        return "" if value is None else str(value)

    cells = [[cell(row.get(c)) for c in columns] for row in rows]
    widths = [max(len(c), *(len(r[i]) for r in cells)) for i, c in enumerate(columns)]
    numeric = [
        all(isinstance(row.get(c), int | float) or row.get(c) is None for row in rows)
        for c in columns
    ]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += [
        "  ".join(v.rjust(w) if num else v.ljust(w) for v, w, num in zip(r, widths, numeric))
        for r in cells
    ]
    return "\n".join(lines)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="run a named benchmark and print its figures",
        description=(
            "Run a named benchmark on one core and print its figures as a table. "
            "Without NAME, list the benchmarks."
        ),
    )
    parser.add_argument("name", nargs="?", metavar="NAME", help="benchmark to run")
    parser.add_argument("--json", action="store_true", help="print the rows as a JSON list")
    parser.add_argument(
        "--quick", action="store_true", help="very few frames: check it runs, figures meaningless"
    )
    parser.add_argument("--repeat", type=int, default=3, help="repetitions, best kept (default 3)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    known = benchmarks()
    if args.name is None:
        width = max(len(name) for name in known)
        for bench in known.values():
            print(f"{bench.name:<{width}}  {bench.description}")
        return 0
    if args.name not in known:
        raise UsageError(f"unknown benchmark {args.name!r}; choose from: {', '.join(known)}")
    if args.repeat < 1:
        raise UsageError(f"--repeat must be >= 1, got {args.repeat}")
    from experiments.jobs import limit_threads  # one thread, as in a run's workers

    limit_threads()
    rows = known[args.name].func(BenchOptions(quick=args.quick, repeat=args.repeat))
    if args.json:
        json.dump(rows, sys.stdout, indent=1, default=_json_default)
        print()
    else:
        print(f"benchmark {args.name}: {known[args.name].description}")
        print(format_table(rows))
    return 0


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")
