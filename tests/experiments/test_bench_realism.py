"""``bench realism``: real clips and every camera profile, side by side."""

import math

import pytest

from experiments.bench import BenchOptions, benchmarks
from experiments.benchmarks.realism import bench_realism

#: `bench` runs: minutes on a busy machine; `pytest -m "not slow"` leaves them out.
pytestmark = pytest.mark.slow


def test_realism_benchmark_compares_real_clips_with_every_profile():
    assert "realism" in benchmarks()
    rows = bench_realism(BenchOptions(quick=True))
    real = [r for r in rows if r["source"].startswith("real V_")]
    assert len(real) == 3
    by = {(r["source"], r["camera"]): r for r in rows}
    assert {"real min", "real max"} <= {r["source"] for r in rows}
    ideal = by[("sim ocean-clear-head-on", "ideal")]
    realistic = by[("sim ocean-clear-head-on", "realistic")]
    # The ideal rendering has no noise and no blocks; the realistic camera both.
    assert ideal["noise_120_180"] < 0.2 < realistic["noise_120_180"]
    assert realistic["blockiness"] > ideal["blockiness"]
    for row in rows:
        assert math.isnan(row["edge_10_90_px"]) or 0.5 < row["edge_10_90_px"] < 10
