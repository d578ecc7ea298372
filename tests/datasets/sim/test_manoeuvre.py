"""Ownship manoeuvres: closed-form paths, the per-frame pose
in the renderer, exact truth under a moving camera, the gyro, and the level
(paper) rendering pinned to its bytes."""

import hashlib
import math

import numpy as np
import pytest

from datasets.sim import SimDataset, SimParams, SimSequence
from datasets.sim.encounter import G, Track
from datasets.sim.geometry import body_rotation, project
from datasets.sim.imu import GyroParams
from datasets.sim.params import KT
from plumbing.params import make_params

V = 108 * KT  # the default ownship speed, m/s
W = math.radians(3.0)  # standard rate

#: Frames of level flights rendered before the per-frame pose existed (commit
#: c976024): the paper grid and its variants must keep these bytes. A mountain
#: row holds two hashes: on the machine of 2026-12-18 (numpy 2.4.6 dispatching
#: to X86_V3, no AVX-512) the terrain frames of unchanged code (91d57df) hash to
#: the second, on the earlier machines to the first; the ocean rows agree. The
#: terrain is numpy only, whose SIMD sin/exp may differ in the last bit between
#: CPUs: the likely cause, not isolated.
PINNED = [
    ({"profile": "quick"}, ("ocean", "no", "head-on", "lower"), (0, 49), "4807865e1360c350"),
    ({"profile": "quick"}, ("ocean", "yes", "crossing", "same"), (10, 30), "3ecb918c2ef90e75"),
    (
        {"profile": "quick"},
        ("mountains", "no", "close-in", "higher"),
        (0, 49),
        ("648f2cdb355ca32f", "82a4ed0c604ee989"),
    ),
    (
        {"profile": "quick"},
        ("mountains", "yes", "head-on", "same"),
        (20,),
        ("46772b21ce4c1e42", "868ad1fb06c0d97b"),
    ),
    (
        {"profile": "quick", "camera_profile": "realistic"},
        ("ocean", "yes", "head-on", "lower"),
        (3,),
        "df9305d4e536e7e0",
    ),
    (
        {
            "profile": "quick",
            "attitude_jitter": {"airframe_deg_rms": 0.3},
            "camera": {"pitch_deg": 2.0},
        },
        ("mountains", "no", "head-on", "lower"),
        (5,),
        ("abd72d55298e0cd5", "a4a51e88952ecdda"),
    ),
    (
        {
            "profile": "quick",
            "encounters": "daa",
            "scenarios": ["crossing"],
            "include_none": True,
            "none_flights": 2,
        },
        ("ocean", "yes", "crossing", "lower"),
        (2,),
        "e265a5f375e46792",
    ),
]


def _accepted(expected: str | tuple[str, ...]) -> tuple[str, ...]:
    """The hashes a pinned row accepts (one, or one per CPU; see PINNED)."""
    return (expected,) if isinstance(expected, str) else expected


@pytest.mark.parametrize(("table", "args", "frames", "expected"), PINNED)
def test_level_flights_render_the_bytes_they_had_before_manoeuvres(table, args, frames, expected):
    seq = SimSequence(make_params(SimParams, table, "test"), *args)
    h = hashlib.sha256()
    for k in frames:
        frame = seq.render(k)
        h.update(frame.image.tobytes())
        h.update(repr(frame.ownship).encode())
    assert h.hexdigest()[:16] in _accepted(expected)


@pytest.mark.parametrize(
    ("args", "k", "expected"),
    [
        (("ocean", "yes", "head-on", "lower"), 200, "b7627d462319582e"),
        (("mountains", "no", "crossing", "same"), 100, ("eee9a8d8d156f36a", "049dea100abf9013")),
    ],
)
def test_paper_grid_frames_keep_their_bytes(args, k, expected):
    image = SimSequence(SimParams(), *args).render(k).image
    assert hashlib.sha256(image.tobytes()).hexdigest()[:16] in _accepted(expected)


# -- closed-form paths ------------------------------------------------------------


def test_constant_turn_is_a_circle_banked_for_a_coordinated_turn():
    track = Track((0.0, 0.0, 300.0), (V, 0.0, 0.0), turn_rate=W)
    t = np.linspace(0.0, 60.0, 7)
    pos = track.position(t)
    radius = V / W  # 1061.1 m
    # Centre to the left (+y) of the start: every point is one radius from it.
    assert np.allclose(np.hypot(pos[:, 0], pos[:, 1] - radius), radius)
    att = track.attitude_at(t)
    assert np.allclose(np.angle(np.exp(1j * (att[:, 2] - W * t))), 0.0)  # heading (wrapped)
    # tan(bank) = V w / g = 55.56 * 0.05236 / 9.80665 = 0.2966: 16.52 deg, left wing down.
    assert np.allclose(np.degrees(att[:, 0]), -16.52, atol=0.01)
    assert np.allclose(att[:, 1], 0.0)
    # Half a circle after 60 s at 3 deg/s: heading 180 deg, 2 r to the left.
    assert np.allclose(pos[-1], [0.0, 2 * radius, 300.0], atol=1e-6)


def test_s_turns_peak_at_the_turn_rate_and_stay_within_their_amplitude():
    period = 20.0
    track = Track((0.0, 0.0, 300.0), (V, 0.0, 0.0), turn_rate=W, weave_period_s=period)
    t = np.arange(0.0, 2 * period, 1e-3)
    pos = track.position(t)
    amp = W * V / (2 * math.pi / period) ** 2  # 29.5 m
    assert np.abs(pos[:, 1]).max() == pytest.approx(amp, rel=1e-6)
    heading = track.attitude_at(t)[:, 2]
    rate = np.gradient(heading, t)
    assert np.abs(rate).max() == pytest.approx(W, rel=1e-4)
    # It leaves heading left of the track (furthest at T/4, turning back right
    # hardest there); the left turn peaks at the right-most offset, 3T/4.
    assert t[np.argmax(pos[:, 1])] == pytest.approx(period / 4, abs=2e-3)
    first = t < period
    assert t[np.argmin(rate[first])] == pytest.approx(period / 4, abs=2e-3)
    assert t[np.argmax(rate[first])] == pytest.approx(3 * period / 4, abs=2e-3)


def test_smooth_climb_gains_its_height_in_half_a_period():
    track = Track((0.0, 0.0, 300.0), (V, 0.0, 0.0), climb_mps=3.0, climb_period_s=120.0)
    # Height gain c T / pi = 114.6 m at T / 2, level again (vz = 0).
    assert track.position(60.0)[2] == pytest.approx(300.0 + 3.0 * 120.0 / math.pi)
    assert track.velocity_at(60.0)[2] == pytest.approx(0.0, abs=1e-12)
    assert track.velocity_at(30.0)[2] == pytest.approx(3.0)
    assert track.attitude_at(30.0)[1] == pytest.approx(math.atan2(3.0, V))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"turn_rate": W},
        {"turn_rate": -W, "weave_period_s": 20.0},
        {"climb_mps": -2.5},
        {"turn_rate": W, "weave_period_s": 30.0, "climb_mps": 3.0, "climb_period_s": 120.0},
    ],
)
def test_velocity_is_the_derivative_of_the_position(kwargs):
    track = Track((10.0, -5.0, 400.0), (V, 0.0, 0.0), **kwargs)
    t = np.linspace(0.5, 100.0, 50)
    h = 1e-4
    numeric = (track.position(t + h) - track.position(t - h)) / (2 * h)
    assert np.allclose(track.velocity_at(t), numeric, atol=1e-5)


# -- the renderer -----------------------------------------------------------------

TURN = {"turn_rate_dps": 3.0}
WEAVE = {"turn_rate_dps": -3.0, "weave_period_s": 20.0, "climb_mps": 3.0, "climb_period_s": 120.0}


def manoeuvring(own: dict, **table) -> SimParams:
    return make_params(
        SimParams,
        {"profile": "quick", "sensor": {"blur_sigma_px": 0.0}, "ownship": own, **table},
        "test",
    )


def intruder_alone(seq: SimSequence, k: int) -> np.ndarray:
    """Frame ``k``'s intruder over a flat gray canvas, seen by the real camera
    exactly as the renderer composites and warps it."""
    scene = seq.scene
    pose = seq.pose(k)
    view = scene.state(pose).view
    intruder = seq.encounter.intruder
    state = scene.intruder_state(intruder.position(pose.t), intruder.velocity)
    canvas = np.full((view.height, view.width, 3), 0.5, np.float32)
    depth = np.full(canvas.shape[:2], np.inf, np.float32)
    scene.composite_intruder(canvas, depth, pose, state)
    return scene.warp(canvas, pose)


@pytest.mark.parametrize(
    ("own", "table"),
    [
        # The paper window at the quick size: the turn keeps the intruder in
        # view for its first seconds.
        (TURN, {"profile": "paper", "camera": {"width": 320, "height": 240}}),
        (WEAVE, {}),
    ],
    ids=["turn", "weave-climb"],
)
def test_truth_box_is_exact_under_a_manoeuvring_camera(own, table):
    """The intruder's known position projected with each frame's pose lies in
    its truth box, and the rendered pixels fill the box within 2 px (the
    rotated view is resampled bilinearly)."""
    seq = SimSequence(manoeuvring(own, **table), "ocean", "no", "close-in", "higher")
    truth = seq.truth().set_index("frame")
    w, h = seq.camera.width, seq.camera.height
    truth = truth[(truth.x0 > 0) & (truth.y0 > 0) & (truth.x1 < w) & (truth.y1 < h)]
    assert len(truth) > 40
    k_mat = seq.camera.K
    for k in truth.index[np.linspace(0, len(truth) - 1, 5).astype(int)]:
        pose = seq.pose(int(k))
        # An independent pose: the path's closed-form attitude, no renderer code.
        roll, pitch, yaw = seq.encounter.ownship.attitude_at(pose.t)
        r_wc = body_rotation(roll, pitch, yaw) @ np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0.0]])
        assert np.allclose(r_wc, pose.r_wc)
        xy, depth = project(
            seq.encounter.intruder.position(pose.t)[None], r_wc, pose.position, k_mat
        )
        row = truth.loc[k]
        assert depth[0] > 0
        assert row.x0 <= xy[0, 0] <= row.x1 and row.y0 <= xy[0, 1] <= row.y1
        ys, xs = np.nonzero(np.abs(intruder_alone(seq, int(k)) - 0.5).max(axis=2) > 2e-3)
        assert abs(xs.min() - row.x0) <= 2 and abs(xs.max() + 1 - row.x1) <= 2
        assert abs(ys.min() - row.y0) <= 2 and abs(ys.max() + 1 - row.y1) <= 2


def sun_centroid(image: np.ndarray, near: np.ndarray) -> np.ndarray:
    """Centroid (corner-origin pixels) of the saturated sun within 12 px of ``near``."""
    ys, xs = np.nonzero(image.min(axis=2) == 255)
    keep = np.hypot(xs + 0.5 - near[0], ys + 0.5 - near[1]) < 12
    assert keep.sum() > 3
    return np.array([xs[keep].mean() + 0.5, ys[keep].mean() + 0.5])


def test_a_turning_camera_moves_the_sky_by_the_heading_change():
    """In a standard-rate turn the sun (at infinity) is where the frame's pose
    puts it, and moves between frames by the heading change alone: about
    fx tan(6 deg) in 2 s."""
    el, az = math.radians(10.0), math.radians(12.0)
    sky = {"sky": {"sun_azimuth_deg": 12.0, "sun_elevation_deg": 10.0}}
    seq = SimSequence(manoeuvring(TURN, include_none=True, world=sky), "ocean", "no", "none", "")
    sun = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    centres = []
    for k in (0, 30):  # 2 s: 6 deg of heading
        pose = seq.pose(k)
        xy, _ = project((pose.position + 1e7 * sun)[None], pose.r_wc, pose.position, seq.camera.K)
        found = sun_centroid(seq.render(k).image, xy[0])
        assert np.allclose(found, xy[0], atol=0.6), (k, found, xy[0])
        centres.append(found)
    moved = np.linalg.norm(centres[1] - centres[0])
    assert moved == pytest.approx(seq.camera.fx * math.tan(math.radians(6.0)), rel=0.03)


def test_a_banked_camera_tilts_the_horizon_by_the_bank():
    """In the standard-rate turn at 108 kt the sea horizon (the brightest
    rows of each column: the sky and the hazed sea both fade into the horizon
    colour there) is tilted by the bank, 16.52 deg, rising to the left (left
    wing down)."""
    seq = SimSequence(manoeuvring(TURN, include_none=True), "ocean", "no", "none", "")
    gray = seq.render(10).image.astype(float).mean(axis=2)
    cols = np.arange(20, seq.camera.width - 20, 4)
    rows = []
    for c in cols:
        column = gray[:, c]
        top = np.flatnonzero(column >= column.max() - 1.0)
        rows.append(top.mean())
    slope = np.polyfit(cols, rows, 1)[0]
    assert math.degrees(math.atan(slope)) == pytest.approx(16.52, abs=0.5)


def test_gyro_reads_the_coordinated_turn_rates():
    """Noise-free gyro in a constant turn: body rates w (0, sin(bank), cos(bank))."""
    p = manoeuvring(TURN, include_none=True, gyro=GyroParams(0.0, 0.0))
    seq = SimSequence(p, "ocean", "no", "none", "")
    bank = -math.atan(V * W / G)
    expected = W * np.array([0.0, math.sin(bank), math.cos(bank)])
    assert np.allclose(seq.gyro, expected, atol=1e-9)
    att = seq.frame_truth()[["roll", "pitch", "yaw"]].to_numpy()
    assert np.allclose(att[:, 0], bank)
    assert np.allclose(np.diff(att[:, 2]), W / seq.camera.fps)


def test_climbing_camera_sees_the_sea_from_its_own_height():
    """The sea's per-pixel distance follows each frame's camera height: the
    bottom-centre canvas ray, depressed by beta, meets the sea at h / sin(beta)
    (the earth's curvature adds under 0.1 % this close)."""
    p = manoeuvring({"climb_mps": 5.0}, include_none=True, encounter={"none_duration_s": 20.0})
    seq = SimSequence(p, "ocean", "no", "none", "")
    k = seq.n_frames - 1
    pose = seq.pose(k)
    height = 1000 * 0.3048 + 5.0 * seq.sim_time(k)
    assert pose.position[2] == pytest.approx(height)
    vs = seq.scene.state(pose)
    view, g = vs.view, vs.sea.geometry
    col = view.width // 2
    beta = math.atan(view.row_tan[-1] / math.hypot(1.0, view.column_tan[col]))
    assert g.distance[-1, col] == pytest.approx(height / math.sin(beta), rel=1e-3)
    first = seq.scene.state(seq.pose(0)).sea.geometry
    assert first.distance[-1, col] == pytest.approx(
        seq.pose(0).position[2] / math.sin(beta), rel=1e-3
    )


# -- the DAA grid's intruder-free flights -------------------------------------------


def test_intruder_free_flights_fly_a_deterministic_mix_of_manoeuvres():
    p = SimParams(
        encounters="daa",
        environments=("ocean", "mountains"),
        clouds=("no",),
        scenarios=("head-on",),
        altitudes=("same",),
        include_none=True,
        none_flights=6,
    )
    nones = [s for s in SimDataset(p).sequences() if s.scenario == "none"]
    kinds = {s.id: s.meta["manoeuvre"] for s in nones}
    assert [kinds[f"ocean-clear-none-{i:02d}"] for i in range(6)] == [
        "level",
        "weave-left",
        "climb",
        "weave-right+descent",
        "turn-left",
        "descent",
    ]
    # A constant turn would leave the valley: S-turns and a climb instead.
    assert kinds["mountains-clear-none-04"] == "weave-left+climb"
    again = [s.meta["manoeuvre"] for s in SimDataset(p).sequences() if s.scenario == "none"]
    assert again == [s.meta["manoeuvre"] for s in nones]


@pytest.mark.parametrize(
    ("table", "match"),
    [
        (
            {"ownship": {"turn_rate_dps": 6.0, "speed_kt": 200.0}},
            r"OwnshipParams\.turn_rate_dps: must be a gentle turn, banking at most 30 deg "
            r"\(at speed_kt 200 it banks 47\.7 deg.*got 6\.0$",
        ),
        (
            {"ownship": {"weave_period_s": 5.0}},
            r"OwnshipParams\.weave_period_s: must be 0 \(constant rate\) or in \[10, 600\] s, "
            r"got 5\.0$",
        ),
        ({"ownship": {"climb_mps": 12.0}}, r"OwnshipParams\.climb_mps: must be in \[-10, 10\]"),
        (
            {"none_manoeuvres": ["loop"]},
            r"SimParams\.none_manoeuvres: must be .*one of 'level', 'weave-left'.*got \('loop',\)",
        ),
        ({"none_manoeuvres": []}, r"SimParams\.none_manoeuvres: must be non-empty, got \(\)"),
    ],
)
def test_bad_manoeuvre_parameters(table, match):
    with pytest.raises(ValueError, match=match):
        make_params(SimParams, table, "test")


def test_a_manoeuvre_that_leaves_the_modelled_world_is_refused():
    long = {"encounter": {"none_duration_s": 120.0}, "include_none": True}
    with pytest.raises(ValueError, match="valley"):
        SimSequence(
            make_params(SimParams, {"ownship": TURN, **long}, "test"), "mountains", "no", "none", ""
        )
    climb = {"climb_mps": 5.0}
    with pytest.raises(ValueError, match="cloud layer"):
        SimSequence(
            make_params(SimParams, {"ownship": climb, **long}, "test"), "ocean", "no", "none", ""
        )
    # DAA collision courses fly the manoeuvre too (`DaaGridParams.manoeuvres`), under
    # the same limits.
    # (a 10 m/s climb over the 34 s from 2 px to first contact: 641 m, above 610 m).
    daa = {"encounters": "daa", "scenarios": ["head-on"], "ownship": {"climb_mps": 10.0}}
    with pytest.raises(ValueError, match="cloud layer"):
        SimSequence(make_params(SimParams, daa, "test"), "ocean", "no", "head-on", "same")


# -- rolling shutter ----------------------------------------------------------------


def edge_columns(image: np.ndarray, level: float = 0.5) -> np.ndarray:
    """Per row, the sub-pixel column (corner origin) where a dark-to-bright
    vertical edge crosses ``level``."""
    out = []
    for row in image:
        i = int(np.argmax(row >= level))
        a, b = row[i - 1], row[i]
        out.append(i - 0.5 + (level - a) / (b - a) + 0.5)
    return np.array(out)


def test_rolling_shutter_slants_a_vertical_edge_by_readout_rate_fx():
    """A far vertical edge (at infinity: no parallax) seen in a standard-rate
    turn: each row is read at its own time, so the edge leans by readout x
    yaw rate x fx pixels over the frame height (times cos(bank): the turn is
    about the vertical, the camera is banked)."""
    from datasets.sim.blur import motion_blur
    from datasets.sim.camera import CameraProfile

    seq = SimSequence(manoeuvring(TURN, include_none=True), "ocean", "no", "none", "")
    cam = seq.camera
    profile = CameraProfile("rs-test", readout_s=0.025)
    pose = seq.pose(10)
    far = np.zeros((cam.height, cam.width), np.float32)
    (flow,) = seq.exposure_flows(10, pose, far, profile)
    # A 12 px linear ramp: bilinear resampling moves it exactly.
    ramp = np.clip((np.arange(cam.width) + 0.5 - cam.width / 2) / 12.0 + 0.5, 0.0, 1.0)
    edge = np.repeat(np.tile(ramp.astype(np.float32), (cam.height, 1))[..., None], 3, axis=2)
    slanted = motion_blur(edge, [flow])[..., 0]
    bank = math.atan(V * W / G)
    span = 0.025 * (cam.height - 1) / cam.height  # readout between the first and last rows
    expected = span * W * cam.fx * math.cos(bank)  # 0.44 px at 320 px; a left turn: to the right
    cols = edge_columns(slanted)
    lean = np.polyfit(np.arange(cam.height), cols, 1)[0] * (cam.height - 1)
    assert lean == pytest.approx(expected, rel=0.03)
    # Faster: a 30 deg/s yaw rate (the flow of a known rotation, same helper).
    from datasets.sim.blur import camera_rays, displacement_rows, row_offsets

    rays = camera_rays(cam.K, cam.width, cam.height)
    tau = row_offsets(0.025, np.arange(cam.height), cam.height)
    rate = math.radians(30.0)
    # Yaw to the left: the camera turns about its -y axis (y points down).
    m = np.stack([np.linalg.inv(_rot_y_cam(-rate * t)) for t in tau])
    d = displacement_rows(rays, far, cam.K, m, np.zeros((cam.height, 3)))
    cols = edge_columns(motion_blur(edge, [d])[..., 0])
    lean = np.polyfit(np.arange(cam.height), cols, 1)[0] * (cam.height - 1)
    assert lean == pytest.approx(span * rate * cam.fx, rel=0.01)  # 4.49 px


def _rot_y_cam(a: float) -> np.ndarray:
    """Rotation by ``a`` about the camera's +y axis (camera b from camera a)."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_fast_sea_geometry_of_a_manoeuvring_frame_agrees_with_the_level_one():
    from datasets.sim.sea import sea_geometry, sea_geometry_fast

    seq = SimSequence(SimParams(profile="quick"), "ocean", "no", "head-on", "lower")
    scene = seq.scene
    view, texture, sun = scene.view, scene.sea.texture, scene.sky.sun
    for height in (304.8, 431.0):
        a = sea_geometry(view, height, 6371000.0, 30000.0, sun, texture)
        b = sea_geometry_fast(view, height, 6371000.0, 30000.0, texture)
        assert a.row0 == b.row0 and np.array_equal(a.hit, b.hit)
        f = a.hit
        for name in ("distance", "offset_x", "offset_y", "haze"):
            assert np.allclose(getattr(a, name)[f], getattr(b, name)[f], rtol=1e-6, atol=1e-2)
        assert np.allclose(a.normal[:, f], b.normal[:, f], atol=1e-6)
        assert np.allclose(a.view[:, f], b.view[:, f], atol=1e-6)
        assert [x[:3] for x in a.plan.bands] == [x[:3] for x in b.plan.bands]


@pytest.mark.parametrize("environment", ["ocean", "mountains"])
def test_a_turned_view_renders_what_a_camera_yawed_on_a_level_track_sees(environment):
    """The same camera pose two ways: a level flight along +x with the camera
    yawed 10 deg (the level view built at that heading, the paper grid's
    path) and a flight heading 10 deg (the heading-free geometry turned by
    10 deg when shaded: sea offsets, wave slopes, sun, sky, cloud layer,
    terrain columns). Same radiance, to float32 rounding of the texture
    coordinates."""
    from datasets.sim.scene import camera_pose, scene_for

    psi = math.radians(10.0)
    yawed = make_params(SimParams, {"profile": "quick", "camera": {"yaw_deg": 10.0}}, "test")
    plain = SimParams(profile="quick")
    position, t = np.array([1234.0, 56.0, 304.8]), 7.0
    a = scene_for(yawed, environment, "yes", 0)
    pose_a = camera_pose(yawed, t, position, (V, 0.0, 0.0))
    b = scene_for(plain, environment, "yes", 0)
    pose_b = camera_pose(
        plain, t, position, (V * math.cos(psi), V * math.sin(psi), 0.0), flight=(0.0, 0.0, psi)
    )
    assert np.allclose(pose_a.r_wc, pose_b.r_wc)
    assert a.state(pose_a) is a.default and b.state(pose_b) is not b.default
    ra, rb = a.render(pose_a, None), b.render(pose_b, None)
    diff = np.abs(ra - rb)
    assert np.percentile(diff, 99.5) < 2e-3 and diff.mean() < 2e-4, (diff.mean(), diff.max())


def test_a_manoeuvring_rolling_shutter_frame_renders_alone_to_its_stream_bytes():
    p = make_params(
        SimParams,
        {
            "profile": "quick",
            "camera_profile": "realistic-rs",
            "ownship": WEAVE,
        },
        "test",
    )
    stream = SimSequence(p, "ocean", "no", "head-on", "same")
    frames = [f.image for _, f in zip(range(3), stream.frames())]
    alone = SimSequence(p, "ocean", "no", "head-on", "same").render(2).image
    assert np.array_equal(alone, frames[2])
    assert not np.array_equal(frames[1], frames[2])
