import numpy as np
import pytest

from detectors.base import Detection
from detectors.pfsaa.candidates import Candidates
from detectors.pfsaa.particles import ParticleSet
from detectors.pfsaa.tracks import (
    TrackManager,
    TrackParams,
    consolidate_labels,
    dominant_labels,
    suppress_contained,
    trim_trailing,
)

SIZE = (320, 240)


def cloud(label, centre, n=10, weight=0.1, velocity=(0.0, 0.0)):
    return ParticleSet(
        np.tile(np.asarray(centre, float), (n, 1)),
        np.tile(np.asarray(velocity, float), (n, 1)),
        np.full(n, weight),
        np.full(n, label, np.int64),
    )


def merge(*sets):
    return ParticleSet(
        *(np.concatenate([getattr(s, f) for s in sets]) for f in ParticleSet.__dataclass_fields__)
    )


def candidates(*boxes):
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    centres = np.column_stack([(boxes[:, 0] + boxes[:, 2]) / 2, (boxes[:, 1] + boxes[:, 3]) / 2])
    return Candidates(centres, boxes, np.ones(len(boxes)))


def test_dominant_label_takes_the_largest_share():
    labels = np.array([3, 3, 5, 5, 5, 8])
    contributions = np.array(
        [[0.2, 0.0], [0.2, 0.0], [0.1, 0.3], [0.1, 0.0], [0.1, 0.0], [0.0, 0.4]]
    )
    # Candidate 0: label 3 takes 0.4 > 0.3 (label 5); candidate 1: label 8 takes 0.4 > 0.3.
    np.testing.assert_array_equal(dominant_labels(labels, contributions, np.array([0, 1])), [3, 8])
    np.testing.assert_array_equal(dominant_labels(labels, contributions, np.array([1])), [8])
    assert len(dominant_labels(labels, contributions, np.array([], int))) == 0


def test_consolidation_relabels_particles_that_mostly_support_an_extracted_candidate():
    set_ = ParticleSet(
        np.zeros((3, 2)), np.zeros((3, 2)), np.array([1.0, 1.0, 1.0]), np.array([1, 2, 3])
    )
    contributions = np.array([[0.9, 0.0], [0.6, 0.0], [0.3, 0.1]])
    out = consolidate_labels(set_, contributions, np.array([0]), np.array([1]))
    # Particle 2 takes only 0.3 of its weight 1.0 from the candidate: it keeps label 3.
    assert out.label.tolist() == [1, 1, 3]
    assert set_.label.tolist() == [1, 2, 3]  # the input is not modified


@pytest.mark.parametrize(
    ("velocity", "expected"),
    [
        ((5.0, 0.0), (15.0, 20.0, 60.0, 30.0)),  # moving right: the left part is history
        ((-5.0, 2.0), (10.0, 22.0, 55.0, 30.0)),
        ((0.0, 0.0), (10.0, 20.0, 60.0, 30.0)),
        ((100.0, -100.0), (35.0, 20.0, 60.0, 25.0)),  # at most half the box
    ],
)
def test_trim_trailing(velocity, expected):
    assert trim_trailing((10.0, 20.0, 60.0, 30.0), np.array(velocity)) == pytest.approx(expected)


def test_track_is_confirmed_after_k_frames_and_keeps_its_id():
    manager = TrackManager(TrackParams(confirm_frames=3, trim_motion=False))
    box = (100.0, 100.0, 110.0, 106.0)
    particles = cloud(4, (105, 103))
    shown = []
    for _ in range(5):
        dets, expired = manager.step(
            particles, candidates(box), np.array([0]), np.array([4]), np.array([0.9]), SIZE
        )
        assert expired == []
        shown.append([(d.track, d.score, (d.x0, d.y0, d.x1, d.y1)) for d in dets])
    assert shown[:2] == [[], []]
    assert shown[2:] == [[(1, 0.9, box)]] * 3
    assert manager.track_id(4) == 1 and manager.labels == [4]


def test_coasting_reports_the_predicted_box_then_the_track_expires():
    params = TrackParams(confirm_frames=1, max_coast_frames=3, report_coast_frames=1)
    manager = TrackManager(params)
    box = (100.0, 100.0, 110.0, 106.0)
    manager.step(
        cloud(4, (105, 103)), candidates(box), np.array([0]), np.array([4]), np.array([0.9]), SIZE
    )
    moved = cloud(4, (120, 110), weight=0.05)  # the particles moved on; mass 0.5
    none = (candidates(), np.zeros(0, int), np.zeros(0, np.int64), np.zeros(0))
    dets, expired = manager.step(moved, *none, SIZE)
    (det,) = dets
    assert det.track == 1 and det.score == pytest.approx(0.5)
    assert (det.x0, det.y0, det.x1, det.y1) == pytest.approx((115.0, 107.0, 125.0, 113.0))
    for _ in range(2):  # coasting beyond report_coast_frames: kept, not reported
        dets, expired = manager.step(moved, *none, SIZE)
        assert dets == [] and expired == []
    dets, expired = manager.step(moved, *none, SIZE)  # misses 4 > max_coast_frames 3
    assert dets == [] and expired == [4] and manager.labels == []


def test_a_track_whose_particles_are_gone_expires_at_once():
    manager = TrackManager(TrackParams(confirm_frames=1))
    manager.step(
        cloud(4, (50, 50)),
        candidates((45, 45, 55, 55)),
        np.array([0]),
        np.array([4]),
        np.array([0.9]),
        SIZE,
    )
    dets, expired = manager.step(
        ParticleSet.empty(),
        candidates(),
        np.zeros(0, int),
        np.zeros(0, np.int64),
        np.zeros(0),
        SIZE,
    )
    assert dets == [] and expired == [4]


def test_ids_are_given_in_label_order_and_split_candidates_merge():
    manager = TrackManager(TrackParams(confirm_frames=1, trim_motion=False))
    particles = merge(cloud(9, (50, 50)), cloud(2, (200, 50)))
    found = candidates((40, 40, 50, 60), (52, 45, 60, 55), (195, 45, 205, 55))
    dets, _ = manager.step(
        particles, found, np.array([0, 1, 2]), np.array([9, 9, 2]), np.array([0.6, 0.8, 0.7]), SIZE
    )
    assert [(d.track, d.score, (d.x0, d.y0, d.x1, d.y1)) for d in dets] == [
        (1, 0.7, (195.0, 45.0, 205.0, 55.0)),  # label 2 first
        (2, 0.8, (40.0, 40.0, 60.0, 60.0)),  # label 9: union of its two candidates
    ]


def test_trimmed_box_uses_the_label_velocity():
    manager = TrackManager(TrackParams(confirm_frames=1))
    dets, _ = manager.step(
        cloud(1, (105, 103), velocity=(4.0, 0.0)),
        candidates((96.0, 100.0, 110.0, 106.0)),
        np.array([0]),
        np.array([1]),
        np.array([0.9]),
        SIZE,
    )
    assert (dets[0].x0, dets[0].x1) == (100.0, 110.0)


def test_track_params_name_the_bad_field():
    with pytest.raises(
        ValueError,
        match=r"TrackParams\.report_coast_frames: must be <= max_coast_frames = 2, got 3$",
    ):
        TrackParams(max_coast_frames=2, report_coast_frames=3)
    with pytest.raises(ValueError, match=r"TrackParams\.confirm_frames: must be .*, got 0$"):
        TrackParams(confirm_frames=0)
    with pytest.raises(
        ValueError, match=r"TrackParams\.max_overlap: must be in \(0, 1\], got 0\.0$"
    ):
        TrackParams(max_overlap=0.0)


def test_a_detection_mostly_inside_a_larger_one_is_dropped():
    big = Detection(0.0, 0.0, 100.0, 20.0, score=0.9, track=1)
    tip = Detection(90.0, 5.0, 96.0, 8.0, score=0.99, track=2)  # wholly inside
    half = Detection(95.0, 0.0, 105.0, 10.0, score=0.5, track=3)  # exactly half inside
    apart = Detection(200.0, 0.0, 210.0, 10.0, score=0.5, track=4)
    kept = suppress_contained([big, tip, half, apart], 0.5)
    assert kept == [big, half, apart]  # the order of the input is kept
    assert suppress_contained([big, tip, half, apart], 0.49) == [big, apart]
    assert suppress_contained([tip], 0.5) == [tip]


def test_track_manager_reports_one_object_for_a_silhouette_and_a_fragment_track():
    manager = TrackManager(TrackParams(confirm_frames=1))
    particles = merge(cloud(1, (50, 10)), cloud(2, (93, 6)))
    frame = candidates((0, 0, 100, 20), (90, 5, 96, 8))
    detections, _ = manager.step(
        particles, frame, np.array([0, 1]), np.array([1, 2]), np.array([0.9, 0.9]), SIZE
    )
    assert [d.track for d in detections] == [1]
    assert (detections[0].x0, detections[0].x1) == (0.0, 100.0)
