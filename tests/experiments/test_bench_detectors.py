"""The flow reference of ``bench detectors`` (figures are printed, never asserted)."""

import dataclasses

import pytest

from detectors import Detection, create
from detectors.ofdbscan import OFDBSCANParams
from detectors.ofdbscan.flow import FarnebackParams, FlowParams
from experiments.benchmarks.detectors import (
    benchmark_windows,
    f_score,
    reference_flow,
    time_detector,
    time_flow,
)

#: `bench` runs: minutes on a busy machine; `pytest -m "not slow"` leaves them out.
pytestmark = pytest.mark.slow


def test_the_reference_flow_is_the_paper_detectors_own():
    assert reference_flow() == OFDBSCANParams().flow


def test_time_flow_runs_every_farneback_option():
    (window,) = benchmark_windows(160, 120, 3, (("ocean", "no"),))
    frames = window.frames
    options = FlowParams(
        scale=0.5, farneback=FarnebackParams(use_initial_flow=True, gaussian_window=True)
    )
    assert time_flow(frames, options) > 0
    assert time_flow(frames, dataclasses.replace(options, scale=1.0)) > 0


def test_windows_show_the_intruder_and_f_score_scores_them():
    (window,) = benchmark_windows(160, 120, 4, (("mountains", "yes"),))
    assert len(window.frames) == 4 and len(window.truth) == 4  # the intruder in every frame
    assert set(window.truth["frame"]) == {f.index for f in window.frames}
    # A detector that reports the truth boxes is perfect; one that reports nothing scores 0.
    by_frame = window.truth.groupby("frame")
    perfect = [
        [Detection(r.x0, r.y0, r.x1, r.y1) for r in by_frame.get_group(f.index).itertuples()]
        for f in window.frames
    ]
    assert f_score("oracle", [window], [perfect]) == 1.0
    assert f_score("silent", [window], [[[] for _ in window.frames]]) == 0.0
    seconds, detections = time_detector(create("frame-diff"), window.camera, window.frames)
    assert seconds > 0 and len(detections) == 4
