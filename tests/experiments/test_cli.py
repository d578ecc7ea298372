import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cli import main

REPO = Path(__file__).resolve().parents[2]


def test_help_lists_the_commands(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "list" in out and "bench" in out


@pytest.mark.parametrize("command", ["list", "bench"])
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_unknown_command_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_unknown_benchmark_is_a_usage_error_naming_the_choices(capsys):
    assert main(["bench", "warp-drive"]) == 2
    err = capsys.readouterr().err
    assert "unknown benchmark 'warp-drive'" in err and "detectors" in err


def test_bench_without_name_lists_benchmarks(capsys):
    assert main(["bench"]) == 0
    assert "detectors" in capsys.readouterr().out


def _bench_rows(name: str) -> list[dict]:
    """The rows of ``bench NAME --quick --json``, run as a user would (a subprocess)."""
    result = subprocess.run(
        [sys.executable, "-m", "experiments", "bench", name, "--quick", "--json"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_bench_detectors_json_rows_are_flat_objects():
    rows = _bench_rows("detectors")
    assert {"detector", "size", "ms_per_frame", "ratio_to_flow"} <= set(rows[0])
    assert all(not isinstance(v, dict | list) for row in rows for v in row.values())
    names = {(r["detector"], r["size"]) for r in rows}
    assert ("farneback (reference)", "640x480") in names and ("frame-diff", "1280x720") in names
    flow = next(r for r in rows if r["detector"] == "farneback (reference)")
    assert flow["ratio_to_flow"] == 1.0


def test_bench_runner_times_both_worker_counts_and_each_runs_own_peak():
    rows = _bench_rows("runner")
    assert [r["jobs"] for r in rows] == [1, 2]
    for row in rows:
        # The jobs are part of the command; the peak is a real process's (MB).
        assert 0 <= row["job_seconds"] < row["seconds"]
        assert 50 < row["peak_rss_mb"] < 4096
    # Speed-ups are relative to the one-worker run, the first row.
    assert rows[0]["speedup"] == 1 and rows[0]["job_speedup"] == 1
    assert all(math.isfinite(r["speedup"]) and r["speedup"] > 0 for r in rows)
    assert all(math.isfinite(r["job_speedup"]) and r["job_speedup"] > 0 for r in rows)


def test_list_params_shows_nested_tables_with_dotted_names(capsys):
    assert main(["list", "--params"]) == 0
    out = capsys.readouterr().out
    assert "threshold : float = 25.0" in out  # frame-diff
    assert "filter.n_particles : int = " in out  # pf-saa's nested table
