"""Camera profiles: opt-in, motion blur along the true image motion,
noise and vignetting with known answers, bad input."""

import dataclasses

import cv2
import numpy as np
import pytest

from datasets.sim import SimParams, SimSequence
from datasets.sim.blur import camera_rays, displacement, motion_blur, sample_offsets
from datasets.sim.camera import PROFILES, CameraProfile, camera_profile
from datasets.sim.exposure import develop, vignette
from datasets.sim.geometry import project
from datasets.sim.motion import motion_field
from datasets.sim.scene import derive_seed
from datasets.sim.sensor import expose
from plumbing.params import ParamError, make_params

from .conftest import QUICK

REALISTIC = make_params(SimParams, {"profile": "quick", "camera_profile": "realistic"}, "test")


def rise_width(profile: np.ndarray, lo: float = 0.1, hi: float = 0.9) -> float:
    """10-90 % rise of a monotone increasing edge profile, pixels (linear
    interpolation between samples)."""
    p = (profile - profile[0]) / (profile[-1] - profile[0])
    x = np.arange(len(p), dtype=float)
    return float(np.interp(hi, p, x) - np.interp(lo, p, x))


@pytest.mark.parametrize("speed_px_s", [400.0, 1000.0, 2500.0])
def test_moving_edge_blur_width_is_speed_times_exposure(speed_px_s):
    """A vertical edge moving at v px/s during an exposure E is a linear ramp of
    length L = v E: its 10-90 % rise is 0.8 L."""
    exposure = 0.004
    length = speed_px_s * exposure
    image = np.zeros((8, 64, 1), np.float32)
    image[:, 32:] = 200.0
    n = int(np.ceil(length)) * 4
    flows = [
        np.stack([np.full((8, 64), speed_px_s * s, np.float32), np.zeros((8, 64), np.float32)])
        for s in sample_offsets(exposure, n)
    ]
    out = motion_blur(image[..., 0], flows)
    # The continuous answer: the edge as the remap interpolates it (a 1 px ramp
    # between pixels 31 and 32) averaged over a uniform sweep of L px.
    x = np.arange(64)[:, None]
    u = np.linspace(-length / 2, length / 2, 4001)[None, :]
    want = 200.0 * np.clip(x - u - 31, 0, 1).mean(axis=1)
    np.testing.assert_allclose(out[4], want, atol=200.0 / n)
    # The blurred ramp spans L + 1 px (L of motion, 1 of interpolation), and for
    # L >> 1 its 10-90 % rise is 0.8 L.
    partial = np.flatnonzero((out[4] > 0.5) & (out[4] < 199.5))
    assert partial.min() >= 31 - length / 2 and partial.max() <= 32 + length / 2
    assert partial.max() - partial.min() >= length - 1
    if length >= 8:
        assert rise_width(out[4]) == pytest.approx(0.8 * length, abs=0.5)
    # Centred exposure: the edge's midpoint stays put (between pixels 31 and 32).
    assert np.interp(0.5, out[4] / 200.0, np.arange(64)) == pytest.approx(31.5, abs=0.05)


def test_no_flows_means_no_blur():
    image = np.arange(48, dtype=np.uint8).reshape(4, 4, 3)
    assert motion_blur(image, []) is image


def test_displacement_matches_projecting_world_points_in_both_poses():
    """Known answer: pick scene points at known depths, project them from pose b;
    the closed-form displacement agrees to 1e-3 px."""
    rng = np.random.default_rng(5)
    k = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    rays = camera_rays(k, 320, 240)
    dist = rng.uniform(50, 3000, (240, 320)).astype(np.float32)
    dist[:40] = np.inf  # sky
    inv = np.where(np.isfinite(dist), 1 / dist, 0).astype(np.float32)
    r_a = np.array([[0.0, 0, 1], [-1, 0, 0], [0, -1, 0]])
    ang = 0.01
    rz = np.array([[np.cos(ang), -np.sin(ang), 0], [np.sin(ang), np.cos(ang), 0], [0, 0, 1]])
    r_b = rz @ r_a
    p_a, p_b = np.array([0.0, 0, 300]), np.array([4.0, 0.5, 299.0])
    d = displacement(rays, inv, k, r_a, p_a, r_b, p_b)
    ys, xs = np.mgrid[40:240:17, 0:320:13]
    world = p_a + (r_a @ rays[:, ys, xs].reshape(3, -1)).T * dist[ys, xs].reshape(-1, 1)
    xy, _ = project(world, r_b, p_b, k)
    expected = xy - np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], axis=1)
    np.testing.assert_allclose(d[:, ys, xs].reshape(2, -1).T, expected, atol=1e-3)
    # Sky: a point at infinity moves only with the rotation.
    sky = displacement(rays[:, :40], inv[:40], k, r_a, p_a, r_a, p_b)
    np.testing.assert_allclose(sky, 0.0, atol=1e-4)


def test_sequence_blur_follows_the_analytic_motion_field():
    """The sub-exposure displacements of a frame are the background's true motion
    (`datasets.sim.motion`) scaled to the sub-exposure time (constant velocity:
    within 2 % + 0.02 px)."""
    seq = SimSequence(QUICK, "ocean", "no", "head-on", "same")
    k = 20
    pose = seq.pose(k)
    _, inv = seq.scene.render_layers(pose, None)
    profile = CameraProfile("long", exposure_s=0.4, blur_samples=4)
    flows = seq.exposure_flows(k, pose, inv, profile)
    assert len(flows) == 4
    field, distance = motion_field(seq, k)
    s = sample_offsets(profile.exposure_s, 4)[-1]
    scale = s * seq.camera.fps
    sea = np.isfinite(distance)
    box = seq.truth_rows(k)[0]
    sea[int(box["y0"]) - 4 : int(box["y1"]) + 4, int(box["x0"]) - 4 : int(box["x1"]) + 4] = False
    got = np.moveaxis(flows[-1], 0, -1)[sea]
    want = field[sea] * scale
    np.testing.assert_allclose(got, want, rtol=0.02, atol=0.02)
    assert np.abs(want).max() > 1.0  # the test has motion to check


def test_without_a_profile_the_frame_is_the_sensor_rendering():
    """Opt-in: no profile renders exactly `expose(scene.render(...))` (the
    rendering before camera profiles existed)."""
    seq = SimSequence(QUICK, "mountains", "yes", "crossing", "higher")
    for k in (0, 30):
        pose = seq.pose(k)
        enc = seq.encounter
        state = seq.scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity)
        radiance = seq.scene.render(pose, state)
        np.testing.assert_array_equal(seq.scene.render_layers(pose, state)[0], radiance)
        rng = np.random.default_rng(derive_seed(seq.seed, "sensor", seq.id, str(k)))
        np.testing.assert_array_equal(seq.render(k).image, expose(radiance, QUICK.sensor, rng))


def test_ideal_profile_is_noise_free_lens_blur_only():
    params = make_params(SimParams, {"profile": "quick", "camera_profile": "ideal"}, "t")
    seq = SimSequence(params, "ocean", "no", "head-on", "same")
    pose = seq.pose(3)
    enc = seq.encounter
    state = seq.scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity)
    radiance = seq.scene.render(pose, state)
    want = cv2.GaussianBlur(
        cv2.convertScaleAbs(radiance, alpha=255.0), (0, 0), 0.7, borderType=cv2.BORDER_REPLICATE
    )
    np.testing.assert_array_equal(seq.render(3).image, want)


def test_realistic_profile_renders_deterministically_and_differs_from_ideal():
    a = SimSequence(REALISTIC, "ocean", "yes", "head-on", "lower", seed=2).render(10).image
    b = SimSequence(REALISTIC, "ocean", "yes", "head-on", "lower", seed=2).render(10).image
    np.testing.assert_array_equal(a, b)
    ideal = make_params(SimParams, {"profile": "quick", "camera_profile": "ideal"}, "t")
    c = SimSequence(ideal, "ocean", "yes", "head-on", "lower", seed=2).render(10).image
    assert np.abs(a.astype(int) - c).mean() > 1.0


def test_noise_of_a_flat_field_has_the_profiles_luma_and_chroma_std():
    """Flat gray 128: luma noise std sqrt(read^2 + shot * 128); chroma (per
    channel, independent) std chroma_noise times that, so B - G has
    sqrt(2) chroma * sigma on top of nothing (the luma part cancels)."""
    profile = dataclasses.replace(PROFILES["realistic"], jpeg_quality=0, vignetting=0.0)
    profile = dataclasses.replace(profile, blur_sigma_px=0.0)
    radiance = np.full((400, 400, 3), 128 / 255, np.float32)
    out = develop(radiance, profile, np.random.default_rng(0), 50.0).astype(float)
    sigma = np.sqrt(profile.read_noise**2 + profile.shot_noise * 128)
    assert out.mean() == pytest.approx(128, abs=0.1)
    luma = out.mean(axis=2)
    # mean of three channels: luma sigma plus chroma sigma / sqrt(3)
    want = np.sqrt(sigma**2 + (profile.chroma_noise * sigma) ** 2 / 3)
    assert luma.std() == pytest.approx(want, rel=0.05)
    diff = out[..., 0] - out[..., 1]
    assert diff.std() == pytest.approx(np.sqrt(2) * profile.chroma_noise * sigma, rel=0.06)


def test_vignetting_loses_the_stated_fraction_at_the_corners():
    v = vignette(320, 240, 50.0, 0.25)[..., 0]
    assert v.max() == pytest.approx(1.0, abs=2e-3)
    assert v.min() == pytest.approx(0.75, abs=1e-6)
    assert v[0, 0] == v.min() and v[120, 160] > v[0, 160] > v[0, 0]


def test_unknown_profile_names_the_field_and_the_choices():
    with pytest.raises(
        ParamError,
        match=r"SimParams\.camera_profile: must be one of '', 'ideal', 'realistic', 'harsh'"
        r".*got 'fisheye'",
    ):
        make_params(SimParams, {"camera_profile": "fisheye"}, "dataset 'sim'")
    with pytest.raises(
        ParamError, match=r"^SimParams\.camera_profile: must be one of 'ideal', .*, got ''$"
    ):
        camera_profile("")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("exposure_s", -0.001, r"^CameraProfile\.exposure_s: must be in \[0, 1\], got -0\.001$"),
        ("read_noise", -1.0, r"^CameraProfile\.read_noise: must be in \[0, 100\], got -1\.0$"),
        ("shot_noise", -0.1, r"^CameraProfile\.shot_noise: must be in \[0, 10\], got -0\.1$"),
        ("chroma_noise", float("nan"), r"^CameraProfile\.chroma_noise: must be in .*, got nan$"),
        ("vignetting", 1.0, r"^CameraProfile\.vignetting: must be in \[0, 0\.95\], got 1\.0$"),
        ("jpeg_quality", 101, r"^CameraProfile\.jpeg_quality: must be an integer in \[0, 100\]"),
        ("blur_samples", 0, r"^CameraProfile\.blur_samples: must be an integer in \[1, 64\]"),
    ],
)
def test_bad_profile_values_name_the_field_and_its_range(field, value, message):
    with pytest.raises(ValueError, match=message):
        CameraProfile("x", **{field: value})


def test_intruder_smears_along_its_own_image_motion():
    """Crossing intruder, 0.2 s exposure: blurred with the sequence's
    sub-exposure displacements, its pixels spread along x by the intruder's
    own displacement between the first and last sub-exposure instants (within
    1.5 px), not by the background's."""
    from datasets.sim.blur import intruder_displacement

    from .test_physics import intruder_over_flat_background, pixel_extent

    seq = SimSequence(QUICK, "ocean", "no", "crossing", "same")
    k = 25
    pose = seq.pose(k)
    _, inv = seq.scene.render_layers(pose, None)
    profile = CameraProfile("long", exposure_s=0.2, blur_samples=16)
    flows = seq.exposure_flows(k, pose, inv, profile)
    sharp = intruder_over_flat_background(seq, k)
    blurred = motion_blur(sharp, flows)
    enc = seq.encounter
    offsets = sample_offsets(profile.exposure_s, len(flows))
    ends = []
    for s in (offsets[0], offsets[-1]):
        b = seq.pose_at(pose.t + s, k)
        pts = (enc.intruder.position(pose.t), enc.intruder.position(b.t))
        ends.append(
            intruder_displacement(
                pts, seq.camera.K, ((pose.r_wc, pose.position), (b.r_wc, b.position))
            )
        )
    sweep = float(ends[1][0] - ends[0][0])
    assert abs(sweep) > 3.0  # the intruder really moves during this exposure
    x0, _, x1, _ = pixel_extent(sharp)
    bx0, _, bx1, _ = pixel_extent(blurred, tol=0.5 / 255)
    assert (bx1 - bx0) - (x1 - x0) == pytest.approx(abs(sweep), abs=1.5)


def test_profiles_render_with_a_rotated_jittering_camera_and_without_intruder():
    """Every profile with mounting angles, camera jitter and attitude jitter (the
    inverse depth goes through the homography too), and a ``none`` flight."""
    for name in PROFILES:
        params = make_params(
            SimParams,
            {
                "profile": "quick",
                "camera_profile": name,
                "camera": {"pitch_deg": -3.0, "roll_deg": 2.0},
                "sensor": {"jitter_deg_rms": 0.2},
                "attitude_jitter": {"airframe_deg_rms": 0.2, "vibration_deg_rms": 0.05},
            },
            "t",
        )
        for scenario in ("crossing", "none"):
            seq = SimSequence(params, "mountains", "yes", scenario, "lower")
            frame = seq.render(seq.n_frames // 2)
            assert frame.image.shape == (240, 320, 3) and frame.image.dtype == np.uint8
            assert frame.image.std() > 5


def test_auto_exposure_weights_are_a_first_order_lag():
    from datasets.sim.exposure import ae_weights

    w = ae_weights(0.5, 15.0)
    alpha = 1 - np.exp(-1 / 7.5)
    assert len(w) == 39  # 5 time constants of 7.5 frames, plus the current one
    assert w.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(w[1:] / w[:-1], 1 - alpha)


def test_auto_exposure_settles_on_the_target_and_lags_a_step():
    """Constant meter m: gain target / m exactly. A step from m to m / 2: after
    two time constants (15 frames) the gain has moved 1 - 1/e^2 of the way
    (within the 5-tau truncation, 0.7 %)."""
    from datasets.sim.exposure import ae_gain, ae_weights

    w = ae_weights(0.5, 15.0)
    assert ae_gain(np.full(len(w), 0.6), w, 0.45) == pytest.approx(0.75)
    # meters[i] is i frames back: the scene halved 15 frames (two tau) ago.
    history = np.where(np.arange(len(w)) < 15, 0.3, 0.6)
    gain = ae_gain(history, w, 0.45)
    moved = (gain - 0.75) / (1.5 - 0.75)
    assert moved == pytest.approx(1 - np.exp(-2), abs=0.01)
    assert ae_gain(np.zeros(3), w, 0.45) == 8.0  # a black frame: the gain limit


def test_auto_exposure_frames_render_alone_to_the_streamed_bytes():
    params = make_params(SimParams, {"profile": "quick", "camera_profile": "realistic"}, "t")
    streamed = SimSequence(params, "ocean", "yes", "crossing", "higher", seed=1)
    images = [streamed.render(k).image for k in range(21)]
    alone = SimSequence(params, "ocean", "yes", "crossing", "higher", seed=1)
    np.testing.assert_array_equal(alone.render(20).image, images[20])
    # The gain brings the mean luma near the target (vignetting darkens the corners).
    luma = cv2.cvtColor(images[20], cv2.COLOR_BGR2GRAY).mean() / 255
    assert luma == pytest.approx(PROFILES["realistic"].ae_target, rel=0.12)


def test_bad_auto_exposure_values_name_the_field():
    with pytest.raises(
        ValueError, match=r"CameraProfile\.ae_lag_s: must be in \[0, 10\], got -1\.0"
    ):
        CameraProfile("x", ae_lag_s=-1.0)
    with pytest.raises(
        ValueError, match=r"CameraProfile\.ae_target: must be in \[0\.05, 0\.95\], got 0\.0"
    ):
        CameraProfile("x", ae_target=0.0)
