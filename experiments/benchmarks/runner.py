"""``bench runner``: wall time of a whole experiment with 1 and with 2 local workers.

Runs ``python -m experiments run all --quick --no-report`` (the simulator's quick
profile: the whole 36-sequence grid, small and short, every registered detector)
cold into temporary directories, once with ``--jobs 1`` and once with ``--jobs 2``,
and prints the wall time and its speed-up, the time and speed-up of the jobs alone
(the runner's ``done in`` figure: no interpreter start-up, no tables), and the peak
memory of the largest process of each run.
The report is left out: it is made once, in the parent process, after the jobs, so
it takes the same time whatever ``--jobs`` is (``report DIR`` times it alone).
With ``bench runner --quick`` the run is the tiny synthetic dataset instead (it
checks the benchmark works; the figures mean nothing).
"""

from __future__ import annotations

import re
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


# Runs one command and prints its children's peak RSS: measured in a fresh process
# per run, because RUSAGE_CHILDREN of this one would carry the earlier run's peak.
_MEASURE = (
    "import resource, subprocess, sys; "
    "code = subprocess.run(sys.argv[1:]).returncode; "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); "
    "sys.exit(code)"
)
_DONE = re.compile(r"done in ([0-9.]+) s")


def _timed_run(args: list[str]) -> tuple[float, float, float]:
    """Wall seconds, seconds of the jobs alone, and peak RSS (MB) of one ``run`` command.

    The jobs' seconds are the runner's own figure (``done in ... s``): the command's
    wall time less the interpreter start-up and the tables, which do not depend on
    ``--jobs``.
    """
    start = time.perf_counter()
    completed = subprocess.run(
        [sys.executable, "-c", _MEASURE, sys.executable, "-m", "experiments", *args],
        cwd=REPO,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    seconds = time.perf_counter() - start
    done = _DONE.search(completed.stderr)
    if done is None:
        raise RuntimeError(f"bench runner: no 'done in' line from run {' '.join(args)}")
    peak_kb = float(completed.stderr.strip().splitlines()[-1])
    return seconds, float(done.group(1)), peak_kb / 1024.0


@benchmark("runner", "wall time of `run all --quick` with --jobs 1 and 2, speed-ups, peak memory")
def bench_runner(options: BenchOptions) -> list[Row]:
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="airprox-bench-") as tmp:
        if options.quick:
            config = Path(tmp) / "tiny.toml"
            config.write_text(TINY)
            base = ["run", "all", "--config", str(config), "--no-report"]
        else:
            base = ["run", "all", "--quick", "--no-report", "--no-daa"]
        single: tuple[float, float] | None = None
        for jobs in (1, 2):
            seconds, job_seconds, peak_mb = _timed_run(
                [*base, "--jobs", str(jobs), "--out", str(Path(tmp) / f"jobs{jobs}")]
            )
            single = (seconds, job_seconds) if single is None else single
            rows.append(
                {
                    "experiment": "tiny synthetic" if options.quick else "paper-quick",
                    "jobs": jobs,
                    "seconds": seconds,
                    "speedup": single[0] / seconds,
                    "job_seconds": job_seconds,
                    "job_speedup": single[1] / job_seconds,
                    "peak_rss_mb": peak_mb,
                }
            )
    return rows
