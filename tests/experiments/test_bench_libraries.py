"""``bench pfsaa-hysteresis`` and ``bench foe-ransac`` are registered and run (quick)."""

import pytest

from experiments.bench import BenchOptions, benchmarks
from experiments.benchmarks.libraries import bench_pfsaa_hysteresis

pytestmark = pytest.mark.slow


def test_hysteresis_benchmark_runs_quickly():
    assert "pfsaa-hysteresis" in benchmarks()
    rows = bench_pfsaa_hysteresis(BenchOptions(quick=True))
    assert [r["size"] for r in rows] == ["640x480", "40x40"]
    for row in rows:
        assert row["pfsaa_ms"] > 0 and row["skimage_ms"] > 0
        # The definitions agree at 4-connectivity; the 8-connected rims differ.
        assert row["differ_4conn_px"] == 0
    assert rows[0]["differ_px"] > 0


def test_foe_benchmark_runs_quickly():
    from experiments.benchmarks.libraries import bench_foe_ransac

    assert "foe-ransac" in benchmarks()
    rows = bench_foe_ransac(BenchOptions(quick=True))
    assert {(r["outliers"], r["method"]) for r in rows} == {
        (o, m) for o in (0.2, 0.4) for m in ("quadrants", "lstsq", "ransac")
    }
    ransac = [r for r in rows if r["method"] == "ransac"]
    assert all(r["max_error_px"] < 3.0 and r["ms"] > 0 for r in ransac)


def test_fast_flow_benchmark_runs_quickly():
    from experiments.benchmarks.libraries import bench_fast_flow

    assert "fast-flow" in benchmarks()
    rows = bench_fast_flow(BenchOptions(quick=True))
    assert rows[0]["ratio_to_flow"] == 1.0
    flows = [r["flow"] for r in rows]
    assert "fast: sparse_to_dense" in flows and "bare: DeepFlow (half size)" in flows
    assert all(r["ms"] > 0 for r in rows)
    assert all(0.0 <= r["f_score"] <= 1.0 for r in rows if "f_score" in r)
