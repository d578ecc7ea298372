"""``bench horizon`` is registered and runs (quick)."""

import math

from experiments.bench import BenchOptions, benchmarks
from experiments.benchmarks.horizon import bench_horizon


def test_horizon_benchmark_runs_quickly():
    assert "horizon" in benchmarks()
    rows = bench_horizon(BenchOptions(quick=True))
    assert {r["estimate"] for r in rows} == {"attitude", "image (otsu)", "image (ridge)"}
    assert {r["size"] for r in rows} == {"640x480", "1280x720"}
    for row in rows:
        assert row["ms_per_frame"] > 0
    attitude = [r for r in rows if r["estimate"] == "attitude"]
    # The attitude's line is the exact one on the simulator's level frames.
    assert all(r["found"] == "2/2" and r["mean_abs_offset_px"] < 1e-6 for r in attitude)
    assert all(not math.isnan(r["mean_abs_offset_px"]) for r in attitude)


def test_accuracy_benchmarks_run_quickly():
    from experiments.benchmarks.ownship import bench_horizon_error, bench_ownship_foe

    assert {"ownship-foe", "horizon-error"} <= set(benchmarks())
    rows = bench_ownship_foe(BenchOptions(quick=True))
    assert {r["jitter_px"] for r in rows} == {0.0, 2.0}
    assert all(r["predicted_max_px"] < 1e-6 for r in rows)  # the prediction is exact
    rows = bench_horizon_error(BenchOptions(quick=True))
    attitude = [r for r in rows if r["estimate"] == "attitude"]
    assert len(attitude) == 4 and all(abs(r["offset_median_px"]) < 1e-6 for r in attitude)
