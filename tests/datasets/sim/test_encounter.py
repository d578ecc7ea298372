import math

import numpy as np
import pytest

from datasets.sim import SimDataset, SimParams, SimSequence
from datasets.sim.encounter import closest_approach, frame_count, make_encounter
from datasets.sim.params import FT, KT
from plumbing.params import make_params

from .conftest import QUICK


def test_closest_approach_of_a_known_linear_motion():
    # Relative start 100 m ahead, 10 m to the side, closing at 10 m/s.
    t, d = closest_approach(np.array([100.0, 10.0, 0.0]), np.array([-10.0, 0.0, 0.0]))
    assert t == pytest.approx(10.0) and d == pytest.approx(10.0)


@pytest.mark.parametrize(
    ("scenario", "altitude", "collision", "cpa"),
    [
        ("head-on", "same", True, 0.0),
        ("head-on", "higher", False, 65 * FT),
        ("close-in", "same", True, 0.0),
        ("close-in", "lower", False, 65 * FT),
        ("crossing", "same", False, 250 / math.sqrt(2)),
    ],
)
def test_collision_flags_and_closest_approach(scenario, altitude, collision, cpa):
    enc = make_encounter(scenario, altitude, SimParams())
    assert enc.collision is collision
    assert enc.cpa_m == pytest.approx(cpa, abs=1e-6)


def test_head_on_starts_3_km_out_and_ends_at_closest_approach():
    p = SimParams()
    enc = make_encounter("head-on", "same", p)
    assert np.linalg.norm(enc.relative(0.0)) == pytest.approx(3000.0)
    closing = 2 * 108 * KT
    assert enc.t_cpa == pytest.approx(3000.0 / closing)
    # A collision course ends at first contact, when the range is 11 m.
    assert np.linalg.norm(enc.relative(enc.duration_s)) == pytest.approx(11.0)
    seq = SimSequence(p, "ocean", "no", "head-on", "same")
    assert seq.n_frames == frame_count(enc.duration_s, 15.0) == 404
    miss = make_encounter("head-on", "higher", p)
    assert miss.duration_s == pytest.approx(miss.t_cpa)
    assert SimSequence(p, "ocean", "no", "head-on", "higher").n_frames == 405


@pytest.mark.parametrize(("scenario", "altitude"), [("head-on", "same"), ("close-in", "same")])
def test_collision_course_keeps_a_constant_bearing(scenario, altitude):
    enc = make_encounter(scenario, altitude, SimParams())
    t = np.linspace(0.0, enc.t_cpa * 0.99, 50)
    az, el = enc.bearing(t)
    assert np.ptp(az) < 1e-9 and np.ptp(el) < 1e-9


def test_crossing_collision_course_has_constant_bearing_and_a_fixed_image_position():
    """A 90-degree crossing where both arrive at the crossing point together: the
    intruder stays at bearing -45 deg and, seen by a camera yawed 45 deg right,
    its truth box grows about a fixed image point."""
    p = make_params(
        SimParams,
        {
            "camera": {"yaw_deg": -45.0, "width": 320, "height": 240},
            "encounter": {"crossing_ahead_m": 0.0, "crossing_duration_s": 8.5},
        },
        "test",
    )
    enc = make_encounter("crossing", "same", p)
    assert enc.collision and enc.cpa_m == pytest.approx(0.0, abs=1e-6)
    az, el = enc.bearing(np.linspace(0.0, 8.0, 30))
    np.testing.assert_allclose(az, -math.pi / 4, atol=1e-9)
    np.testing.assert_allclose(el, 0.0, atol=1e-12)
    seq = SimSequence(p, "ocean", "no", "crossing", "same")
    truth = seq.truth()
    assert len(truth) > 20
    cx = (truth.x0 + truth.x1) / 2
    cy = (truth.y0 + truth.y1) / 2
    width = truth.x1 - truth.x0
    # The box centre wanders by less than the growth of the aircraft's own
    # asymmetry (nose/tail seen at 45 deg), while the box grows several-fold.
    assert np.ptp(cx) < 0.15 * width.max() and np.ptp(cy) < 0.15 * (truth.y1 - truth.y0).max()
    assert width.iloc[-1] > 3 * width.iloc[0]


def test_non_collision_crossing_bearing_changes():
    enc = make_encounter("crossing", "same", SimParams())
    az, _ = enc.bearing(np.array([5.0, 10.0]))
    assert abs(az[1] - az[0]) > math.radians(20)


def test_paper_and_quick_grids_frame_counts():
    paper = SimDataset().sequences()
    quick = SimDataset(QUICK).sequences()
    assert len(paper) == len(quick) == 36
    assert sum(s.n_frames for s in paper) == 9448
    assert sum(s.n_frames for s in quick) == 36 * 50
    assert {s.camera.size for s in paper} == {(640, 480)}
    assert {s.camera.size for s in quick} == {(320, 240)}


def test_overtaking_reading_of_close_in_starts_alongside_and_ends_300_m_ahead():
    """``close-in-overtaking``: the faster intruder passes the
    ownship; closure 156 - 108 = 48 kt, the same as ``close-in``'s. Hand-worked:
    300 m at 48 kt = 24.69 m/s takes 12.15 s, 183 frames at 15 fps; the closest
    approach, at t = 0, is hypot(15 m, 65 ft)."""
    p = SimParams()
    enc = make_encounter("close-in-overtaking", "higher", p)
    assert enc.t_cpa == pytest.approx(0.0, abs=1e-12)
    assert enc.cpa_m == pytest.approx(math.hypot(15.0, 65 * FT))
    assert not enc.collision
    assert enc.duration_s == pytest.approx(300.0 / (48 * KT))
    rel = enc.relative(enc.duration_s)
    assert rel == pytest.approx([300.0, -15.0, 65 * FT])
    same = SimSequence(p, "ocean", "no", "close-in-overtaking", "same")
    assert same.n_frames == 183 and not same.encounter.collision
    truth = same.truth()
    # Pulling ahead it shrinks, and moving away its time to closest approach is negative.
    widths = (truth.x1 - truth.x0).to_numpy()
    assert widths[-1] < 0.3 * widths.max()
    assert (truth.ttc_s <= 0).all()


def test_overtaking_speed_must_exceed_the_ownship_speed():
    with pytest.raises(ValueError, match="overtaking_speed_kt"):
        make_params(SimParams, {"intruder": {"overtaking_speed_kt": 100.0}}, "test")


def test_overtaking_reading_is_a_named_grid_scenario_outside_the_default_grid():
    grid = make_params(SimParams, {"scenarios": ["close-in", "close-in-overtaking"]}, "test")
    ids = [s.id for s in SimDataset(grid).sequences()]
    assert "ocean-clear-close-in-overtaking-same" in ids and len(ids) == 24
    assert "close-in-overtaking" not in SimParams().scenarios


@pytest.mark.parametrize(("scenario", "angle"), [("head-on", 10.0), ("close-in", -20.0)])
def test_turned_track_keeps_the_meeting_and_moves_the_bearing_off_the_flight_direction(
    scenario, angle
):
    """A turned intruder track meets the ownship at the same time and place as the
    parallel one, at a constant bearing ``atan2(-v sin a, v_own - v cos a)`` (the
    intruder velocity ``v`` along x, turned by ``a``): off the focus of expansion."""
    p = SimParams()
    turned = make_params(SimParams, {"encounter": {"track_angle_deg": angle}}, "test")
    parallel = make_encounter(scenario, "same", p)
    enc = make_encounter(scenario, "same", turned)
    assert enc.collision and enc.t_cpa == pytest.approx(parallel.t_cpa)
    assert np.linalg.norm(enc.relative(enc.t_cpa)) == pytest.approx(0.0, abs=1e-6)
    v_own = p.ownship.speed_kt * KT
    vx = parallel.intruder.velocity[0]
    a = math.radians(angle)
    expected = math.atan2(-vx * math.sin(a), v_own - vx * math.cos(a))
    az, el = enc.bearing(np.linspace(0.0, enc.t_cpa * 0.99, 40))
    np.testing.assert_allclose(az, expected, atol=1e-9)
    np.testing.assert_allclose(el, 0.0, atol=1e-9)  # same altitude: level sight line
    assert abs(expected) > math.radians(3.0)
    # The truth box (camera along the flight direction) sits fx tan(az) left of
    # the image centre when az > 0.
    small = make_params(
        SimParams,
        {"encounter": {"track_angle_deg": angle}, "camera": {"width": 320, "height": 240}},
        "test",
    )
    seq = SimSequence(small, "ocean", "no", scenario, "same")
    truth = seq.truth()
    cx = ((truth.x0 + truth.x1) / 2).to_numpy()
    fx = seq.camera.K[0, 0]
    centre = seq.camera.K[0, 2]
    np.testing.assert_allclose(np.median(cx), centre - fx * math.tan(expected), atol=2.0)


def test_track_angle_is_bounded():
    with pytest.raises(ValueError, match="track_angle_deg"):
        make_params(SimParams, {"encounter": {"track_angle_deg": 75.0}}, "test")
