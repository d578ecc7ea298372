import pandas as pd
import pytest

from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.registry import registry
from experiments.jobs import FAILED, OK, TIMEOUT, DetectorJob, Job, derived_seed, run_job
from plumbing.params import make_params
from tests.experiments.plugins import install_broken


def _sequence(n_frames=5):
    return SyntheticSequence("seq", SyntheticSequenceParams(n_frames=n_frames), seed=1)


def _job(*names, timeout_s=60.0, sequence=None):
    specs = tuple(
        DetectorJob(n, n, make_params(registry.get(n).Params, None, where=n), key=f"k-{n}")
        for n in names
    )
    return Job(sequence or _sequence(), specs, seed=0, timeout_s=timeout_s)


def test_each_frame_goes_to_every_detector_and_results_are_tables():
    result = run_job(_job("frame-diff"))
    assert result.error == "" and list(result.frames["frame"]) == [0, 1, 2, 3, 4]
    (outcome,) = result.outcomes
    assert outcome.status == OK and list(outcome.timings["frame"]) == [0, 1, 2, 3, 4]
    assert (outcome.timings["seconds"] > 0).all()
    assert set(outcome.detections["frame"]) <= {1, 2, 3, 4}
    assert outcome.detections["track"].dtype == pd.Int64Dtype()
    assert len(result.truth) == 5 and result.example_jpg[:2] == b"\xff\xd8"


@pytest.mark.parametrize(
    ("name", "fragment"),
    [
        ("raises", "raised at frame 2: RuntimeError: deliberate failure"),
        ("malformed", "malformed detections at frame 0: expected Detection objects"),
        ("out-of-image", "malformed detections at frame 0: box"),
    ],
)
def test_a_failing_detector_is_isolated(plugin_dist, name, fragment):
    install_broken(plugin_dist)
    result = run_job(_job(name, "frame-diff"))
    broken, good = result.outcomes
    assert broken.status == FAILED and fragment in broken.error
    assert "sequence 'seq'" in broken.error
    assert broken.detections.empty
    if name == "raises":
        assert "deliberate failure" in broken.traceback
    assert good.status == OK and len(good.timings) == 5


def test_time_limit_stops_a_slow_and_a_hanging_detector(plugin_dist):
    install_broken(plugin_dist)
    result = run_job(_job("slow", "hangs", "frame-diff", timeout_s=0.5))
    slow, hangs, good = result.outcomes
    assert slow.status == TIMEOUT and "time limit of 0.5 s" in slow.error
    assert hangs.status == TIMEOUT
    assert good.status == OK and len(good.timings) == 5


def test_dataset_failure_fails_the_job_with_the_sequence_named():
    class Broken(SyntheticSequence):
        def frames(self):
            yield from list(super().frames())[:2]
            raise OSError("disk on fire")

    seq = Broken("bad", SyntheticSequenceParams(n_frames=5), seed=0)
    result = run_job(_job("frame-diff", sequence=seq))
    assert "dataset error in sequence 'bad': OSError: disk on fire" in result.error
    assert result.outcomes[0].status == FAILED


def test_derived_seeds_are_stable_and_distinct():
    assert derived_seed(0, "a", "x") == derived_seed(0, "a", "x")
    assert len({derived_seed(0, s, "x") for s in "abcdef"}) == 6
    assert 0 <= derived_seed(123, "q") < 2**32
