"""`of-foe-ownship`: conformance, the fallback to the paper's detector, the predicted
FOE on the simulator's frames, and the horizon mask."""

import math
from dataclasses import replace

import numpy as np
import pytest

from datasets.model import Camera
from datasets.sim import SimParams, SimSequence
from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.horizon import Horizon
from detectors.ofdbscan import OFDBSCANDetector, OFDBSCANParams
from detectors.ofdbscan.clustering import ClusterParams
from detectors.ofdbscan.foe import FocusOfExpansion
from detectors.ofdbscan.vectors import make_grid
from detectors.ofownship import HorizonMaskParams, OFOwnshipDetector, OFOwnshipParams
from detectors.ofownship.detector import EgoMotion, _camera_for, analyse_ownship_flow
from detectors.ofownship.egomotion import predicted_foe
from detectors.registry import create
from detectors.testing import check_detector, run_detector
from plumbing.params import ParamError, make_params


def test_conforms():
    check_detector(OFOwnshipDetector)


def test_without_navigation_data_it_is_the_papers_detector():
    """Frames without ownship data: the same detections as `of-foe-dbscan`, bit for bit."""
    seq = SyntheticSequence("s", SyntheticSequenceParams(n_frames=10), seed=3)
    assert all(f.ownship is None for f in seq.frames())
    ours = run_detector(OFOwnshipDetector(seed=5), seq)
    paper = run_detector(OFDBSCANDetector(seed=5), seq)
    assert ours == paper
    assert sum(map(len, paper)) > 0  # the comparison is not between two empty lists


def test_on_simulator_frames_the_foe_is_the_exact_one():
    params = make_params(SimParams, {"profile": "quick"}, "test")
    seq = SimSequence(params, "ocean", "no", "crossing", "same", seed=1)
    truth = seq.frame_truth()
    detector = OFOwnshipDetector()
    detector.reset(seq.camera)
    frames = [seq.render(k) for k in range(3)]
    assert detector.explain(frames[0]).info["foe_reason"] == "first frame: no flow yet"
    for frame in frames[1:]:
        found = detector.explain(frame)
        assert found.info["foe_source"] == "ownship"
        assert found.info["derotated"] == 1
        assert found.info["foe_method"] == "ownship"
        row = truth.iloc[frame.index]
        assert math.hypot(found.foe[0] - row.foe_x, found.foe[1] - row.foe_y) < 1e-6


def test_frame_smaller_than_the_camera_scales_the_intrinsics():
    """A frame half the sequence camera's size: the predicted FOE scales with it."""
    params = make_params(SimParams, {"profile": "quick"}, "test")
    seq = SimSequence(params, "ocean", "no", "crossing", "same", seed=1)
    big = seq.camera
    camera = Camera(
        big.width * 2, big.height * 2, big.fx * 2, big.fy * 2, big.cx * 2, big.cy * 2, big.fps
    )
    detector = OFOwnshipDetector()
    detector.reset(camera)
    frame = seq.render(4)
    ego = detector.ego_motion(frame, _camera_for(camera, big.width, big.height))
    np.testing.assert_allclose(ego.foe.point, predicted_foe(big, frame.ownship).point)


def _expanding_field(camera, foe, blobs):
    """Dense flow (h, w, 2) radial from ``foe`` (0.02 px per px of distance), with
    sideways-moving (+4 px/frame in x) square blobs ``(x, y, size)``."""
    ys, xs = np.mgrid[0 : camera.height, 0 : camera.width] + 0.5
    flow = np.stack([(xs - foe[0]) * 0.02, (ys - foe[1]) * 0.02], axis=-1).astype(np.float32)
    for x, y, size in blobs:
        flow[y : y + size, x : x + size] = (4.0, 0.0)
    return flow


def test_horizon_mask_drops_candidates_below_the_margin_only():
    camera = Camera.from_fov(640, 480, 50.0, 15.0)
    params = OFOwnshipParams(
        ofdbscan=replace(OFDBSCANParams(), cluster=ClusterParams(max_detections=5)),
        horizon=HorizonMaskParams(suppress_below=True, margin_px=48.0),
    )
    near, far = (100, 250, 40), (400, 380, 40)  # 10-50 px and 140-180 px below y = 240
    flow = _expanding_field(camera, (320.0, 240.0), [near, far])
    grid = make_grid(640, 480, 8)
    cmo = np.full((480, 640), 10, np.uint8)
    h = np.array([320.0, 240.0, 1.0]) / np.linalg.norm([320.0, 240.0, 1.0])
    foe = FocusOfExpansion(tuple(h), "ownship", 0, 0, math.nan)
    level = Horizon((0.0, -1.0, 240.0), 1.0, "attitude")
    rng = np.random.default_rng(0)
    plain = analyse_ownship_flow(flow, cmo, grid, params, EgoMotion(foe=foe), rng)
    masked = analyse_ownship_flow(flow, cmo, grid, params, EgoMotion(foe=foe, horizon=level), rng)
    centres = [((d.y0 + d.y1) / 2) for d in plain.detections]
    assert len(plain.detections) == 2 and min(centres) < 300 < max(centres)
    assert len(masked.detections) == 1
    kept = masked.detections[0]
    assert kept.y0 < 300 and kept.x1 < 300  # the blob near the horizon survives
    assert masked.kept[:, 1].max() <= 240 + 48


def test_horizon_mask_needs_a_horizon_source():
    with pytest.raises(
        ValueError,
        match=r"HorizonMaskParams\.source: must be one of 'auto', 'image', 'attitude', "
        r"'attitude-first', got 'none'$",
    ):
        HorizonMaskParams(source="none")
    with pytest.raises(ValueError, match=r"HorizonMaskParams\.source: .*, got 'sky'$"):
        HorizonMaskParams(source="sky")
    with pytest.raises(
        ValueError, match=r"HorizonMaskParams\.margin_px: must be in \[0, 10000\), got -1\.0$"
    ):
        HorizonMaskParams(margin_px=-1.0)


def test_registry_creates_it_with_nested_overrides():
    detector = create(
        "of-foe-ownship",
        ofdbscan={"vectors": {"max_deviation_deg": 25.0}},
        ownship={"derotate": False},
        horizon={"suppress_below": True},
    )
    assert detector.params.ofdbscan.vectors.max_deviation_deg == 25.0
    assert detector.params.ownship.derotate is False
    assert detector.params.horizon.suppress_below is True
    with pytest.raises(ParamError, match="valid names"):
        create("of-foe-ownship", ownship={"gyro": True})
