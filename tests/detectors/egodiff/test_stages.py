"""The stages of `egomotion-diff` on hand-made inputs with known answers."""

import cv2
import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from detectors.egodiff.background import BackgroundMotion, background_motion
from detectors.egodiff.candidates import (
    CandidateParams,
    Candidates,
    cmo_response,
    dilate_reference,
    find_candidates,
    local_contrast_keep,
    robust_threshold,
)
from detectors.egodiff.parallax import (
    ParallaxParams,
    explained_by_parallax,
    local_residuals,
    probe_residuals,
)
from detectors.egodiff.tracks import Tracker, TrackParams, transfer
from detectors.noise import MAD_TO_SIGMA
from detectors.registration import RegistrationParams
from tests.detectors.egodiff.scenes import texture

IDENTITY = np.eye(3)


def _textured(h=240, w=320, seed=0):
    return np.clip(np.rint(texture(h, w, seed)), 0, 255).astype(np.uint8)


# --- background ---------------------------------------------------------------


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_background_motion_recovers_a_known_homography_at_any_scale(scale):
    big = texture(400, 480, 3)
    h_true = np.array([[1.005, -0.004, 3.0], [0.004, 1.005, -1.5], [0.0, 0.0, 1.0]])
    shift = np.array([[1.0, 0, -80], [0, 1.0, -80], [0, 0, 1.0]])
    previous = cv2.warpPerspective(big, shift, (320, 240), borderMode=cv2.BORDER_REFLECT)
    current = cv2.warpPerspective(big, h_true @ shift, (320, 240), borderMode=cv2.BORDER_REFLECT)
    previous, current = (np.rint(x).astype(np.uint8) for x in (previous, current))
    motion = background_motion(previous, current, RegistrationParams(), scale)
    pts = np.array([[x, y] for x in (60.0, 160.0, 260.0) for y in (50.0, 120.0, 190.0)])
    mapped = cv2.perspectiveTransform(pts[None], motion.homography)[0]
    expected = cv2.perspectiveTransform(pts[None], h_true)[0]
    assert np.abs(mapped - expected).max() < (0.15 if scale == 1.0 else 0.3)
    # On one plane every residual is (close to) zero, and points are full-frame pixels.
    assert np.median(np.linalg.norm(motion.residual, axis=1)) < 0.1
    assert motion.points[:, 0].max() > 240 and motion.points[:, 1].max() > 160


def test_background_motion_rejects_bad_input():
    with pytest.raises(ValueError, match="scale"):
        background_motion(_textured(), _textured(), RegistrationParams(), 0.0)
    with pytest.raises(ValueError, match="one shape"):
        background_motion(_textured(), _textured(100, 100), RegistrationParams())


# --- candidates ---------------------------------------------------------------


def test_robust_threshold_is_k_mad_sigmas_with_a_floor():
    # Values -1, 0, 1 in equal thirds: median 0, MAD 1.
    signed = np.tile(np.array([-1.0, 0.0, 1.0], np.float32), (30, 30))
    params = CandidateParams(threshold_sigma=5.0, min_threshold=1.0, noise_stride=1)
    assert robust_threshold(signed, params) == pytest.approx(5.0 * MAD_TO_SIGMA)
    floor = CandidateParams(threshold_sigma=5.0, min_threshold=20.0, noise_stride=1)
    assert robust_threshold(signed, floor) == 20.0


def test_a_new_small_feature_is_one_candidate_and_its_ghost_none():
    previous = np.full((120, 160), 150, np.uint8)
    current = previous.copy()
    previous[40:44, 30:34] = 20  # where the target was
    current[60:64, 100:104] = 20  # where it is now
    params = CandidateParams()
    found, warped = find_candidates(
        cmo_response(current, params), cmo_response(previous, params), IDENTITY, params
    )
    assert len(found) == 1
    x0, y0, x1, y1 = found.boxes[0]
    assert (x0, y0, x1, y1) == (100 - 2, 60 - 2, 104 + 2, 64 + 2)  # grown by merge_px
    assert found.centres[0] == pytest.approx((102.0, 62.0))
    assert found.strength[0] == pytest.approx(130.0 / params.min_threshold)
    assert warped.shape == (120, 160)


def test_registration_failure_over_the_whole_frame_gives_no_candidates():
    params = CandidateParams()
    a, b = _textured(seed=1), _textured(seed=2)  # unrelated frames: everything "changed"
    found, _ = find_candidates(cmo_response(b, params), cmo_response(a, params), IDENTITY, params)
    assert len(found) == 0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("cmo_size", 4),
        ("threshold_sigma", 0.0),
        ("max_area", 0),
        ("local_contrast", -1.0),
        ("local_px", 1),
        ("local_percentile", 0.0),
    ],
)
def test_candidate_params_name_the_bad_field(field, value):
    with pytest.raises(ValueError, match=rf"^CandidateParams\.{field}: must be .*, got {value!r}$"):
        CandidateParams(**{field: value})


def test_local_contrast_compares_the_peak_with_the_ring_percentile():
    # Left half: D = 3 everywhere (the ring's 99th percentile is 3); right half: 0.
    positive = np.zeros((100, 100), np.float32)
    positive[:, :50] = 3.0
    boxes = np.array([[10.0, 40, 20, 50], [70.0, 40, 80, 50]])
    # Peaks 24 and 13 (strength times the threshold 12); the rings (8 px) stay in
    # their halves.
    found = Candidates(boxes, boxes[:, :2] + 5, np.array([2.0, 13 / 12]), 12.0)
    positive[40:50, 10:20] = 24.0  # the box itself is not in its ring
    keep = {
        k: local_contrast_keep(
            found, positive, CandidateParams(local_contrast=k, local_px=8, local_gap=0.0)
        )
        for k in (0.0, 8.0, 8.5)
    }
    assert keep[0.0].tolist() == [True, True]  # off
    assert keep[8.0].tolist() == [True, True]  # 24 >= 8 * 3; 13 >= 8 * 0
    assert keep[8.5].tolist() == [False, True]  # 24 < 25.5; sky-like ring: always kept


def test_the_ring_leaves_out_the_objects_own_parts_beyond_its_box():
    # A 10 px box whose "wingtips" (as strong as the box) lie 3 px past its right
    # edge: in a ring from the box they set the level; past a 5 px gap they do not.
    positive = np.zeros((100, 100), np.float32)
    positive[40:50, 40:50] = 24.0
    positive[40:50, 50:53] = 24.0
    found = Candidates(np.array([[40.0, 40, 50, 50]]), np.array([[45.0, 45]]), np.ones(1) * 2, 12)
    at_box = CandidateParams(local_contrast=4.0, local_px=8, local_gap=0.0)
    past_gap = CandidateParams(local_contrast=4.0, local_px=8, local_gap=0.5)
    assert local_contrast_keep(found, positive, at_box).tolist() == [False]
    assert local_contrast_keep(found, positive, past_gap).tolist() == [True]


def _ground_pair(flicker, seed=3):
    """Flat sky (rows < 80) over fine, high-contrast texture; the ground shifted by
    (0.6, 0.4) px between the frames with no registration (the identity), or with
    independent blurred noise of ``flicker`` gray levels on it (compression-like);
    a dark 4 px square moving 6 px/frame in the sky and one on the ground."""
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur(rng.normal(128, 60, (160, 240)).astype(np.float32), (0, 0), 1.2)
    tex = cv2.normalize(tex, None, 40, 220, cv2.NORM_MINMAX)
    frames = []
    for k in range(2):
        ground = tex
        if flicker == 0 and k == 1:
            shift = np.float32([[1, 0, 0.6], [0, 1, 0.4]])
            ground = cv2.warpAffine(tex, shift, (240, 160), borderMode=cv2.BORDER_REFLECT)
        elif flicker > 0:
            noise = rng.normal(0, flicker, tex.shape).astype(np.float32)
            ground = tex + cv2.GaussianBlur(noise, (0, 0), 0.7)
        f = np.clip(np.rint(ground), 0, 255).astype(np.uint8)
        f[:80] = 150
        f[30:34, 40 + 6 * k : 44 + 6 * k] = 20
        f[120:124, 150 + 6 * k : 154 + 6 * k] = 20
        frames.append(f)
    return frames


def _kept_boxes(previous, current, params):
    found, warped = find_candidates(
        cmo_response(current, params), cmo_response(previous, params), IDENTITY, params
    )
    positive = cmo_response(current, params).astype(np.float32) - dilate_reference(warped, params)
    return found.boxes[local_contrast_keep(found, positive, params)].astype(int).tolist()


SKY_TARGET = [44, 28, 52, 36]  # the square at x 46-50, y 30-34, grown by merge_px
GROUND_TARGET = [154, 118, 162, 126]


def test_a_sub_pixel_misregistration_leaves_no_residue_and_keeps_both_movers():
    previous, current = _ground_pair(flicker=0)
    for k in (0.0, 4.0, CandidateParams().local_contrast, 8.0):
        # The dilation absorbs the 0.7 px misregistration: D is 0 around the ground
        # target, so the local contrast test keeps it too.
        assert _kept_boxes(previous, current, CandidateParams(local_contrast=k)) == [
            SKY_TARGET,
            GROUND_TARGET,
        ]


def test_local_contrast_drops_flickering_ground_and_keeps_the_target_in_the_sky():
    previous, current = _ground_pair(flicker=14.0)
    without = _kept_boxes(previous, current, CandidateParams(local_contrast=0.0))
    assert SKY_TARGET in without and len(without) > 10  # flicker residue on the ground
    for k in (4.0, CandidateParams().local_contrast):
        assert _kept_boxes(previous, current, CandidateParams(local_contrast=k)) == [SKY_TARGET]


# --- parallax -----------------------------------------------------------------


def _motion(points, residual):
    points, residual = np.asarray(points, float), np.asarray(residual, float)
    return BackgroundMotion(IDENTITY, points, residual, len(points))


def test_local_residuals_use_the_ring_only():
    boxes = np.array([[100.0, 100.0, 110.0, 110.0]])
    cands = Candidates(boxes, np.array([[105.0, 105.0]]), np.ones(1), 10.0)
    ring = [(90, 105), (120, 105), (105, 130), (105, 80)]  # 10-20 px from the box
    inside = [(105, 105), (101, 109)]  # the candidate's own pixels
    far = [(300, 300)]
    motion = _motion(ring + inside + far, [(2, 1)] * 4 + [(-9, -9)] * 2 + [(7, 7)])
    shift, known = local_residuals(cands, motion, ParallaxParams())
    assert known[0] and shift[0] == pytest.approx((2.0, 1.0))
    # Too few features, or disagreeing ones: no estimate.
    sparse = _motion(ring[:2], [(2, 1)] * 2)
    assert not local_residuals(cands, sparse, ParallaxParams())[1][0]
    split = _motion(ring, [(4, 0), (4, 0), (-4, 0), (-4, 0)])
    assert not local_residuals(cands, split, ParallaxParams())[1][0]


def _dot_scene(shift_now):
    """A 4x4 dark dot in the warped previous response frame at (60, 60) and in the
    current one at (60 + shift_now, 60)."""
    params = CandidateParams()
    base = np.full((120, 160), 150, np.uint8)
    previous, current = base.copy(), base.copy()
    previous[58:62, 58:62] = 20
    current[58:62, 58 + shift_now : 62 + shift_now] = 20
    cmo_now, cmo_prev = cmo_response(current, params), cmo_response(previous, params)
    found, warped = find_candidates(cmo_now, cmo_prev, IDENTITY, params)
    return found, cmo_now, warped


def test_residue_that_moves_with_its_background_is_parallax_and_a_mover_is_not():
    found, cmo_now, warped = _dot_scene(3)
    assert len(found) == 1
    ring = [(45, 60), (75, 60), (60, 45), (60, 75)]
    with_ground = _motion(ring, [(3, 0)] * 4)  # the ground around moved 3 px too
    assert explained_by_parallax(found, with_ground, cmo_now, warped, 1, ParallaxParams())[0]
    against = _motion(ring, [(-3, 0)] * 4)  # the ground moved the other way
    assert not explained_by_parallax(found, against, cmo_now, warped, 1, ParallaxParams())[0]
    still = _motion(ring, [(0, 0)] * 4)  # the ground did not move: no test
    assert not explained_by_parallax(found, still, cmo_now, warped, 1, ParallaxParams())[0]
    off = ParallaxParams(parallax_test=False)
    assert not explained_by_parallax(found, with_ground, cmo_now, warped, 1, off)[0]


# --- tracks -------------------------------------------------------------------


def _kf(x, vx, y, vy):
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = np.array([[x], [vx], [y], [vy]], float)
    kf.P = np.eye(4)
    return kf


def test_transfer_moves_the_position_and_maps_the_velocity():
    kf = _kf(10.0, 1.0, 20.0, -2.0)
    transfer(kf, np.array([[1.0, 0, 5.0], [0, 1.0, -3.0], [0, 0, 1.0]]))
    assert kf.x.ravel() == pytest.approx([15.0, 1.0, 17.0, -2.0])
    kf = _kf(10.0, 1.0, 20.0, -2.0)
    transfer(kf, np.diag([2.0, 2.0, 1.0]))  # zoom x2 about the origin
    assert kf.x.ravel() == pytest.approx([20.0, 2.0, 40.0, -4.0])
    assert kf.P[0, 0] == pytest.approx(4.0)


def _cands(*centres):
    c = np.array(centres, float).reshape(-1, 2)
    boxes = np.column_stack([c - 2, c + 2])
    return Candidates(boxes, c, np.ones(len(c)), 10.0)


def test_a_track_is_confirmed_at_its_third_hit_and_keeps_its_id():
    tracker = Tracker(TrackParams())
    outs = [tracker.step(IDENTITY, _cands((50.0 + 3 * k, 40.0))) for k in range(5)]
    assert outs[:2] == [[], []]
    assert outs[2] == [(0, 0)] and outs[3] == [(0, 0)] and outs[4] == [(0, 0)]


def test_one_off_candidates_are_never_confirmed():
    tracker = Tracker(TrackParams())
    # A candidate in a new place every frame (farther apart than the gate).
    outs = [tracker.step(IDENTITY, _cands((20.0 + 40 * k, 30.0))) for k in range(6)]
    assert all(o == [] for o in outs)


def test_a_track_survives_a_gap_then_dies_after_max_misses():
    tracker = Tracker(TrackParams(max_misses=2))
    seen = [tracker.step(IDENTITY, _cands((50.0, 40.0))) for _ in range(3)]
    assert seen[2] == [(0, 0)]
    tracker.step(IDENTITY, _cands())  # one miss
    assert tracker.step(IDENTITY, _cands((50.0, 40.0))) == [(0, 0)]  # back, same id
    for _ in range(3):
        tracker.step(IDENTITY, _cands())
    assert tracker.tracks == []


def test_the_homography_carries_a_still_target_on_a_panning_background():
    # The background pans +3 px per frame; a target still in the image moves -3 px
    # per frame against it: the track's velocity converges to that, and it keeps
    # its id.
    pan = np.array([[1.0, 0, 3.0], [0, 1.0, 0], [0, 0, 1.0]])
    tracker = Tracker(TrackParams())
    outs = [tracker.step(pan, _cands((80.0, 60.0))) for _ in range(12)]
    assert outs[:2] == [[], []] and outs[2:] == [[(0, 0)]] * 10
    (track,) = tracker.tracks
    assert track.kf.x[1, 0] == pytest.approx(-3.0, abs=0.2)
    assert track.kf.x[3, 0] == pytest.approx(0.0, abs=0.05)


def test_probes_measure_the_residual_on_texture_and_keep_nothing_on_sky():
    textured = _textured(seed=4)
    moved = np.roll(textured, 2, axis=1)  # the registered previous frame, 2 px behind
    cands = _cands((160.0, 120.0))
    points, residual = probe_residuals(cands, textured, moved, ParallaxParams())
    assert len(points) == ParallaxParams().probes
    assert np.median(residual, axis=0) == pytest.approx((2.0, 0.0), abs=0.05)
    sky = np.full((240, 320), 180, np.uint8)
    points, _ = probe_residuals(cands, sky, sky, ParallaxParams())
    assert len(points) == 0


def test_group_boxes_joins_near_boxes_transitively():
    from detectors.egodiff.detector import group_boxes

    boxes = np.array(
        [[0, 0, 4, 4], [6, 0, 8, 4], [11, 0, 13, 4], [40, 40, 44, 44], [2, 20, 4, 22]], float
    )
    assert group_boxes(boxes, 3.0).tolist() == [0, 0, 0, 1, 2]
    assert group_boxes(boxes, 0.0).tolist() == [0, 1, 2, 3, 4]


def test_silhouette_of_group_reads_the_whole_silhouette_from_one_fragment():
    # A dark 60 x 40 px body (too thick for the CMO) crossed by a 6 px wide,
    # 80 px long wing on a noisy sky; the fragment is the CMO's piece of the
    # wing above the body: the grown box is the aircraft's (pixel edges).
    from detectors.egodiff.candidates import CandidateParams, cmo_response
    from detectors.egodiff.silhouette import SilhouetteParams, silhouette_of_group

    rng = np.random.default_rng(0)
    gray = np.clip(180 + rng.normal(0, 2, (200, 240)), 0, 255).astype(np.uint8)
    gray[80:120, 100:160] = 90
    gray[60:140, 126:132] = 90
    cmo = cmo_response(gray, CandidateParams())
    fragment = (124.0, 58.0, 134.0, 78.0)
    assert silhouette_of_group(gray, cmo, fragment, SilhouetteParams()) == (
        100.0,
        58.0,
        160.0,
        140.0,
    )
    # A window too small to see past the fragment leaves it as it was.
    tiny = SilhouetteParams(silhouette_max_radius=1)
    assert silhouette_of_group(gray, cmo, fragment, tiny) == fragment
