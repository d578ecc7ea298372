import math

import pytest

from experiments.bench import BenchOptions, benchmarks
from experiments.benchmarks.tbd import (
    SIM_CALIBRATION_SEEDS,
    bench_tbd,
    bench_tbd_calibration,
    bench_tbd_calibration_sim,
)

#: `bench` runs: minutes on a busy machine; `pytest -m "not slow"` leaves them out.
pytestmark = pytest.mark.slow


def test_tbd_benchmarks_are_registered_and_run_quickly():
    assert {"tbd", "tbd-calib", "tbd-calib-sim"} <= set(benchmarks())
    rows = bench_tbd(BenchOptions(quick=True))
    stages = {row["stage"] for row in rows}
    assert any(s.startswith("max-product predict, grouped, 5 dilations") for s in stages)
    assert {row["size"] for row in rows} == {"640x480", "1280x720"}
    assert all(row["ms"] > 0 for row in rows)


def test_calibration_rows_report_the_default_thresholds_false_alarm_rate():
    rows = bench_tbd_calibration(BenchOptions(quick=True))
    pooled = [row for row in rows if row["size"] == "pooled"]
    assert [row["detector"] for row in pooled] == ["CmoHmmDetector", "CmoViterbiDetector"]
    for row in pooled:
        assert row["frames"] == 60  # 3 noise levels x 2 sequences x 10 frames after warm-up
        assert 0.0 <= row["fa_rate_default"] <= 1.0 and math.isfinite(row["threshold_at_rate"])
        assert 0.0 <= row["fa_rate_sky"] <= 1.0
        # Properties of the quantile threshold ("higher" interpolation): no more than
        # the wanted rate of frames exceeds it, none exceeds the maximum, and a
        # higher threshold never fires more often.
        rate = row["rate"]
        assert row["threshold_at_rate"] <= row["max"]
        if row["default_threshold"] >= row["threshold_at_rate"]:
            assert row["fa_rate_default"] <= rate
        if row["default_threshold"] >= row["max"]:
            assert row["fa_rate_default"] == 0.0
        if row["sky_threshold"] >= row["default_threshold"]:
            assert row["fa_rate_sky"] <= row["fa_rate_default"]
        else:
            assert row["fa_rate_sky"] >= row["fa_rate_default"]


def test_sim_calibration_runs_on_the_intruder_free_sequences_of_a_nonzero_seed():
    rows = bench_tbd_calibration_sim(BenchOptions(quick=True))
    pooled = [row for row in rows if row["footage"] == "pooled"]
    assert [row["detector"] for row in pooled] == ["CmoHmmDetector", "CmoViterbiDetector"]
    places = {row["footage"] for row in rows} - {"pooled"}
    assert places == {"ocean-no", "ocean-yes", "mountains-no", "mountains-yes"}
    for row in pooled:
        assert row["frames"] == 4 * (50 - 15)  # 4 quick sequences of 50 frames after warm-up
        assert row["threshold@0.01"] <= row["threshold@0.001"] <= row["max"]
        assert 0.0 <= row["fa_rate_default"] <= 1.0
        # A threshold at or above the pooled quantile fires at most at that rate (a
        # rate below one frame in the pool is computed at one frame).
        for rate in (0.01, 0.001):
            if row["default_threshold"] >= row[f"threshold@{rate:g}"]:
                assert row["fa_rate_default"] <= max(rate, 1.0 / row["frames"])
        if row["default_threshold"] >= row["max"]:
            assert row["fa_rate_default"] == 0.0
    assert SIM_CALIBRATION_SEEDS[0] != 0 and 0 not in SIM_CALIBRATION_SEEDS
