"""The conformance suite over every registered detector, and proof that it can fail."""

from dataclasses import dataclass

import numpy as np
import pytest

from detectors.base import Detection
from detectors.registry import registry
from detectors.testing import check_detector
from plumbing.plugins import construct, takes_seed


@pytest.mark.parametrize("name", sorted(registry.available()))
def test_registered_detector_conforms(name):
    check_detector(registry.get(name))


@dataclass(frozen=True)
class _P:
    size: float = 8.0


class _Good:
    Params = _P

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else _P()
        self.seed = seed

    def reset(self, camera):
        self.rng = np.random.default_rng(self.seed)
        self.count = 0

    def process(self, frame):
        self.count += 1
        x = float(self.rng.uniform(0, 100))
        return [Detection(x, 0, x + self.params.size, self.params.size, score=self.count)]


def test_a_well_behaved_detector_passes():
    check_detector(_Good)


class _GlobalRandom(_Good):
    def process(self, frame):
        x = float(np.random.uniform(0, 100))  # noqa: NPY002 - the defect under test
        return [Detection(x, 0, x + 1, 1)]


class _NoReset(_Good):
    def reset(self, camera):
        if not hasattr(self, "count"):
            super().reset(camera)


class _OutsideImage(_Good):
    def process(self, frame):
        return [Detection(0, 0, frame.image.shape[1] + 5, 10)]


class _Tuple(_Good):
    def process(self, frame):
        return tuple(super().process(frame))


class _Writes(_Good):
    def process(self, frame):
        image = frame.image
        image.flags.writeable = True  # the defect under test: forcing the view writable
        image[0, 0] = 255 - image[0, 0]
        return []


@dataclass
class _MutableParams:
    size: float = 8.0


class _Mutable(_Good):
    Params = _MutableParams


class _ForgetsParams(_Good):
    def __init__(self, params=None, *, seed=0):
        super().__init__(_P(size=1.0), seed=seed)


class _StateInInit(_Good):
    # The defect frame-diff had: state made in the constructor, not in reset().
    def __init__(self, params=None, *, seed=0):
        super().__init__(params, seed=seed)
        self.previous = None


@pytest.mark.parametrize(
    ("cls", "fragment"),
    [
        (_StateInInit, r"only store its arguments \(params, seed\); it also sets previous"),
        (_GlobalRandom, "same seed gave different detections"),
        (_NoReset, "reset\\(\\) does not really reset"),
        (_OutsideImage, "lies outside the 320x240 image"),
        (_Tuple, "must return a list"),
        (_Writes, "modified frame 0"),
        (_Mutable, "must be frozen"),
        (_ForgetsParams, "store params unchanged"),
    ],
)
def test_each_defect_is_caught_with_a_named_check(cls, fragment):
    with pytest.raises(AssertionError, match=fragment):
        check_detector(cls)


class _Seedless:
    """A deterministic detector: its constructor takes no seed."""

    Params = _P

    def __init__(self, params=None):
        self.params = params if params is not None else _P()

    def reset(self, camera):
        self.count = 0

    def process(self, frame):
        self.count += 1
        return [Detection(0, 0, self.params.size, self.params.size, score=self.count)]


def test_a_detector_without_randomness_need_not_take_a_seed():
    check_detector(_Seedless)
    assert construct(_Seedless, _P(size=2.0), seed=5).params == _P(size=2.0)
    assert not takes_seed(_Seedless) and takes_seed(_Good)


def test_a_seedless_detector_runs_in_a_job(monkeypatch):
    from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
    from experiments.jobs import OK, DetectorJob, Job, run_job

    monkeypatch.setattr(registry, "get", lambda name: _Seedless)
    sequence = SyntheticSequence("s", SyntheticSequenceParams(n_frames=3), seed=1)
    result = run_job(Job(sequence, (DetectorJob("seedless", "seedless", _P(), "k"),), 0, 60.0))
    (outcome,) = result.outcomes
    assert outcome.status == OK, outcome.error
    assert outcome.detections["score"].tolist() == [1.0, 2.0, 3.0]
