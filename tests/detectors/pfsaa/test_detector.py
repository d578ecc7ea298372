import cv2
import numpy as np
import pytest

from datasets.memory import InMemorySequence
from datasets.model import Camera, Frame, Ownship
from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.horizon import HorizonParams
from detectors.pfsaa.candidates import CandidateParams
from detectors.pfsaa.detector import PfSaaDetector, PfSaaParams
from detectors.registry import create
from detectors.testing import check_detector, run_detector
from plumbing.params import ParamError
from plumbing.pixels import homography_from_opencv
from tests.detectors.pfsaa.scenes import Scene, sequence, target_box

#: Frames before the first report: candidates start at frame 1 (a difference needs
#: two frames), are born there and extracted from frame 2; k = 3 extractions.
FIRST_REPORT = 4


def iou(a, b):
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def boxes_of(detections):
    return [(d.x0, d.y0, d.x1, d.y1) for d in detections]


def assert_tracked(per_frame, truth_boxes, min_iou):
    """From FIRST_REPORT on: exactly one detection per frame, one constant track id,
    overlapping the truth by at least ``min_iou``; nothing before."""
    assert all(d == [] for d in per_frame[:FIRST_REPORT])
    ids = set()
    for k in range(FIRST_REPORT, len(per_frame)):
        (det,) = per_frame[k]
        ids.add(det.track)
        assert iou(boxes_of([det])[0], truth_boxes[k]) >= min_iou, (k, det, truth_boxes[k])
        assert 0 < det.score <= 1
    assert len(ids) == 1 and None not in ids


def synthetic(zoom, motion="left-to-right", n=20, seed=3):
    params = SyntheticSequenceParams(n_frames=n, zoom_per_frame=zoom, motion=motion)
    return SyntheticSequence("s", params, seed=seed)


@pytest.mark.parametrize("motion", ["left-to-right", "diagonal", "top-to-bottom"])
def test_blob_on_a_static_background_keeps_one_track_id(motion):
    seq = synthetic(zoom=0.0, motion=motion)
    truth = seq.truth().sort_values("frame")[["x0", "y0", "x1", "y1"]].to_numpy()
    per_frame = run_detector(PfSaaDetector(seed=0), seq)
    assert_tracked(per_frame, [tuple(b) for b in truth], min_iou=0.75)


def test_blob_on_an_expanding_registered_background_keeps_one_track_id():
    seq = synthetic(zoom=0.01, motion="diagonal")
    truth = seq.truth().sort_values("frame")[["x0", "y0", "x1", "y1"]].to_numpy()
    per_frame = run_detector(PfSaaDetector(seed=0), seq)
    assert_tracked(per_frame, [tuple(b) for b in truth], min_iou=0.75)


@pytest.mark.parametrize(
    "scene",
    [
        Scene(),  # small target in the sky, camera panning right
        Scene(pan=(-4.0, 2.0), target_velocity=(-1.0, 0.5)),  # panning and tilting
        Scene(target_start=(60.0, 160.0), target_velocity=(5.0, -0.5)),  # against the ground
        Scene(target_size=(3.0, 2.0), target_level=90.0, target_velocity=(1.0, 0.3)),  # tiny
    ],
)
def test_target_over_a_panning_sky_and_ground_keeps_one_track_id(scene):
    truth = [target_box(scene, k) for k in range(scene.n_frames)]
    detector = PfSaaDetector(seed=0)
    per_frame = run_detector(detector, sequence(scene))
    assert detector.diagnostics.horizon_source == "image"
    # Blurring widens a box by about a pixel per side (a 10x6-px box becomes at best
    # 12x8, IoU 0.63; a 3x2-px one 5x4, IoU 0.3), so the bar for these small
    # targets is a loose IoU and the centre inside the box.
    assert_tracked(per_frame, truth, min_iou=0.2 if scene.target_size[0] < 5 else 0.4)
    for k in range(FIRST_REPORT, scene.n_frames):
        (det,) = per_frame[k]
        cx, cy = (truth[k][0] + truth[k][2]) / 2, (truth[k][1] + truth[k][3]) / 2
        assert det.x0 <= cx <= det.x1 and det.y0 <= cy <= det.y1


def test_two_moving_objects_keep_two_distinct_track_ids():
    # A textured cloud drifting against the ground is, to a frame-difference
    # detector, a second independently moving object: both are tracked, neither
    # takes the other's weight or id.
    scene = Scene(cloud=True)
    per_frame = run_detector(PfSaaDetector(seed=0), sequence(scene))
    ids_by_object = {"target": set(), "cloud": set()}
    for k in range(FIRST_REPORT, scene.n_frames):
        assert len(per_frame[k]) == 2
        x0, y0, x1, y1 = target_box(scene, k)
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        for det in per_frame[k]:
            hit = det.x0 <= cx <= det.x1 and det.y0 <= cy <= det.y1 and det.width < 20
            ids_by_object["target" if hit else "cloud"].add(det.track)
    assert len(ids_by_object["target"]) == 1 and len(ids_by_object["cloud"]) == 1
    assert ids_by_object["target"] != ids_by_object["cloud"]


def test_cloud_residue_explained_by_its_own_parallax_is_not_reported():
    # Soft cloud puffs in the sky drift by 2 px/frame against the registered
    # ground (they are off its plane): their edges leave residue in the
    # difference, frame after frame at a consistent place. The parallax test
    # explains it by the puffs' local motion; the target, moving against a
    # clear sky, stays the only report.
    scene = Scene(puffs=True, target_start=(40.0, 80.0), target_velocity=(4.0, 0.5))
    seq = sequence(scene)
    without = run_detector(create("pf-saa", parallax={"parallax_test": False}), seq)
    assert max(len(d) for d in without[FIRST_REPORT:]) >= 2  # the residue is tracked
    detector = PfSaaDetector(seed=0)
    per_frame = run_detector(detector, seq)
    truth = [target_box(scene, k) for k in range(scene.n_frames)]
    assert_tracked(per_frame, truth, min_iou=0.4)
    assert len(detector.diagnostics.rejected) >= 1


def test_no_candidates_means_no_detections_once_the_tracks_expire():
    scene = Scene(n_frames=30, target_until=10)
    params = PfSaaParams()
    detector = PfSaaDetector(params, seed=0)
    detector.reset(sequence(scene).camera)
    per_frame, weights = [], []
    for frame in sequence(scene).frames():
        per_frame.append(detector.process(frame))
        weights.append(detector.diagnostics.total_weight if detector.diagnostics else 0.0)
    assert all(len(d) == 1 for d in per_frame[FIRST_REPORT:11])
    # Frame 11 still differs where the target vanished; then the track coasts for
    # report_coast_frames and is no longer reported.
    last = 11 + params.tracks.report_coast_frames
    assert all(d == [] for d in per_frame[last + 1 :])
    # Once expired (max_coast_frames without a candidate) its particles are gone.
    expired = 11 + params.tracks.max_coast_frames + 1
    assert all(w == 0.0 for w in weights[expired:])
    assert detector.diagnostics.n_particles == 0


def test_a_still_scene_gives_nothing():
    seq = synthetic(zoom=0.0)
    rng = np.random.default_rng(0)
    still = cv2.GaussianBlur(rng.normal(128, 50, (240, 320)).astype(np.float32), (0, 0), 3)
    still = cv2.cvtColor(np.clip(still, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    images = [
        np.clip(still + rng.normal(0, 2, still.shape), 0, 255).astype(np.uint8) for _ in range(10)
    ]
    detector = PfSaaDetector()
    assert run_detector(detector, InMemorySequence("still", seq.camera, images)) == [[]] * 10
    assert len(detector.diagnostics.candidates) == 0


def _particle_bytes(detector):
    state = detector._particles
    return b"".join(
        a.tobytes() for a in (state.position, state.velocity, state.weight, state.label)
    )


def test_deterministic_for_a_seed_and_free_of_global_randomness():
    seq = synthetic(zoom=0.01, n=10)
    np.random.seed(5)  # noqa: NPY002 - the global state is what is under test
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    runs = {}
    for seed in (1, 1, 2):
        detector = PfSaaDetector(seed=seed)
        detections = run_detector(detector, seq)
        runs.setdefault(seed, []).append((detections, _particle_bytes(detector)))
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002
    assert runs[1][0] == runs[1][1]
    assert runs[1][0][1] != runs[2][0][1]  # another seed, other particles


def test_conforms():
    check_detector(PfSaaDetector)


def _cloud_deck_scene(n=8):
    """A cloud deck with more contrast than the ground, filling the upper 70 % and
    moving 5 px/frame left, above a textured ground moving 3 px/frame right: most of
    the strongest corners lie in the clouds. The ownship is pitched up so that its
    horizon is the deck's lower edge (row 168)."""
    rng = np.random.default_rng(4)
    h, w, horizon = 240, 320, 168
    camera = Camera.from_fov(w, h, 50.0, 15.0)
    pitch = float(np.arctan((horizon - camera.cy) / camera.fy))

    def texture(mean, spread):
        t = cv2.GaussianBlur(rng.normal(0, 1, (h, w + 100)).astype(np.float32), (0, 0), 2.0)
        return mean + spread * t / t.std()

    clouds, ground = texture(180.0, 60.0), texture(100.0, 40.0)
    images, ownship = [], []
    for k in range(n):
        sky = clouds[:, 50 + 5 * k : 50 + 5 * k + w]
        land = ground[:, 50 - 3 * k : 50 - 3 * k + w]
        img = np.vstack([sky[:horizon], land[horizon:]])
        images.append(cv2.cvtColor(np.clip(img, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR))
        ownship.append(Ownship(k / 15, (0, 0, 300), (50, 0, 0), (0.0, pitch, 0.0)))
    return InMemorySequence("deck", camera, images, ownship=ownship)


def test_registration_relies_on_below_horizon_features():
    seq = _cloud_deck_scene()
    found = {}
    for source in ("attitude", "none"):
        detector = PfSaaDetector(PfSaaParams(horizon=HorizonParams(source=source)))
        run_detector(detector, seq)
        found[source] = detector.diagnostics
    with_mask = found["attitude"]
    assert with_mask.horizon_source == "attitude" and not with_mask.used_fallback
    # The ground moved 3 px right: the homography maps a ground point accordingly.
    mapped = with_mask.homography @ [160.5, 200.5, 1]
    np.testing.assert_allclose(mapped[:2] / mapped[2], [163.5, 200.5], atol=0.2)
    # With corners from everywhere the clouds outvote the ground.
    assert found["none"].horizon_source == "none"
    moved = found["none"].homography @ [160.5, 200.5, 1]
    np.testing.assert_allclose(moved[:2] / moved[2], [155.5, 200.5], atol=0.5)


def test_ego_motion_is_the_known_zoom_in_project_coordinates():
    # The synthetic background zooms by 1 % a frame about the focus of expansion,
    # which warpAffine places at (0.5 W, 0.45 H) in OpenCV coordinates, i.e. half a
    # pixel further in the project's.
    seq = synthetic(zoom=0.01, n=3)
    detector = PfSaaDetector()
    run_detector(detector, seq)
    foe = np.array([0.5 * 320 + 0.5, 0.45 * 240 + 0.5])
    points = np.array([[40.0, 30.0], [280.0, 40.0], [60.0, 210.0], [300.0, 220.0]])
    expected = foe + 1.01 * (points - foe)
    mapped = detector.diagnostics.homography @ np.c_[points, np.ones(4)].T
    np.testing.assert_allclose((mapped[:2] / mapped[2]).T, expected, atol=0.1)


def test_attitude_horizon_when_the_image_has_none():
    camera = synthetic(0.01).camera
    frames = [
        Frame(f.index, f.t, f.image, Ownship(f.t, (0, 0, 300), (50, 0, 0), (0, 0, 0)))
        for f in synthetic(0.01, n=3).frames()
    ]
    detector = PfSaaDetector()
    detector.reset(camera)
    for frame in frames:
        detector.process(frame)
    assert detector.diagnostics.horizon_source == "attitude"
    assert detector.diagnostics.homography is not None  # below-horizon corners suffice


def test_featureless_frames_give_no_candidates_and_no_error():
    camera = Camera.from_fov(64, 48, 50.0, 15.0)
    flat = [np.full((48, 64, 3), 90, np.uint8)] * 4
    detector = PfSaaDetector()
    assert run_detector(detector, InMemorySequence("flat", camera, flat)) == [[]] * 4
    assert detector.diagnostics.homography is None and len(detector.diagnostics.candidates) == 0


def test_cmo_prefilter_still_tracks_a_small_target():
    scene = Scene()
    params = PfSaaParams(candidates=CandidateParams(cmo_length=15))
    per_frame = run_detector(PfSaaDetector(params), sequence(scene))
    truth = [target_box(scene, k) for k in range(scene.n_frames)]
    assert_tracked(per_frame, truth, min_iou=0.3)


def test_bad_use_is_refused_with_a_clear_message():
    detector = PfSaaDetector()
    frame = next(synthetic(0.0, n=1).frames())
    with pytest.raises(RuntimeError, match="before reset"):
        detector.process(frame)
    detector.reset(Camera.from_fov(64, 48, 50.0, 15.0))
    with pytest.raises(ValueError, match="frame 0: image shape"):
        detector.process(frame)


def test_registry_creates_it_with_nested_overrides():
    detector = create("pf-saa", filter={"n_particles": 500}, tracks={"confirm_frames": 2})
    assert isinstance(detector, PfSaaDetector)
    assert detector.params.filter.n_particles == 500
    assert detector.params.tracks.confirm_frames == 2
    with pytest.raises(ParamError, match="valid names"):
        create("pf-saa", filter={"particles": 500})
    with pytest.raises(ParamError, match=r"FilterParams\.detection_probability: .*, got 1\.5$"):
        create("pf-saa", filter={"detection_probability": 1.5})
    with pytest.raises(ParamError, match="'sky' is not one of 'auto', 'image'"):
        create("pf-saa", horizon={"source": "sky"})


def test_opencv_homography_in_project_coordinates():
    angle = np.deg2rad(3.0)
    h_cv = np.array(
        [[np.cos(angle), -np.sin(angle), 4.0], [np.sin(angle), np.cos(angle), -2.0], [1e-4, 0, 1]]
    )
    p_cv = np.array([37.0, 81.0, 1.0])
    mapped_cv = h_cv @ p_cv
    mapped_cv = mapped_cv[:2] / mapped_cv[2]
    mapped = homography_from_opencv(h_cv) @ np.r_[p_cv[:2] + 0.5, 1.0]
    np.testing.assert_allclose(mapped[:2] / mapped[2], mapped_cv + 0.5)


def test_residue_tested_beyond_the_filter_budget_does_not_crowd_out_the_target():
    # Puffs drifting by 3 px/frame leave residue stronger than a faint target.
    # With a filter budget of one candidate, testing only the strongest one lets
    # residue take the slot (or leaves it empty once rejected); testing up to
    # max_tested candidates gives the slot to the target in every frame.
    scene = Scene(
        puffs=True,
        puff_parallax=(3.0, 1.0),
        target_start=(40.0, 80.0),
        target_velocity=(4.0, 0.5),
        target_level=100.0,
    )
    seq = sequence(scene)

    def frames_with_target_candidate(max_tested):
        detector = create(
            "pf-saa",
            candidates={"max_candidates": 1},
            parallax={"max_tested": max_tested},
            extent={"grow_extent": False},
        )
        detector.reset(seq.camera)
        found = []
        for k, frame in enumerate(seq.frames()):
            detector.process(frame)
            diagnostics = detector.diagnostics
            if diagnostics is None or diagnostics.parallax is None:
                continue
            assert len(diagnostics.parallax.parallax) <= max_tested
            assert len(diagnostics.candidates) <= 1
            x0, y0, x1, y1 = target_box(scene, k)
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            b = diagnostics.candidates.boxes
            inside = (b[:, 0] <= cx) & (cx <= b[:, 2]) & (b[:, 1] <= cy) & (cy <= b[:, 3])
            found.append(bool(inside.any()))
        return found

    wide = frames_with_target_candidate(40)
    narrow = frames_with_target_candidate(1)
    assert len(wide) == scene.n_frames - 1 and all(wide)
    assert sum(narrow) <= len(narrow) - 3
