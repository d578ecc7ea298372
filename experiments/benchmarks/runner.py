"""``bench runner``: wall time of a whole experiment with 1 and with 2 local workers.

Runs ``python -m experiments run all --quick --no-report`` (the simulator's quick
profile: the whole 36-sequence grid, small and short, every registered detector)
cold into temporary directories, once with ``--jobs 1`` and once with ``--jobs 2``,
and prints the wall time, the speed-up and the peak memory of the largest worker.
The report is left out: it is made once, in the parent process, after the jobs, so
it takes the same time whatever ``--jobs`` is (``report DIR`` times it alone).
With ``bench runner --quick`` the run is the tiny synthetic dataset instead (it
checks the benchmark works; the figures mean nothing).
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from experiments.bench import BenchOptions, Row, benchmark

REPO = Path(__file__).resolve().parents[2]
TINY = """
[experiment]
name = "bench-tiny"
[dataset]
name = "synthetic"
[detectors]
names = ["frame-diff"]
"""


def _timed_run(args: list[str]) -> tuple[float, float]:
    """Seconds and peak RSS (MB) of the largest child of one ``run`` command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "experiments", *args],
        cwd=REPO,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    seconds = time.perf_counter() - start
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return seconds, max(peak_kb, before) / 1024.0


@benchmark("runner", "wall time of `run all --quick` with --jobs 1 and 2, speed-up, peak memory")
def bench_runner(options: BenchOptions) -> list[Row]:
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="airprox-bench-") as tmp:
        if options.quick:
            config = Path(tmp) / "tiny.toml"
            config.write_text(TINY)
            base = ["run", "all", "--config", str(config), "--no-report"]
        else:
            base = ["run", "all", "--quick", "--no-report"]
        single = None
        for jobs in (1, 2):
            seconds, peak_mb = _timed_run(
                [*base, "--jobs", str(jobs), "--out", str(Path(tmp) / f"jobs{jobs}")]
            )
            single = seconds if single is None else single
            rows.append(
                {
                    "experiment": "tiny synthetic" if options.quick else "paper-quick",
                    "jobs": jobs,
                    "seconds": seconds,
                    "speedup": single / seconds,
                    "peak_rss_mb": peak_mb,
                }
            )
    return rows
