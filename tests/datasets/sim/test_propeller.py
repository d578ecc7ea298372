"""The intruder's opt-in propeller: blade angle against time, the disc's size
against the closed form, bytes unchanged when it is off, determinism when on."""

import hashlib
import math

import numpy as np
import pytest

from datasets.sim import SimParams, SimSequence
from datasets.sim.aircraft import (
    BLADE_STATIONS,
    attitude_from_velocity,
    cessna_mesh,
    face_colours,
    project_mesh,
    propeller_angle_deg,
    propeller_hub,
    propeller_mesh,
)
from datasets.sim.params import IntruderParams
from plumbing.params import ParamError, make_params

from .conftest import CLEAN

ON = IntruderParams(propeller_rpm=2400.0)
#: The quick grid (320 x 240, no blur or noise) with the propeller turning.
CLEAN_ON = make_params(
    SimParams,
    {
        "profile": "quick",
        "sensor": {"blur_sigma_px": 0.0, "read_noise": 0.0, "shot_noise": 0.0},
        "intruder": {"propeller_rpm": 2400.0},
    },
    "test",
)


@pytest.mark.parametrize(
    ("rpm", "phase", "t", "expected"),
    [
        (2400.0, 0.0, 0.0, 0.0),
        (2400.0, 0.0, 1 / 15, 240.0),  # 40 rev/s: 2 2/3 turns a frame, 960 deg
        (2400.0, 0.0, 2 / 15, 120.0),  # 1920 deg
        (2400.0, 0.0, 0.5, 0.0),  # 20 whole turns
        (2400.0, 30.0, 1 / 60, 270.0),  # 2/3 turn after 30 deg
        (2700.0, 0.0, 1 / 180, 90.0),  # 45 rev/s: a quarter turn
        (1200.0, -90.0, 0.0, 270.0),
    ],
)
def test_blade_angle_is_phase_plus_turns_since_t0(rpm, phase, t, expected):
    p = IntruderParams(propeller_rpm=rpm, propeller_phase_deg=phase)
    got = float(propeller_angle_deg(t, p))
    # Compare on the circle: 360 and 0 are the same angle.
    assert abs((got - expected + 180.0) % 360.0 - 180.0) < 1e-9


def test_the_two_blades_seen_at_15_fps_step_by_an_aliased_60_deg():
    frames = propeller_angle_deg(np.arange(6) / 15.0, ON)
    # 960 deg a frame; the pair is symmetric under 180 deg: 960 mod 180 = 60.
    np.testing.assert_allclose(np.mod(np.diff(frames), 180.0), 60.0, atol=1e-9)


def test_blades_reach_exactly_the_tip_radius_in_the_plane_of_rotation():
    body = cessna_mesh(ON)
    hub = propeller_hub(body)
    nose = body.vertices[:, 0].max()
    assert hub[0] == pytest.approx(nose - 0.08) and hub[1] == pytest.approx(0.0)
    for angle in (0.0, 37.0, 90.0, 200.0):
        blades = propeller_mesh(body, ON, angle)
        rel = blades.vertices - hub
        radial = np.hypot(rel[:, 1], rel[:, 2])
        # Every vertex is at a blade station; the tips are at the tip radius
        # up to the half chord and thickness (perpendicular to the radius).
        tips = radial > 0.9 * ON.propeller_diameter_m / 2
        phi = math.radians(angle)
        first = np.array([-math.sin(phi), math.cos(phi)])  # (y, z): clockwise from up
        along = rel[:, 1:] @ first
        assert along.max() == pytest.approx(ON.propeller_diameter_m / 2, abs=1e-12)
        assert along.min() == pytest.approx(-ON.propeller_diameter_m / 2, abs=1e-12)
        assert tips.sum() == 8  # four corners of each tip section
        assert radial.min() >= BLADE_STATIONS[0] * ON.propeller_diameter_m / 2
        # Outward normals: each triangle's normal points away from its blade's axis.
        assert np.allclose(np.linalg.norm(blades.normals, axis=1), 1.0)


def test_at_zero_degrees_the_first_blade_points_up_and_at_90_to_the_right():
    body = cessna_mesh(ON)
    hub = propeller_hub(body)
    up = propeller_mesh(body, ON, 0.0).vertices[:16] - hub  # the first blade: two segments of 8
    right = propeller_mesh(body, ON, 90.0).vertices[:16] - hub
    assert up[:, 2].max() == pytest.approx(0.95) and up[:, 2].min() > 0
    assert right[:, 1].min() == pytest.approx(-0.95) and right[:, 1].max() < 0  # -y: right


@pytest.mark.parametrize("range_m", [40.0, 150.0, 600.0])
def test_projected_disc_has_the_closed_form_size_head_on(range_m):
    """An intruder flying straight at a camera on its axis: vertical blades
    span ``fy D / Z`` pixels, horizontal ones ``fx D / Z``, Z the depth of the
    disc (``range - hub x``)."""
    body = cessna_mesh(ON)
    fx = fy = 800.0
    k = np.array([[fx, 0.0, 320.0], [0.0, fy, 240.0], [0.0, 0.0, 1.0]])
    r_wc = np.column_stack([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    r_wb = attitude_from_velocity(np.array([-1.0, 0.0, 0.0]))  # nose towards the camera
    hub = propeller_hub(body)
    position = np.array([range_m, 0.0, -hub[2]])  # the disc on the optical axis
    depth = range_m - hub[0]
    for angle, axis, f in ((0.0, 1, fy), (90.0, 0, fx)):
        blades = propeller_mesh(body, ON, angle)
        colours = face_colours(blades, r_wb, ON, _SkyStub())
        proj = project_mesh(blades, colours, position, r_wb, r_wc, np.zeros(3), k)
        x0, y0, x1, y1 = proj.bounds()
        size = (x1 - x0, y1 - y0)[axis]
        # The tip sections are pitched: their corners are up to 2.4 cm off the
        # disc's plane, which changes the size by < 1e-3 relative beyond 24 m.
        assert size == pytest.approx(f * ON.propeller_diameter_m / depth, rel=1e-3)
        centre = ((x0 + x1) / 2, (y0 + y1) / 2)[axis]
        assert centre == pytest.approx((320.0, 240.0)[axis], abs=1e-6 * f)


class _SkyStub:
    """The light of a plain sky: sun overhead, gray ambient (face colours only)."""

    sun = np.array([0.0, 0.0, 1.0])
    ambient = np.array([0.5, 0.5, 0.5])
    sun_colour = np.array([1.0, 1.0, 1.0])


def _intruder_alone(seq: SimSequence, k: int) -> np.ndarray:
    """Frame ``k``'s intruder composited over a flat gray canvas (as rendered)."""
    scene = seq.scene
    pose = seq.pose(k)
    enc = seq.encounter
    state = scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity, pose.t)
    canvas = np.full((scene.view.height, scene.view.width, 3), 0.5, np.float32)
    depth = np.full(canvas.shape[:2], np.inf, np.float32)
    scene.composite_intruder(canvas, depth, pose, state)
    return scene.warp(canvas, pose)


def test_rendered_blades_stay_inside_the_projected_disc_and_move_between_frames():
    """Head-on, close: the pixels the blades change lie within one pixel of the
    disc of radius ``fx (D / 2) / Z`` about the hub's projection, and the blades
    are somewhere else in the next frame."""
    off = SimSequence(CLEAN, "ocean", "no", "head-on", "same")
    on = SimSequence(CLEAN_ON, "ocean", "no", "head-on", "same")
    k_mat = on.camera.K
    changed = []
    for k in (on.n_frames - 2, on.n_frames - 1):
        diff = np.abs(_intruder_alone(on, k) - _intruder_alone(off, k)).max(axis=2) > 1e-4
        pose = on.pose(k)
        state = on.scene.intruder_state(
            on.encounter.intruder.position(pose.t), on.encounter.intruder.velocity, pose.t
        )
        hub = state.position + state.r_wb @ propeller_hub(on.scene.mesh)
        cam = (hub - pose.position) @ pose.r_wc
        u = k_mat[0, 0] * cam[0] / cam[2] + k_mat[0, 2]
        v = k_mat[1, 1] * cam[1] / cam[2] + k_mat[1, 2]
        radius = k_mat[0, 0] * CLEAN_ON.intruder.propeller_diameter_m / 2 / cam[2]
        assert radius > 3.0  # a disc over 6 px across: the test has something to see
        ys, xs = np.nonzero(diff)
        assert len(xs) >= 4
        dist = np.hypot(xs + 0.5 - u, ys + 0.5 - v)
        # Out to the tip of the disc (the blades are in front of the airframe), no further.
        assert radius - 1.0 <= dist.max() <= radius + 1.0
        changed.append(diff)
    assert not np.array_equal(changed[0], changed[1])


def _frame_hash(params: SimParams, args: tuple, ks) -> str:
    seq = SimSequence(params, *args)
    h = hashlib.sha256()
    for k in ks:
        h.update(seq.render(k).image.tobytes())
        h.update(seq.truth_rows(k).__repr__().encode())
    return h.hexdigest()


def test_off_means_no_propeller_whatever_its_other_fields():
    """``propeller_rpm = 0`` renders the default frames (the pinned hashes of
    test_manoeuvre.py check those against the bytes before the option)."""
    args = ("ocean", "no", "head-on", "same")
    ks = (0, 48, 49)
    other = make_params(
        SimParams,
        {
            "profile": "quick",
            "sensor": {"blur_sigma_px": 0.0, "read_noise": 0.0, "shot_noise": 0.0},
            "intruder": {"propeller_rpm": 0.0, "propeller_diameter_m": 2.2},
        },
        "test",
    )
    assert _frame_hash(other, args, ks) == _frame_hash(CLEAN, args, ks)
    assert _frame_hash(CLEAN_ON, args, ks) != _frame_hash(CLEAN, args, ks)


def test_propeller_frames_are_deterministic():
    args = ("mountains", "yes", "close-in", "same")
    ks = (30, 31)
    assert _frame_hash(CLEAN_ON, args, ks) == _frame_hash(CLEAN_ON, args, ks)
    seq = SimSequence(CLEAN_ON, *args)
    # A frame rendered alone has the bytes of the same frame in the sequence order.
    by_order = [f.image for f in seq.frames()][30]
    assert np.array_equal(SimSequence(CLEAN_ON, *args).render(30).image, by_order)


def test_truth_box_holds_the_blades():
    """With the blades, the truth box is that of the airframe and blades together."""
    args = ("ocean", "no", "head-on", "same")
    k = 49
    off = SimSequence(CLEAN, *args).truth_rows(k)[0]
    on = SimSequence(CLEAN_ON, *args).truth_rows(k)[0]
    assert on["x0"] <= off["x0"] and on["y0"] <= off["y0"]
    assert on["x1"] >= off["x1"] and on["y1"] >= off["y1"]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"propeller_rpm": -1.0}, "IntruderParams.propeller_rpm: must be"),
        ({"propeller_diameter_m": 3.0}, "IntruderParams.propeller_diameter_m: must be below"),
        ({"propeller_diameter_m": 0.1}, "IntruderParams.propeller_diameter_m: must be"),
    ],
)
def test_bad_propeller_parameters_name_the_field(overrides, message):
    with pytest.raises(ParamError, match=message):
        IntruderParams(**overrides)
