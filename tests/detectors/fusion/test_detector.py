"""The `fusion` detector on synthetic scenes with known truth."""

import math

import numpy as np
import pytest

from detectors.explain import check_explain
from detectors.fusion import FusionDetector, FusionParams, confirmed_by
from detectors.fusion.tracks import TrackParams
from detectors.registry import registry
from detectors.tbd import CmoHmmParams
from detectors.tbd.calibration import NOISE_THRESHOLDS
from detectors.testing import check_detector, conformance_sequences
from plumbing.params import ParamError, make_params
from tests.detectors.fusion.scenes import disk_sequence, jittered_sequence
from tests.detectors.tbd.scenes import dim_target

FPS = 15.0


def _run(detector, sequence):
    detector.reset(sequence.camera)
    out = []
    for frame in sequence.frames():
        detections = detector.process(frame)
        out.append((detections, list(detector.reports)))
    return out


def _hits(detections, x, y):
    return [d for d in detections if d.x0 <= x <= d.x1 and d.y0 <= y <= d.y1]


def test_registered_and_conforms():
    assert registry.get("fusion") is FusionDetector
    check_detector(FusionDetector)


def test_explain_is_process_plus_products():
    check_explain(FusionDetector, conformance_sequences()[0])


def test_a_faint_moving_dot_is_confirmed_by_the_tbd_source():
    # A 2 px target of 2.5 sigma (noise 4 levels) drifting 0.5 px/frame: below
    # the difference's 12-level threshold on every frame, found by the filter
    # bank (at the featureless-sky threshold: this sky has no clutter).
    sequence, centres = dim_target(n_frames=45, sigma=4.0, contrast=10.0, size=2.0, seed=1)
    tbd = {"decision": {"threshold": NOISE_THRESHOLDS["cmo-hmm"]}, "box": {"kind": "cmo"}}
    params = FusionParams(tbd=make_params(CmoHmmParams, tbd, "test"))
    out = _run(FusionDetector(params), sequence)
    found = [bool(_hits(dets, *centres[k])) for k, (dets, _) in enumerate(out)]
    assert sum(found[20:]) >= 0.8 * len(found[20:])
    sources = {confirmed_by(d.track) for dets, _ in out for d in dets}
    assert sources == {"tbd"}
    updated = {r.updated_by for _, reports in out for r in reports}
    assert updated == {"tbd"}


def test_a_large_moving_blob_is_confirmed_by_the_difference():
    # A 24 px dark disk crossing a flat sky at 3 px/frame: far wider than the
    # CMO element (5 px), so the filter bank does not see it; its difference does.
    sequence = disk_sequence(lambda t: (40.0 + 45.0 * t, 75.0), lambda t: 24.0, n_frames=40)
    out = _run(FusionDetector(), sequence)
    sources = [confirmed_by(d.track) for dets, _ in out for d in dets]
    assert sources and set(sources) == {"diff"}
    assert len({d.track for dets, _ in out for d in dets}) == 1
    # On every frame from the confirmation on (frame lag + diff_hits - 1 = 7).
    for k, (dets, _) in enumerate(out[7:], start=7):
        assert _hits(dets, 40.0 + 3.0 * k, 75.0), f"frame {k}"


def test_a_growing_target_gives_its_growth_rate_and_time_to_contact():
    # A disk on a collision course: diameter 240 / (T - t) px with contact at
    # T = 8 s, seen for 3 s (10 px to 48 px); at the end 5 s to contact, growth
    # rate 0.2/s. Its centre drifts 0.5 px/frame.
    contact = 8.0
    sequence = disk_sequence(
        lambda t: (80.0 + 7.5 * t, 75.0), lambda t: 240.0 / (contact - t), n_frames=46
    )
    out = _run(FusionDetector(), sequence)
    reports = out[-1][1]
    assert len(reports) == 1
    end = (len(out) - 1) / FPS
    assert reports[0].time_to_contact == pytest.approx(contact - end, rel=0.2)
    assert reports[0].looming == pytest.approx(1.0 / (contact - end), rel=0.2)
    assert reports[0].looming_score > 0


def test_a_disk_entering_from_the_border_scores_no_looming():
    # A 30 px disk whose centre moves in from x = -12 px at 6 px/s: its visible
    # part, cut by the left border, widens from 3 px to 30 px, which the filter
    # reads as a growth rate near 0.5/s (a looming score of about 8 without the
    # border rule: the README's border-cut false tracks). Its silhouette touches
    # the border (x0 = 0) on every frame until the end, so with the rule the score
    # counts no looming.
    sequence = disk_sequence(lambda t: (-12.0 + 6.0 * t, 75.0), lambda t: 30.0, n_frames=45)
    scores = {}
    for at_border in (True, False):
        params = FusionParams(tracking=TrackParams(looming_at_border=at_border, looming_gain=20.0))
        reports = [r for _, rs in _run(FusionDetector(params), sequence) for r in rs]
        assert reports and reports[-1].looming > 0.3
        scores[at_border] = [r.looming_score for r in reports]
    assert max(scores[True]) > 5.0
    assert max(scores[False]) == 0.0


def test_a_static_blob_scores_no_looming():
    sequence = disk_sequence(lambda t: (40.0 + 45.0 * t, 75.0), lambda t: 16.0, n_frames=40)
    out = _run(FusionDetector(), sequence)
    reports = [r for _, rs in out for r in rs]
    assert reports
    assert all(r.looming_score == 0.0 for r in reports)
    assert all(math.isinf(r.time_to_contact) or r.time_to_contact > 30 for r in reports[-10:])


def test_growth_raises_the_score():
    moving = disk_sequence(lambda t: (40.0 + 30.0 * t, 75.0), lambda t: 12.0, n_frames=46)
    growing = disk_sequence(
        lambda t: (40.0 + 30.0 * t, 75.0), lambda t: 96.0 / (8.0 - t), n_frames=46
    )
    last = [_run(FusionDetector(), s)[-1][0] for s in (moving, growing)]
    assert last[1][0].score > last[0][0].score + 1.0


def test_one_source_only_and_bad_params():
    sequence = disk_sequence(lambda t: (40.0 + 45.0 * t, 75.0), lambda t: 24.0, n_frames=20)
    out = _run(FusionDetector(FusionParams(use_difference=False)), sequence)
    assert all(confirmed_by(d.track) == "tbd" for dets, _ in out for d in dets)
    with pytest.raises(ValueError, match="use_tbd"):
        FusionParams(use_tbd=False, use_difference=False)
    with pytest.raises(ValueError, match="max_detections"):
        FusionParams(max_detections=0)
    with pytest.raises(ParamError, match="lag"):
        make_params(FusionParams, {"difference": {"lag": 0}}, "detector 'fusion'")
    params = make_params(
        FusionParams, {"tbd": {"decision": {"threshold": 25.0}}}, "detector 'fusion'"
    )
    assert params.tbd.decision.threshold == 25.0


def test_frame_of_another_size_is_refused():
    sequence = disk_sequence(lambda t: (40.0, 75.0), lambda t: 10.0, n_frames=2)
    other = disk_sequence(lambda t: (40.0, 75.0), lambda t: 10.0, n_frames=2, width=100)
    detector = FusionDetector()
    detector.reset(sequence.camera)
    with pytest.raises(ValueError, match="frame 0 is 100x150"):
        detector.process(next(iter(other.frames())))
    with pytest.raises(RuntimeError, match="reset"):
        FusionDetector().process(next(iter(sequence.frames())))


def test_deterministic_on_noise():
    sequence = disk_sequence(lambda t: (40.0 + 45.0 * t, 75.0), lambda t: 24.0, n_frames=15)
    a = [d for dets, _ in _run(FusionDetector(), sequence) for d in dets]
    b = [d for dets, _ in _run(FusionDetector(), sequence) for d in dets]
    assert a == b and np.all([d.score > 0 for d in a])


def test_the_horizon_prior_adds_its_gain_on_the_line_and_nothing_outside_the_band():
    # Level flight: the attitude's horizon is the image's middle row (the
    # camera looks along the nose), y = 75 at 200 x 150. Reports centred on it,
    # 10 px below and 30 px below get gain x (1, 0.5, 0) with a 20 px band.
    from datasets.model import Camera, Frame, Ownship
    from detectors.fusion.detector import HorizonPriorParams
    from detectors.fusion.tracks import Report

    camera = Camera.from_fov(200, 150, 50.0, FPS)
    level = Ownship(0.0, (0.0, 0.0, 300.0), (50.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    frame = Frame(0, 0.0, np.zeros((150, 200, 3), np.uint8), level)
    gain = HorizonPriorParams(horizon_gain=4.0, horizon_band_px=20.0)
    detector = FusionDetector(FusionParams(horizon=gain))
    detector.reset(camera)
    reports = [
        Report((90.0, 70.0 + dy, 100.0, 80.0 + dy), 1.0, 1, "tbd", 0.0, 0.0, math.inf, "tbd")
        for dy in (0.0, 10.0, 30.0)
    ]
    prior = detector._horizon_prior(np.zeros((150, 200), np.uint8), frame, reports)
    assert prior == pytest.approx([4.0, 2.0, 0.0], abs=1e-6)
    off = FusionDetector()
    off.reset(camera)
    assert off._horizon_prior(np.zeros((150, 200), np.uint8), frame, reports) == [0.0] * 3


def _jitter_hits(sequence, centres, **params):
    """Frames (from frame 10 on) whose report covers the disk, and its track ids."""
    out = _run(FusionDetector(FusionParams(**params)), sequence)
    hits = [_hits(dets, *centres[k]) for k, (dets, _) in enumerate(out)][10:]
    return sum(bool(h) for h in hits), {h[0].track for h in hits if h}


def test_registered_tracks_keep_a_target_on_a_jittered_textured_background():
    # Jitter jumps the image by about 6 px a frame; the features of the texture
    # give the homography, which carries the track: one track on all 30 frames.
    # Without it the target leaves the gate every few frames: a few short tracks.
    sequence, centres = jittered_sequence(textured=True, gyro=False)
    n, ids = _jitter_hits(sequence, centres)
    assert n == 30 and len(ids) == 1
    n, ids = _jitter_hits(sequence, centres, register_tracks=False)
    assert n <= 10 and len(ids) >= 2


def test_the_gyro_registers_a_featureless_sky():
    # A flat sky has no corner, so the features give no homography; the gyro's
    # rotation does. Without the gyro (or without its fallback) the track breaks.
    sequence, centres = jittered_sequence(textured=False, gyro=True)
    n, ids = _jitter_hits(sequence, centres)
    assert n == 30 and len(ids) == 1
    for params in ({"gyro_fallback": False}, {"register_tracks": False}):
        n, _ = _jitter_hits(sequence, centres, **params)
        assert n <= 10, params
    no_gyro, centres = jittered_sequence(textured=False, gyro=False)
    assert _jitter_hits(no_gyro, centres)[0] <= 10
