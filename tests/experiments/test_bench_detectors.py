"""The flow reference of ``bench detectors`` (figures are printed, never asserted)."""

import dataclasses

import cv2
import numpy as np
import pytest

from detectors import Detection, create
from detectors.ofdbscan import OFDBSCANParams
from detectors.ofdbscan.flow import DenseFlow, FarnebackParams, FlowParams
from experiments.benchmarks.detectors import (
    benchmark_windows,
    f_score,
    reference_flow,
    time_detector,
    time_flow,
)

#: `bench` runs: minutes on a busy machine; `pytest -m "not slow"` leaves them out.
pytestmark = pytest.mark.slow


def test_the_reference_flow_is_full_resolution_farneback_with_opencvs_sample_values():
    # A textured image shifted by a known (2, 1) px: the reference flow must be the
    # bare OpenCV call with its documented sample values (0.5, 3, 15, 3, 5, 1.2, 0)
    # at full resolution, and recover the shift.
    rng = np.random.default_rng(0)
    noise = (rng.random((120, 160)) * 255).astype(np.uint8)
    previous = cv2.GaussianBlur(noise, (0, 0), 2.0)
    current = np.roll(previous, (1, 2), axis=(0, 1))
    params = reference_flow()
    flow = DenseFlow(params)
    assert flow.prepare(previous).shape == previous.shape  # no downscaling
    field = flow(previous, current)
    bare = cv2.calcOpticalFlowFarneback(previous, current, None, 0.5, 3, 15, 3, 5, 1.2, 0)
    np.testing.assert_array_equal(field, bare)
    inner = field[20:-20, 20:-20]  # away from the wrapped border
    assert np.median(inner[..., 0]) == pytest.approx(2.0, abs=0.05)
    assert np.median(inner[..., 1]) == pytest.approx(1.0, abs=0.05)
    # The faithful detector's flow stage computes the same field.
    np.testing.assert_array_equal(DenseFlow(OFDBSCANParams().flow)(previous, current), bare)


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
