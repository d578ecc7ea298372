"""DAA collision courses under a manoeuvring ownship (opt-in
`DaaGridParams.manoeuvres`): the intruder flies straight to where the
manoeuvring ownship will be, the truth boxes stay exact under an independently
built pose, and the meta's earliest warning follows the renderer's own pose."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from datasets.sim.dataset import SimDataset
from datasets.sim.encounter import (
    daa_visible,
    focal_px,
    make_daa_encounter,
    ownship_track,
    start_bearing_deg,
)
from datasets.sim.geometry import BODY_FROM_CAMERA, body_rotation, project
from datasets.sim.params import FT, NONE_MANOEUVRES, SimParams
from plumbing.params import ParamError, make_params


def daa_params(manoeuvre: str, **table) -> SimParams:
    base = {
        "encounters": "daa",
        "environments": ["ocean"],
        "clouds": ["no"],
        "ownship": dict(NONE_MANOEUVRES[manoeuvre]),
    }
    return make_params(SimParams, {**base, **table}, "test")


def meeting_time(enc) -> float:
    """When the intruder's reference point meets the ownship's plus the
    altitude offset: the zero of the horizontal range near the closest approach."""
    res = minimize_scalar(
        lambda t: float(np.sum(enc.relative(t)[:2] ** 2)),
        bounds=(max(enc.t_cpa - 3.0, 0.0), enc.t_cpa + 3.0),
        method="bounded",
        options={"xatol": 1e-9},
    )
    return float(res.x)


@pytest.mark.parametrize("kind", ["head-on", "crossing", "close-in", "climbing", "converging-45"])
@pytest.mark.parametrize("manoeuvre", ["weave-left+climb", "turn-right", "descent"])
@pytest.mark.parametrize("altitude", ["same", "higher"])
def test_intruder_flies_straight_to_where_the_manoeuvring_ownship_will_be(
    kind, manoeuvre, altitude
):
    p = daa_params(manoeuvre)
    why = daa_visible(kind, p, altitude)
    if why is not None:  # a long turn can swing the meeting behind the wing
        assert manoeuvre == "turn-right" and "behind the wing" in why
        with pytest.raises(ValueError, match="behind the wing"):
            make_daa_encounter(kind, altitude, p)
        return
    enc = make_daa_encounter(kind, altitude, p)
    straight = make_daa_encounter(kind, altitude, SimParams(encounters="daa"))
    # The intruder is the straight kind's: same constant velocity, a straight line.
    assert enc.intruder.straight
    np.testing.assert_allclose(enc.intruder.velocity, straight.intruder.velocity, atol=1e-12)
    # The ownship flies the manoeuvre (from the origin at its height).
    own = ownship_track(p)
    t = np.linspace(0.0, enc.duration_s, 7)
    np.testing.assert_allclose(enc.ownship.position(t), own.position(t), atol=1e-9)
    # They meet (horizontally; vertically the altitude offset apart) at T.
    tm = meeting_time(enc)
    offset = {"same": 0.0, "higher": 65.0 * FT}[altitude]
    rel = enc.relative(tm)
    # (1 mm: the closing speed is up to 111 m/s, so 10 us of the minimiser's time.)
    assert np.linalg.norm(rel[:2]) < 1e-3
    assert rel[2] == pytest.approx(offset, abs=1e-3)
    # Closest approach: no farther than the offset, at most ~0.3 m nearer (the
    # ownship's own vertical motion near T).
    assert offset - 0.3 <= enc.cpa_m <= offset + 1e-6
    if altitude == "same":
        assert enc.cpa_m < 1e-6 and enc.t_cpa == pytest.approx(tm, abs=1e-6)
    assert enc.collision == (altitude == "same")
    # The start rule: 2 px of wingspan at t = 0, or 45 s before the meeting.
    fx, _, _ = focal_px(p)
    r0 = float(np.linalg.norm(enc.relative(0.0)))
    if tm < p.daa.max_lead_s - 1e-3:
        assert r0 == pytest.approx(fx * p.intruder.wingspan_m / p.daa.start_size_px, rel=1e-4)
    else:
        assert tm == pytest.approx(p.daa.max_lead_s, abs=1e-3)
    # The end: first contact (range 11 m), at or before the closest approach.
    rng = float(np.linalg.norm(enc.relative(enc.duration_s)))
    if enc.collision:
        assert enc.duration_s < tm
        assert rng >= p.encounter.collision_distance_m - 0.01
    assert enc.duration_s <= enc.t_cpa + 1e-9


def test_the_camera_aims_at_the_start_bearing_and_stays_on_the_airframe():
    p = daa_params("weave-left", profile="quick", scenarios=["crossing"], altitudes=["same"])
    (seq,) = SimDataset(p).sequences()
    enc = seq.encounter
    r = enc.relative(0.0)
    heading = math.atan2(*enc.ownship.velocity_at(0.0)[1::-1])
    want = math.degrees(math.atan2(r[1], r[0]) - heading)
    assert start_bearing_deg(enc) == pytest.approx(want, abs=1e-9)
    assert float(seq.meta["camera_yaw_deg"]) == pytest.approx(want, abs=0.01)
    assert seq.params.camera.yaw_deg == pytest.approx(want, abs=1e-6)
    # Body-fixed: every frame's camera is the airframe's attitude times the mount.
    for k in (0, seq.n_frames - 1):
        pose = seq.pose(k)
        mount = body_rotation(0.0, 0.0, math.radians(seq.params.camera.yaw_deg))
        r_wc = body_rotation(*enc.ownship.attitude_at(pose.t)) @ mount @ BODY_FROM_CAMERA
        np.testing.assert_allclose(pose.r_wc, r_wc, atol=1e-12)


@pytest.mark.parametrize(
    ("kind", "manoeuvre"),
    [("head-on", "weave-right+descent"), ("converging-45", "climb"), ("crossing", "turn-left")],
)
def test_truth_box_is_exact_in_a_manoeuvring_daa_encounter(kind, manoeuvre):
    """Known answer: the intruder's centre projected with an independently
    built pose (the path's closed-form attitude and the mount, no renderer
    code) lies inside its truth box."""
    p = daa_params(manoeuvre, profile="quick", scenarios=[kind], altitudes=["lower"])
    (seq,) = SimDataset(p).sequences()
    assert seq.meta["manoeuvre"] == manoeuvre
    truth = seq.truth().set_index("frame")
    w, h = seq.camera.width, seq.camera.height
    inside = truth[(truth.x0 > 0) & (truth.y0 > 0) & (truth.x1 < w) & (truth.y1 < h)]
    assert len(inside) > 10
    enc = seq.encounter
    mount = body_rotation(0.0, 0.0, math.radians(float(seq.meta["camera_yaw_deg"])))
    for k in inside.index[np.linspace(0, len(inside) - 1, 6).astype(int)]:
        t = seq.window.start_s + k / seq.camera.fps
        r_wc = body_rotation(*enc.ownship.attitude_at(t)) @ mount @ BODY_FROM_CAMERA
        xy, depth = project(
            enc.intruder.position(t)[None], r_wc, enc.ownship.position(t), seq.camera.K
        )
        row = inside.loc[k]
        assert depth[0] > 0
        assert row.x0 <= xy[0, 0] <= row.x1 and row.y0 <= xy[0, 1] <= row.y1


def test_earliest_warning_follows_the_manoeuvring_camera():
    """A crossing intruder 45 deg right of a camera that is not aimed at it
    comes into view as the ownship turns right towards it: ``visible_from_s``
    is the first 1 ms instant its centre projects inside the image with the
    sequence's own poses (and the wingspan covers 1 px), ``max_warning_s``
    runs from there to the closest approach."""
    p = daa_params(
        "turn-right",
        scenarios=["crossing"],
        altitudes=["same"],
        camera={"width": 320, "height": 240},
        daa={"aim_camera": False},
    )
    (seq,) = SimDataset(p).sequences()
    assert seq.params.camera.yaw_deg == 0.0
    seen = float(seq.meta["visible_from_s"])
    assert seen > 1.0  # not in view at the start: the turn brings it in
    enc, k = seq.encounter, seq.camera.K
    fx = k[0, 0]

    def visible(t: float) -> bool:
        pose = seq.pose_at(t, 0)
        xy, depth = project(enc.intruder.position(t)[None], pose.r_wc, pose.position, k)
        size = fx * p.intruder.wingspan_m / float(np.linalg.norm(enc.relative(t)))
        x, y = xy[0]
        return bool(depth[0] > 0 and 0 <= x < 320 and 0 <= y < 240 and size >= 1.0)

    t0 = seq.window.start_s + seen
    assert visible(t0) and visible(t0 + 0.5)
    assert not visible(t0 - 2e-3) and not visible(t0 - 0.5)
    assert float(seq.meta["max_warning_s"]) == pytest.approx(enc.t_cpa - t0, abs=2e-3)


def test_manoeuvring_copies_are_opt_in_and_named():
    base = dict(
        encounters="daa",
        environments=("ocean",),
        clouds=("no",),
        scenarios=("head-on", "crossing"),
        altitudes=("same",),
    )
    plain = [s.id for s in SimDataset(SimParams(**base)).sequences()]
    assert plain == ["ocean-clear-head-on-same", "ocean-clear-crossing-same"]
    p = make_params(
        SimParams, {**base, "daa": {"manoeuvres": ["weave-left+climb", "descent"]}}, "test"
    )
    seqs = SimDataset(p).sequences()
    assert [s.id for s in seqs] == [
        "ocean-clear-head-on-same",
        "ocean-clear-head-on-same-weave-left_climb",
        "ocean-clear-head-on-same-descent",
        "ocean-clear-crossing-same",
        "ocean-clear-crossing-same-weave-left_climb",
        "ocean-clear-crossing-same-descent",
    ]
    assert [s.meta["manoeuvre"] for s in seqs] == [
        "",
        "weave-left+climb",
        "descent",
        "",
        "weave-left+climb",
        "descent",
    ]
    # Unchanged straight copies: same geometry as without the option.
    assert seqs[0].meta == SimDataset(SimParams(**base)).sequences()[0].meta
    # Over the mountains a constant turn becomes S-turns (it would leave the valley).
    m = make_params(
        SimParams,
        {
            **base,
            "environments": ["mountains"],
            "scenarios": ["head-on"],
            "daa": {"manoeuvres": ["turn-left"]},
        },
        "test",
    )
    assert [s.id for s in SimDataset(m).sequences()] == [
        "mountains-clear-head-on-same",
        "mountains-clear-head-on-same-weave-left_climb",
    ]


@pytest.mark.parametrize("bad", [["level"], ["loop"], "climb"])
def test_bad_manoeuvre_names_are_refused(bad):
    with pytest.raises(ParamError, match="manoeuvres"):
        make_params(SimParams, {"encounters": "daa", "daa": {"manoeuvres": bad}}, "test")


def test_kinds_behind_the_wing_at_the_start_are_left_out():
    """A standard-rate turn for up to 45 s swings the ownship round: a close-in
    intruder it would meet after the turn starts behind the wing."""
    p = daa_params("turn-left", scenarios=["close-in"], altitudes=["same"])
    assert SimDataset(p).sequences() == []
    with pytest.raises(ValueError, match="behind the wing"):
        make_daa_encounter("close-in", "same", p)
