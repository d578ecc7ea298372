"""``bench metrics`` runs (quick mode) and reports what the issue asks for; no timing asserted."""

from __future__ import annotations

import pytest

from experiments.bench import BenchOptions, benchmarks
from experiments.benchmarks.metrics import bench_metrics, false_alarm_workload, workload

#: `bench` runs: minutes on a busy machine; `pytest -m "not slow"` leaves them out.
pytestmark = pytest.mark.slow


def test_bench_metrics_is_registered_and_runs_quick():
    assert "metrics" in benchmarks()
    rows = bench_metrics(BenchOptions(quick=True))
    assert {"frames", "detections", "seconds"} <= set(rows[0])
    scoring = [r for r in rows if not r["stage"].startswith("false tracks")]
    assert all(r["frames"] == 100 and r["detections"] == 500 for r in scoring)
    search = [r for r in rows if r["stage"].startswith("false tracks")]
    assert [r["detections"] for r in search] == [10_000, 10_000]


def test_false_alarm_workload_links_into_tracks():
    from metrics.false_tracks import false_tracks

    dets = false_alarm_workload(5000, with_ids=True)
    by_id = len(false_tracks(dets))
    by_overlap = len(false_tracks(false_alarm_workload(5000, with_ids=False)))
    # 20 % of blobs restart each frame: about 1000 + 5 per sequence start tracks.
    assert 900 < by_id < 1200
    assert abs(by_overlap - by_id) < 0.1 * by_id


def test_workload_is_deterministic_and_sized():
    a = workload(3, 10, seed=1)
    b = workload(3, 10, seed=1)
    for x, y in zip(a, b):
        assert x.equals(y)
    truth, dets, frames = a
    assert (len(truth), len(dets), len(frames)) == (30, 150, 30)
