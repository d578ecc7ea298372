"""The two registered detectors end to end, and stages 3-6 on known flow fields."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.explain import Explanation, check_explain
from detectors.ofdbscan import (
    OFDBSCANDetector,
    OFDBSCANFastDetector,
    OFDBSCANFastParams,
    OFDBSCANParams,
)
from detectors.ofdbscan import detector as detector_module
from detectors.ofdbscan.detector import analyse_flow
from detectors.ofdbscan.flow import FlowParams
from detectors.ofdbscan.foe import FOEParams
from detectors.ofdbscan.temporal import FlowAverage
from detectors.ofdbscan.vectors import VectorParams, cell_flow, make_grid, sample_vectors
from detectors.registry import registry
from plumbing.params import ParamError
from tests.detectors.ofdbscan.fields import expansion_flow, moving_scene, patch_box

DETECTORS = [OFDBSCANDetector, OFDBSCANFastDetector]


def _contains(det, box):
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    return det.x0 <= cx <= det.x1 and det.y0 <= cy <= det.y1


def _run(cls, sequence, params=None):
    detector = cls(params)
    detector.reset(sequence.camera)
    return [detector.explain(frame) for frame in sequence.frames()]


def test_both_variants_are_registered_with_their_params():
    assert registry.get("of-foe-dbscan") is OFDBSCANDetector
    assert registry.get("of-foe-dbscan-fast") is OFDBSCANFastDetector
    assert OFDBSCANDetector().params.flow == FlowParams()  # Farneback, full resolution
    fast_flow = OFDBSCANFastDetector().params.flow
    fb = fast_flow.farneback
    assert (fast_flow.method, fast_flow.scale, fb.iterations, fb.winsize) == (
        "farneback",
        0.5,
        1,
        8,
    )
    # Everything else of the flow is the faithful one's.
    faithful_fb = FlowParams().farneback
    assert dataclasses.replace(fb, iterations=3, winsize=15) == faithful_fb
    fast, faithful = OFDBSCANFastParams(), OFDBSCANParams()
    assert dataclasses.replace(fast, flow=faithful.flow).cluster == faithful.cluster


def test_every_stage_is_overridable_by_name_and_checked():
    detector = registry.create(
        "of-foe-dbscan",
        flow={"farneback": {"winsize": 21, "gaussian_window": True}},
        foe={"method": "ransac"},
        cluster={"min_width_px": 40},
    )
    assert detector.params.flow.farneback.winsize == 21
    assert detector.params.foe.method == "ransac"
    assert detector.params.cluster.min_width_px == 40.0
    with pytest.raises(ParamError, match=r"FarnebackParams\.poly_n: must be one of 5, 7, got 9$"):
        registry.create("of-foe-dbscan", flow={"farneback": {"poly_n": 9}})
    with pytest.raises(ParamError, match="unknown parameter 'winsize'; valid names"):
        registry.create("of-foe-dbscan", flow={"winsize": 21})


def test_a_patch_moving_against_an_exact_expansion_field_is_the_only_cluster():
    width, height = 320, 240
    flow = expansion_flow((150.0, 110.0), width, height, rate=0.02)
    patch = (232, 64, 280, 88)  # 48 x 24 px, right of the FOE, moving left
    flow[patch[1] : patch[3], patch[0] : patch[2]] = (-3.0, 0.0)
    cmo = np.full((height, width), 40, np.uint8)
    result = analyse_flow(
        flow, cmo, make_grid(width, height, 8), OFDBSCANParams(), np.random.default_rng(0)
    )
    assert np.hypot(*np.subtract(result.foe.point, (150.0, 110.0))) < 0.5
    assert set(result.labels) == {0}  # every candidate in one cluster, no noise
    (detection,) = result.detections
    assert (detection.x0, detection.y0, detection.x1, detection.y1) == patch
    assert detection.score == 18.0  # 6 x 3 cells


def test_the_foe_is_estimated_from_the_averaged_flow_the_candidates_from_this_frame():
    width, height = 320, 240
    grid, cmo = make_grid(width, height, 8), np.full((height, width), 40, np.uint8)
    params = OFDBSCANParams()
    before = expansion_flow((140.0, 100.0), width, height, rate=0.01)
    now = expansion_flow((180.0, 140.0), width, height, rate=0.01)
    average = FlowAverage(weight=0.1)
    average.update(cell_flow(before, grid))
    rng = np.random.default_rng(0)
    result = analyse_flow(now, cmo, grid, params, rng, average)
    # The second frame weighs 1/2: the average is the expansion about the midpoint.
    assert average.count == 2
    np.testing.assert_allclose(result.foe.point, (160.0, 120.0), atol=1e-6)
    np.testing.assert_array_equal(result.vectors, sample_vectors(now, cmo, grid, params.vectors)[0])
    alone = analyse_flow(now, cmo, grid, params, np.random.default_rng(0))
    np.testing.assert_allclose(alone.foe.point, (180.0, 140.0), atol=1e-6)


@pytest.mark.parametrize("cls", DETECTORS)
def test_the_averaged_foe_restarts_with_every_sequence(cls):
    # With the ablation on, a detector reset for a new sequence (or seeing a frame
    # of another size) gives exactly what a fresh one gives.
    params = dataclasses.replace(cls.Params(), foe=FOEParams(smoothing_s=1.0))
    first, second = moving_scene(n_frames=4, seed=1), moving_scene(n_frames=4, zoom=0.03)
    fresh = _run(cls, second, params)
    detector = cls(params)
    detector.reset(first.camera)
    for frame in first.frames():
        detector.process(frame)
    detector.reset(second.camera)
    again = [detector.explain(frame) for frame in second.frames()]
    assert [e.foe for e in again] == [e.foe for e in fresh]
    assert [e.detections for e in again] == [e.detections for e in fresh]
    assert np.hypot(*np.subtract(fresh[-1].foe, (160.0, 120.0))) < 8.0


@pytest.mark.parametrize("cls", DETECTORS)
def test_first_frame_yields_no_detections(cls):
    explanations = _run(cls, moving_scene(n_frames=2))
    first = explanations[0]
    assert first.detections == () and first.flow is None
    assert first.info["foe_reason"] == "first frame: no flow yet"
    assert first.images["cmo"].shape == (240, 320)
    assert first.vectors.shape == (0, 4) and first.labels.shape == (0,)


@pytest.mark.parametrize("cls", DETECTORS)
def test_a_textured_patch_moving_against_the_expansion_is_detected_alone(cls):
    kwargs = {"zoom": 0.02}
    explanations = _run(cls, moving_scene(**kwargs))
    for k, explanation in enumerate(explanations[1:], start=1):
        assert len(explanation.detections) == 1, (k, explanation.detections)
        assert _contains(explanation.detections[0], patch_box(kwargs, k))
        # Stray clusters of the flow's noise, if any, are each narrower than 32 px
        # (the fast variant's 8 px window at half size leaves a few at the image
        # border, 8-16 px wide).
        box = explanation.detections[0]
        for label in np.unique(explanation.labels[explanation.labels >= 0]):
            cluster = explanation.vectors[explanation.labels == label]
            if cluster[:, 0].max() < box.x0 or cluster[:, 0].min() > box.x1:
                assert np.ptp(cluster[:, 0]) < 32, (k, label)
        assert np.hypot(explanation.foe[0] - 160.0, explanation.foe[1] - 120.0) < 8.0


@pytest.mark.parametrize("cls", DETECTORS)
def test_still_camera_degrades_to_every_moving_vector_as_candidate(cls):
    # The patch covers 0.5 % of the image (its flow smears over about 1.5 %): well
    # below the 5 % of moving cells taken as ego-motion.
    kwargs = {"zoom": 0.0, "patch_start": (400.0, 200.0)}
    explanations = _run(cls, moving_scene(640, 480, foe=(320.0, 240.0), **kwargs))
    for k, explanation in enumerate(explanations[1:], start=1):
        assert explanation.foe is None and explanation.foe_direction is None
        assert explanation.info["foe_reason"].startswith("no ego-motion")
        # Without an FOE every vector long enough to be a candidate is one ...
        field = explanation.field_vectors
        long_enough = np.hypot(field[:, 2], field[:, 3]) >= VectorParams().min_candidate_magnitude
        np.testing.assert_array_equal(explanation.vectors, field[long_enough])
        assert len(explanation.vectors) > 0
        # ... and they are the patch's.
        (detection,) = explanation.detections
        assert _contains(detection, patch_box(kwargs, k))


@pytest.mark.parametrize("cls", DETECTORS)
def test_a_translating_camera_puts_the_foe_at_infinity_and_detects_the_patch(cls):
    kwargs = {"zoom": 0.0, "shift": (2.0, 0.5)}
    explanations = _run(cls, moving_scene(**kwargs))
    for k, explanation in enumerate(explanations[1:], start=1):
        direction = explanation.foe_direction
        if direction is None:  # a finite but very distant point, on either side
            direction = explanation.info["foe_sign"] * np.subtract((160, 120), explanation.foe)
            assert np.hypot(*direction) > 1000
            direction = direction / np.hypot(*direction)
        angle = np.degrees(np.arccos(np.dot(direction, np.array([2.0, 0.5]) / np.hypot(2, 0.5))))
        assert angle < 3.0
        (detection,) = explanation.detections
        assert _contains(detection, patch_box(kwargs, k))


@pytest.mark.parametrize("cls", DETECTORS)
def test_a_background_alone_gives_no_detections(cls):
    explanations = _run(cls, moving_scene(patch=None))
    assert all(e.detections == () for e in explanations)


@pytest.mark.parametrize("cls", DETECTORS)
def test_explain_is_process_plus_products(cls):
    seq = SyntheticSequence("explain", SyntheticSequenceParams(n_frames=6), seed=3)
    check_explain(cls, seq)
    explanation = _run(cls, seq)[3]
    assert isinstance(explanation, Explanation)
    assert explanation.flow.shape == (240, 320, 2)
    assert explanation.vectors.shape[1] == 4 and explanation.field_vectors.shape[1] == 4
    assert len(explanation.labels) == len(explanation.vectors)
    assert not explanation.flow.flags.writeable and not explanation.images["cmo"].flags.writeable


def test_a_downscaled_flow_is_explained_at_full_resolution():
    params = dataclasses.replace(OFDBSCANParams(), flow=FlowParams(scale=0.5))
    seq = moving_scene(n_frames=3, zoom=0.0, shift=(2.0, 0.0), patch=None)
    explanation = _run(OFDBSCANDetector, seq, params)[2]
    assert explanation.flow.shape == (240, 320, 2)
    assert np.median(explanation.flow[40:-40, 40:-40, 0]) == pytest.approx(2.0, abs=0.2)


@pytest.mark.parametrize("smoothing_s", [0.0, 1.0])
def test_a_frame_of_another_size_restarts_the_flow(smoothing_s):
    params = OFDBSCANParams(foe=FOEParams(smoothing_s=smoothing_s))
    big = moving_scene(n_frames=3)
    small = moving_scene(
        width=160, height=120, n_frames=2, foe=(80.0, 60.0), patch_start=(100.0, 30.0)
    )
    fresh = OFDBSCANDetector(params)
    fresh.reset(small.camera)
    expected = [fresh.process(frame) for frame in small.frames()]
    detector = OFDBSCANDetector(params)
    detector.reset(big.camera)
    frames = list(big.frames())
    detector.process(frames[0])
    # The new size is a first frame, and the next one is processed at the new size
    # (a first frame draws no random numbers: the generator is where a fresh one is).
    assert expected[0] == [] and len(expected[1]) == 1
    assert [detector.process(frame) for frame in small.frames()] == expected
    assert detector.process(frames[1]) == []  # size changed again


def test_process_before_reset_is_a_clear_error():
    frame = next(moving_scene(n_frames=1).frames())
    with pytest.raises(RuntimeError, match=r"call reset\(camera\) before process\(\)"):
        OFDBSCANDetector().process(frame)


def _parameter_paths(params, prefix=""):
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if dataclasses.is_dataclass(value):
            yield from _parameter_paths(value, f"{prefix}{f.name}.")
        else:
            yield f"{prefix}{f.name}", value


def test_the_readme_documents_every_parameter_with_its_default():
    readme = (Path(detector_module.__file__).parent / "README.md").read_text()
    for path, value in _parameter_paths(OFDBSCANParams()):
        default = f'"{value}"' if isinstance(value, str) else repr(value)
        assert f"| `{path}` | `{default}`" in readme, path
