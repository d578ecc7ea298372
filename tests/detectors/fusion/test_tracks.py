"""Association, confirmation and the source code of track ids, on exact measurements."""

import numpy as np
import pytest

from detectors.fusion import kalman
from detectors.fusion.kalman import KalmanParams
from detectors.fusion.sources import DIFF, TBD, confirmed_by, source_name, track_id
from detectors.fusion.tracks import FusionTracker, Measurement, TrackParams

FPS = 15.0


def _m(x, y, size=6.0, sources=DIFF, evidence=1.0, border_gap=float("inf")):
    return Measurement(x, y, size, (x - 3, y - 3, x + 3, y + 3), sources, evidence, border_gap)


def test_two_crossing_targets_keep_their_identities():
    # A moves right along y = 50 + 0.2 k, B left along y = 54 - 0.2 k: their
    # paths cross at k = 10, where they are 0.0 px apart.
    tracker = FusionTracker(TrackParams(diff_hits=3), KalmanParams(), 1.0 / FPS)
    ids = {"A": set(), "B": set()}
    for k in range(25):
        a = (100.0 + 4.0 * k, 50.0 + 0.2 * k)
        b = (180.0 - 4.0 * k, 54.0 - 0.2 * k)
        reports = tracker.step(k / FPS, [_m(*b), _m(*a)])
        if abs(a[0] - b[0]) < 1.0:
            continue  # at the crossing the boxes say nothing about who is who
        for r in reports:
            cx = (r.box[0] + r.box[2]) / 2
            truth_a = abs(cx - a[0]) < 1e-6
            ids["A" if truth_a else "B"].add(r.track)
    assert len(ids["A"]) == 1 and len(ids["B"]) == 1
    assert ids["A"] != ids["B"]


def test_confirmed_by_the_first_source_to_reach_its_count():
    params = TrackParams(tbd_hits=2, diff_hits=4)
    tracker = FusionTracker(params, KalmanParams(), 1.0 / FPS)
    # Frames 0-2 difference only, frame 3 both: TBD reaches 2 at frame 4, the
    # difference 4 at frame 3, so the difference confirms.
    sources = [DIFF, DIFF, DIFF, TBD | DIFF, TBD]
    confirmations = []
    for k, src in enumerate(sources):
        reports = tracker.step(k / FPS, [_m(50.0, 50.0, sources=src)])
        confirmations.append([confirmed_by(r.track) for r in reports])
    assert confirmations == [[], [], [], ["diff"], ["diff"]]
    # Two TBD reports confirm a TBD-only track.
    tracker = FusionTracker(params, KalmanParams(), 1.0 / FPS)
    out = [tracker.step(k / FPS, [_m(50.0, 50.0, sources=TBD)]) for k in range(2)]
    assert out[0] == [] and confirmed_by(out[1][0].track) == "tbd"


def test_both_sources_on_the_same_frame():
    tracker = FusionTracker(TrackParams(tbd_hits=2, diff_hits=2), KalmanParams(), 1.0 / FPS)
    out = [tracker.step(k / FPS, [_m(50.0, 50.0, sources=TBD | DIFF)]) for k in range(2)]
    assert confirmed_by(out[1][0].track) == "both"


def test_a_track_is_dropped_after_its_misses():
    tracker = FusionTracker(TrackParams(max_misses=2, tbd_hits=1), KalmanParams(), 1.0 / FPS)
    tracker.step(0.0, [_m(50.0, 50.0, sources=TBD)])
    for k in range(1, 4):
        tracker.step(k / FPS, [])
    assert tracker.tracks == []


def test_score_rises_with_growth_and_not_without():
    # Identical evidence; one target grows on a collision course (2 s to
    # contact at the end), the other keeps its size.
    params = TrackParams(tbd_hits=1, looming_gain=20.0)
    growing = FusionTracker(params, KalmanParams(), 1.0 / FPS)
    steady = FusionTracker(params, KalmanParams(), 1.0 / FPS)
    for k in range(60):
        t = k / FPS
        g = growing.step(t, [_m(50.0, 50.0, size=24.0 / (6.0 - t), sources=TBD)])
        s = steady.step(t, [_m(50.0, 50.0, size=6.0, sources=TBD)])
    assert s[0].looming_score == 0.0 and s[0].score == pytest.approx(1.0)
    assert g[0].looming_score > 20.0 * 0.25  # growth rate 0.5/s, sure of half of it
    assert g[0].time_to_contact == pytest.approx(2.0, rel=0.05)


@pytest.mark.parametrize(
    ("gap", "at_border", "scores"),
    [(0.0, False, False), (2.0, False, False), (2.5, False, True), (0.0, True, True)],
)
def test_no_looming_for_a_track_that_touched_the_border(gap, at_border, scores):
    # The growing target of the test above, its silhouette `gap` px from the
    # border in frame 10 only (as a border-cut false track's would be): with the
    # 2 px rule it scores no looming for the rest of its life, unless the rule
    # is off (`looming_at_border`) or the silhouette stayed more than 2 px away.
    params = TrackParams(tbd_hits=1, looming_border_px=2.0, looming_at_border=at_border)
    tracker = FusionTracker(params, KalmanParams(), 1.0 / FPS)
    for k in range(60):
        t = k / FPS
        m = _m(50.0, 50.0, size=24.0 / (6.0 - t), sources=TBD, border_gap=gap if k == 10 else 50.0)
        reports = tracker.step(t, [m])
    assert (reports[0].looming_score > params.looming_gain * 0.25) is scores
    assert reports[0].looming == pytest.approx(0.5, rel=0.1)  # the estimate is kept


def test_track_ids_encode_the_source():
    assert [confirmed_by(track_id(n, s)) for n, s in enumerate(("tbd", "diff", "both"))] == [
        "tbd",
        "diff",
        "both",
    ]
    assert len({track_id(n, s) for n in range(50) for s in ("tbd", "diff", "both")}) == 150
    with pytest.raises(ValueError, match="source must be one of"):
        track_id(0, "flow")
    with pytest.raises(ValueError, match="not a fusion track id"):
        confirmed_by(8)
    assert source_name(TBD | DIFF) == "both"


@pytest.mark.parametrize(
    ("field", "value"),
    [("gate_probability", 1.0), ("tbd_hits", 0), ("evidence_memory", 1.0), ("looming_gain", -1)],
)
def test_bad_track_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        TrackParams(**{field: value})


def test_gate_keeps_a_far_measurement_out():
    tracker = FusionTracker(TrackParams(tbd_hits=1), KalmanParams(), 1.0 / FPS)
    for k in range(10):
        tracker.step(k / FPS, [_m(50.0, 50.0, sources=TBD)])
    tracker.step(10 / FPS, [_m(150.0, 50.0, sources=TBD)])
    centres = sorted(float(tr.kf.x[0]) for tr in tracker.tracks)
    assert len(centres) == 2 and centres[0] == pytest.approx(50.0, abs=0.5)
    assert np.isclose(centres[1], 150.0)


def _jittered_track_ids(register):
    # A target drifting 1 px/frame seen by a camera whose jitter moves the whole
    # image by 6-10 px a frame in a random direction (the median jump at 4 px
    # RMS on the quick profile is 7.5 px); the homography of each frame is that
    # exact translation.
    rng = np.random.default_rng(3)
    tracker = FusionTracker(TrackParams(tbd_hits=2), KalmanParams(), 1.0 / FPS)
    offset = np.zeros(2)
    ids = []
    for k in range(30):
        step = np.zeros(2)
        if k:
            angle = rng.uniform(0, 2 * np.pi)
            step = rng.uniform(6.0, 10.0) * np.array([np.cos(angle), np.sin(angle)])
        offset += step
        h = np.array([[1.0, 0, step[0]], [0, 1.0, step[1]], [0, 0, 1.0]])
        x, y = np.array([100.0 + k, 80.0]) + offset
        reports = tracker.step(k / FPS, [_m(x, y, sources=TBD)], h if register else None)
        ids.append(reports[0].track if reports else None)
    return ids


def test_the_registered_prediction_keeps_one_track_through_camera_jitter():
    ids = _jittered_track_ids(register=True)
    assert ids[0] is None  # confirmed by the second TBD measurement
    assert len(set(ids[1:])) == 1 and ids[1] is not None
    # Without the homography a new track's wide velocity prior takes the second
    # jump, its velocity is then the jitter's, and the next jump leaves the gate:
    # the track breaks every second or third frame (on seed 1 of the jitter
    # study at 4 px: 145 breaks in 400 target frames of eight sequences).
    unregistered = _jittered_track_ids(register=False)
    assert len(set(unregistered) - {None}) >= 10
    assert unregistered.count(None) >= 10


def _peak_looming(sizes, track_params, kalman_params):
    tracker = FusionTracker(track_params, kalman_params, 1.0 / FPS)
    peak = 0.0
    for k, s in enumerate(sizes):
        for r in tracker.step(k / FPS, [_m(50.0, 50.0, size=s, sources=TBD)]):
            peak = max(peak, r.looming_score)
    return peak, tracker


def test_a_one_frame_size_jump_is_looming_without_the_size_gate_and_not_with_it():
    # The silhouette of a steady 4 px object is 16 px for one frame (frame 30),
    # as one that takes in a neighbour is: without the gate the filter is sure
    # of a growth rate of several per second; with it, that size is refused
    # and nothing looms.
    sizes = [16.0 if k == 30 else 4.0 for k in range(45)]
    params = TrackParams(tbd_hits=1)
    before = {"size_update": "inverse", "size_gate_probability": 1.0}
    ungated, _ = _peak_looming(sizes, params, KalmanParams(**before))
    gated, tracker = _peak_looming(
        sizes, params, KalmanParams(**(before | {"size_gate_probability": 0.999}))
    )
    assert ungated > params.looming_gain * 2.0
    assert gated == 0.0
    assert tracker.tracks[0].size_updates == 44


def test_a_lasting_size_change_restarts_the_size_without_looming():
    # 8 px, then 16 px from frame 30 on: refused 3 times, then the size starts
    # again at 16 px, not growing.
    sizes = [8.0 if k < 30 else 16.0 for k in range(60)]
    params = TrackParams(tbd_hits=1, size_restart_after=3)
    peak, tracker = _peak_looming(sizes, params, KalmanParams(size_gate_probability=0.999))
    assert peak == 0.0
    (track,) = tracker.tracks
    assert kalman.size(track.kf) == pytest.approx(16.0, rel=0.02)


def test_the_size_gate_keeps_a_collision_course():
    # The growing target of `test_score_rises_with_growth_and_not_without`
    # (2 s to contact at the end): no size is refused, and it looms as before.
    params = TrackParams(tbd_hits=1)
    sizes = [24.0 / (6.0 - k / FPS) for k in range(60)]
    ungated, _ = _peak_looming(sizes, params, KalmanParams(size_gate_probability=1.0))
    gated, tracker = _peak_looming(sizes, params, KalmanParams(size_gate_probability=0.999))
    assert gated == pytest.approx(ungated, rel=1e-12)
    assert tracker.tracks[0].size_updates == 60


def test_no_looming_before_the_least_number_of_sizes():
    sizes = [24.0 / (6.0 - k / FPS) for k in range(60)]
    tracker = FusionTracker(
        TrackParams(tbd_hits=1, looming_min_size_updates=61), KalmanParams(), 1.0 / FPS
    )
    for k, s in enumerate(sizes):
        reports = tracker.step(k / FPS, [_m(50.0, 50.0, size=s, sources=TBD)])
    assert reports[0].looming_score == 0.0
    assert reports[0].looming == pytest.approx(0.5, rel=0.1)  # the estimate is kept
    reports = tracker.step(60 / FPS, [_m(50.0, 50.0, size=24.0 / (6.0 - 4.0), sources=TBD)])
    assert reports[0].looming_score > tracker.params.looming_gain * 0.25


@pytest.mark.parametrize(
    ("field", "value"), [("looming_min_size_updates", -1), ("size_restart_after", 0)]
)
def test_bad_size_rule_params_name_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        TrackParams(**{field: value})


@pytest.mark.parametrize("update", ["inverse", "size"])
def test_one_outlier_from_the_one_pixel_floor_does_not_run_the_size_off(update):
    # A 1 px silhouette (the floor) measured 6 px on one frame, then 1 px again
    # (seed 1's worst false track, mountains-clear-none-01): the "inverse" update
    # gives 1 px measurements sigma_w = 1, so they cannot stop the growth the
    # outlier set off, and the size runs off to infinity (a looming score
    # above 50); the "size" update measures in px, where 1 px against a
    # prediction of several is a large innovation. No size gate, no least number
    # of sizes: the update alone.
    sizes = [6.0 if k == 30 else 1.0 for k in range(45)]
    params = TrackParams(tbd_hits=1, looming_min_size_updates=0)
    peak, tracker = _peak_looming(
        sizes, params, KalmanParams(size_update=update, size_gate_probability=1.0)
    )
    if update == "inverse":
        assert peak > 50.0 and kalman.size(tracker.tracks[0].kf) == float("inf")
    else:
        assert peak == 0.0 and kalman.size(tracker.tracks[0].kf) < 1.5
