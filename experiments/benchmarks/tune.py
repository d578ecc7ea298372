"""``bench tune``: trials per minute of a tiny study with 1 and with 2 local workers.

The study: ``cmo-hmm`` on the simulator's quick profile, one environment and sky
(``ocean``, clear: the 9 encounters of the quick grid's first block), the
validation split seed 1 only, 4 trials in one batch (the default ``[tune] batch``,
`experiments.tune`), into
temporary folders: once with 1 worker, once with 2 (a `experiments.tune.LocalPool`
each, started cold). The test split is not scored (that is the same for any number
of workers). With ``bench tune --quick`` the study is `frame-diff` on the tiny
synthetic dataset (it checks the benchmark works; the figures mean nothing).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from experiments.bench import BenchOptions, Row, benchmark

TRIALS = 4


def _config(quick: bool):
    from experiments.config import parse_config

    if quick:
        data = {
            "experiment": {"name": "bench-tune-tiny"},
            "dataset": {
                "name": "synthetic",
                "params": {"sequence": {"n_frames": 6, "width": 64, "height": 48}},
            },
        }
        detector = "frame-diff"
    else:
        data = {
            "experiment": {"name": "bench-tune"},
            "dataset": {
                "name": "sim",
                "params": {"profile": "quick", "environments": ["ocean"], "clouds": ["no"]},
            },
        }
        detector = "cmo-hmm"
    data["splits"] = {"validation": {"seeds": [1]}, "test": {"seeds": [0]}}
    data["tune"] = {"trials": TRIALS, "seed": 0}
    return detector, parse_config(data, "bench tune")


@benchmark("tune", "trials per minute of a tiny `tune` study (cmo-hmm, quick) with 1 and 2 workers")
def bench_tune(options: BenchOptions) -> list[Row]:
    from experiments.tune import LocalPool, resolve_tune, run_study

    detector, config = _config(options.quick)
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="airprox-bench-tune-") as tmp:
        first = None
        for workers in (1, 2):
            spec = resolve_tune(detector, config, Path(tmp) / f"workers{workers}")
            n_sequences = sum(len(s) for s in spec.validation.sequences.values())
            start = time.perf_counter()
            with LocalPool(workers) as pool:
                run_study(spec, TRIALS, pool)
            seconds = time.perf_counter() - start
            first = seconds if first is None else first
            rows.append(
                {
                    "detector": detector,
                    "sequences": n_sequences,
                    "trials": TRIALS,
                    "workers": workers,
                    "seconds": seconds,
                    "trials_per_minute": 60.0 * TRIALS / seconds,
                    "speedup": first / seconds,
                }
            )
    return rows
