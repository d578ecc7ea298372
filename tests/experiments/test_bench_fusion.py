"""``bench fusion``: every part is timed and the whole is the same detector
(figures are printed, never asserted)."""

from detectors.fusion import FusionParams
from experiments.bench import benchmarks
from experiments.benchmarks.detectors import benchmark_windows
from experiments.benchmarks.fusion import _time_parts


def test_fusion_bench_is_registered_and_times_every_part():
    assert "fusion" in benchmarks()
    (window,) = benchmark_windows(160, 120, 4, (("ocean", "no"),))
    timed = _time_parts(window, FusionParams())
    assert set(timed) == {"tbd", "difference", "tracking", "fusion"}
    assert all(seconds > 0 for seconds in timed.values())
