"""`egomotion-diff` end to end: the plugin contract and scenes with known answers."""

import numpy as np
import pytest

from detectors.egodiff import EgoDiffDetector, EgoDiffParams, ParallaxParams, TrackParams
from detectors.egodiff.silhouette import SilhouetteParams
from detectors.registry import create, registry
from detectors.testing import check_detector, run_detector
from plumbing.params import ParamError
from tests.detectors.egodiff.scenes import (
    Scene,
    TwoDepthScene,
    aircraft_sequence,
    sequence,
    target_centre,
    two_depth_sequence,
)

#: The first difference is at frame 1; 3 hits of 4 confirm at frame 3.
FIRST_REPORT = 3


def test_is_registered_and_conforms():
    assert registry.get("egomotion-diff") is EgoDiffDetector
    # `bench detectors` times every class of `load_all`: this puts it in the bench.
    assert registry.load_all()[0]["egomotion-diff"] is EgoDiffDetector
    check_detector(EgoDiffDetector)


def _contains(det, centre):
    return det.x0 <= centre[0] <= det.x1 and det.y0 <= centre[1] <= det.y1


def test_moving_target_on_a_homography_background_is_detected_in_place():
    scene = Scene()
    per_frame = run_detector(EgoDiffDetector(), sequence(scene))
    assert all(d == [] for d in per_frame[:FIRST_REPORT])
    ids = set()
    for k in range(FIRST_REPORT, scene.n_frames):
        (det,) = per_frame[k]  # exactly one: the background leaves nothing confirmed
        assert _contains(det, target_centre(scene, k)), (k, det, target_centre(scene, k))
        assert det.width <= 16 and det.height <= 16  # 5 px target, merged by 2 px a side
        ids.add(det.track)
    assert len(ids) == 1


def test_the_same_background_without_target_gives_no_confirmed_detection():
    per_frame = run_detector(EgoDiffDetector(), sequence(Scene(target=False)))
    assert all(d == [] for d in per_frame)


def test_target_still_in_the_image_on_a_panning_background_is_detected():
    # A collision course: constant bearing, so the target stays put in the image
    # while the camera pans 3 px per frame.
    pan = ((1.0, 0.0, 3.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    scene = Scene(step=pan, target_velocity=(0.0, 0.0), target_start=(160.0, 120.0))
    per_frame = run_detector(EgoDiffDetector(), sequence(scene))
    for k in range(FIRST_REPORT, scene.n_frames):
        (det,) = per_frame[k]
        assert _contains(det, (160.0, 120.0)), (k, det)


def test_target_moving_with_its_background_is_not_detected():
    # The negative control of the above: a "target" painted on the terrain, moving
    # exactly with it, is background; differencing cannot and must not see it.
    pan = ((1.0, 0.0, 3.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    scene = Scene(step=pan, target_velocity=(3.0, 0.0), target_start=(100.0, 120.0))
    assert all(d == [] for d in run_detector(EgoDiffDetector(), sequence(scene)))


def test_a_longer_confirmation_reports_later():
    params = EgoDiffParams(tracks=TrackParams(confirm_hits=5, confirm_window=5))
    per_frame = run_detector(EgoDiffDetector(params), sequence(Scene()))
    assert all(d == [] for d in per_frame[:5]) and len(per_frame[5]) == 1


def test_featureless_frames_give_nothing_and_do_not_fail():
    detector = EgoDiffDetector()
    scene = Scene(target=False)
    seq = sequence(scene)
    detector.reset(seq.camera)
    flat = np.full((scene.height, scene.width, 3), 90, np.uint8)
    from datasets.model import Frame

    assert all(detector.process(Frame(k, k / 15, flat)) == [] for k in range(4))


def test_create_overrides_nested_stages_and_names_bad_fields():
    detector = create("egomotion-diff", candidates={"cmo_size": 7}, max_detections=2)
    assert detector.params.candidates.cmo_size == 7 and detector.params.max_detections == 2
    with pytest.raises(ValueError, match="cmo_size"):
        create("egomotion-diff", candidates={"cmo_size": 8})
    with pytest.raises(ValueError, match="max_detections"):
        EgoDiffParams(max_detections=0)
    with pytest.raises((ParamError, TypeError, ValueError), match="nonexistent"):
        create("egomotion-diff", nonexistent=1)


def test_near_terrain_parallax_is_not_confirmed_and_the_test_is_what_removes_it():
    seq = two_depth_sequence(TwoDepthScene())
    with_test = run_detector(EgoDiffDetector(), seq)
    assert all(d == [] for d in with_test)
    # Without it every rock (residue 2.5 px off the far plane) is a confirmed
    # track (grouping off, to count them one by one).
    off = EgoDiffParams(parallax=ParallaxParams(parallax_test=False), group_px=0.0)
    without = run_detector(EgoDiffDetector(off), seq)
    assert all(len(d) == 5 for d in without[FIRST_REPORT:])
    assert all(d.y0 >= TwoDepthScene().row for f in without for d in f)


def test_a_target_flying_against_near_terrain_is_kept_by_the_parallax_test():
    # The parallax test alone (small candidates are not grown: silhouette_min_px
    # above the 9 px candidate) keeps the target on every frame.
    scene = TwoDepthScene(target=True)
    seq = two_depth_sequence(scene)
    small = EgoDiffParams(silhouette=SilhouetteParams(silhouette_min_px=16.0))
    per_frame = run_detector(EgoDiffDetector(small), seq)
    centres = [
        (
            scene.target_start[0] + scene.target_velocity[0] * k + 0.5,
            scene.target_start[1] + scene.target_velocity[1] * k + 0.5,
        )
        for k in range(scene.n_frames)
    ]
    for k in range(FIRST_REPORT, scene.n_frames):
        (det,) = per_frame[k]
        assert _contains(det, centres[k]), (k, det)
    # With the defaults the silhouette of the dark target runs into the dark
    # rocks around it on some frames, and the merged candidate is dropped as
    # parallax: a known limit of the silhouette step on textured ground
    # (measured: 6 of the 9 frames from the first report still hold it).
    default = run_detector(EgoDiffDetector(), seq)
    held = [
        any(_contains(d, centres[k]) for d in default[k])
        for k in range(FIRST_REPORT, scene.n_frames)
    ]
    assert sum(held) >= 6


def test_without_texture_to_register_a_target_on_clear_sky_is_still_found():
    # Flat sky: no corners, no homography. The unwarped difference finds the
    # target (which moves 3 px per frame); "skip" gives nothing.
    from datasets.memory import InMemorySequence
    from datasets.model import Camera

    images = []
    for k in range(8):
        image = np.full((120, 160, 3), 200, np.uint8)
        image[58:62, 40 + 3 * k : 44 + 3 * k] = 60
        images.append(image)
    seq = InMemorySequence("sky", Camera.from_fov(160, 120, 50.0, 15.0), images)
    per_frame = run_detector(EgoDiffDetector(), seq)
    for k in range(FIRST_REPORT, 8):
        (det,) = per_frame[k]
        assert _contains(det, (42.0 + 3 * k, 60.0)), (k, det)
    skip = EgoDiffDetector(EgoDiffParams(without_registration="skip"))
    assert all(d == [] for d in run_detector(skip, seq))


def _iou(det, box):
    w = min(det.x1, box[2]) - max(det.x0, box[0])
    h = min(det.y1, box[3]) - max(det.y0, box[1])
    if w <= 0 or h <= 0:
        return 0.0
    area = (det.x1 - det.x0) * (det.y1 - det.y0) + (box[2] - box[0]) * (box[3] - box[1])
    return w * h / (area - w * h)


def test_a_near_aircraft_is_one_box_covering_it_not_its_fragments():
    # The CMO keeps the wings and the tail (four fragments, 25-30 px apart),
    # not the 24 px thick fuselage. With the silhouette step every detection is
    # one box covering the aircraft (IoU >= 0.9: the mask's 2 px dilation at the
    # wing tips), on most frames from the first report on (the parallax test
    # drops the silhouette on a few: measured 3 of 11); without it the
    # fragments' boxes never cover it (their parallax rings lie on the aircraft
    # itself, which also drops them as "explained").
    seq, truth = aircraft_sequence()
    per_frame = run_detector(EgoDiffDetector(), seq)
    assert all(len(dets) <= 1 for dets in per_frame)
    assert all(_iou(d, truth[k]) >= 0.9 for k, dets in enumerate(per_frame) for d in dets)
    assert sum(len(dets) for dets in per_frame[FIRST_REPORT:]) >= 7
    fragments = EgoDiffParams(silhouette=SilhouetteParams(grow_to_silhouette=False))
    before = run_detector(EgoDiffDetector(fragments), seq)
    assert all(_iou(d, truth[k]) < 0.5 for k, dets in enumerate(before) for d in dets)
