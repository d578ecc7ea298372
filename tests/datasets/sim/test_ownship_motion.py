"""Ownship attitude jitter and its gyro: spectrum, logged attitude
against the rendered view, gyro integration, bad input."""

import math

import numpy as np
import pytest
from scipy.signal import welch
from scipy.spatial.transform import Rotation

from datasets.model import Ownship
from datasets.sim import SimParams, SimSequence
from datasets.sim.geometry import BODY_FROM_CAMERA, body_rotation
from datasets.sim.imu import GyroParams, integrate, true_rates
from datasets.sim.jitter import OVERSAMPLE, JitterParams, airframe_psd, make_jitter
from datasets.sim.scene import mount_rotation
from plumbing.params import ParamError, make_params

from .test_physics import intruder_over_flat_background, pixel_extent

SHAKY = make_params(
    SimParams,
    {
        "profile": "quick",
        "attitude_jitter": {"airframe_deg_rms": 0.4, "vibration_deg_rms": 0.1},
    },
    "test",
)


def test_airframe_spectrum_matches_its_lorentzian():
    """Welch PSD of a long realisation against ``4 sigma^2 tau / (1 + (2 pi f
    tau)^2)`` within 20 % from 0.05 to 5 Hz, and its RMS within 5 %."""
    p = JitterParams(airframe_deg_rms=0.3, airframe_corner_hz=0.5)
    fps = 15.0
    jit = make_jitter(p, 0.0, 2000.0, fps, np.random.default_rng(1))
    fs = fps * OVERSAMPLE
    pitch = jit.airframe[:, 1]
    assert pitch.std() == pytest.approx(math.radians(0.3), rel=0.05)
    f, pxx = welch(pitch, fs=fs, nperseg=2**14)
    band = (f >= 0.05) & (f <= 5.0)
    ratio = pxx[band] / airframe_psd(p, f[band], weight=1.0)
    assert np.median(np.abs(ratio - 1)) < 0.1
    assert np.all(np.abs(ratio - 1) < 0.35)
    # The roll axis is weighted 0.5 by default: a quarter of the power.
    assert jit.airframe[:, 0].std() == pytest.approx(0.5 * math.radians(0.3), rel=0.05)


def test_vibration_is_a_line_of_its_power_at_its_frequency():
    p = JitterParams(vibration_deg_rms=0.2, vibration_hz=5.0)
    jit = make_jitter(p, 0.0, 200.0, 15.0, np.random.default_rng(2))
    fs = 15.0 * OVERSAMPLE
    t = np.arange(0, 200.0, 1 / fs)
    yaw = jit.at(t)[:, 2]
    f, pxx = welch(yaw, fs=fs, nperseg=4096)
    assert f[np.argmax(pxx)] == pytest.approx(5.0, abs=fs / 4096)
    power = np.sum(pxx) * (f[1] - f[0])
    assert power == pytest.approx(math.radians(0.2) ** 2, rel=0.05)


def test_vibration_above_nyquist_aliases_at_the_frame_rate():
    """Sampled at 15 frames/s a 12 Hz vibration appears at |12 - 15| = 3 Hz."""
    p = JitterParams(vibration_deg_rms=0.2, vibration_hz=12.0)
    jit = make_jitter(p, 0.0, 300.0, 15.0, np.random.default_rng(3))
    frames = jit.at(np.arange(0, 300.0, 1 / 15.0))[:, 1]
    f, pxx = welch(frames, fs=15.0, nperseg=512)
    assert f[np.argmax(pxx)] == pytest.approx(3.0, abs=15.0 / 512)


def test_logged_attitude_matches_the_rendered_view():
    """Project the intruder's mesh with the frame's logged ownship state (its
    attitude, the camera mount, the intrinsics): the box equals the rendered
    intruder's pixels within 2 px, while the jitter moved it by several pixels."""
    params = make_params(
        SimParams,
        {
            "profile": "quick",
            "attitude_jitter": {"airframe_deg_rms": 1.0, "vibration_deg_rms": 0.2},
        },
        "test",
    )
    seq = SimSequence(params, "ocean", "no", "head-on", "higher")
    scene = seq.scene
    enc = seq.encounter
    moved = []
    for k in (5, 25, 45):
        own = seq.render(k).ownship
        assert isinstance(own, Ownship) and own.angular_rate is not None
        r_wc = body_rotation(*own.attitude) @ mount_rotation(params) @ BODY_FROM_CAMERA
        t = seq.sim_time(k)
        state = scene.intruder_state(enc.intruder.position(t), enc.intruder.velocity)
        proj = scene.project(state, r_wc, np.asarray(own.position), seq.camera.K)
        x0, y0, x1, y1 = proj.clipped_bounds(float(seq.camera.width), float(seq.camera.height))
        px0, py0, px1, py1 = pixel_extent(intruder_over_flat_background(seq, k))
        assert abs(px0 - x0) <= 2 and abs(px1 - x1) <= 2 and abs(py0 - y0) <= 2
        assert abs(py1 - y1) <= 2
        level = body_rotation(0.0, 0.0, 0.0) @ BODY_FROM_CAMERA
        flat = scene.project(state, level, np.asarray(own.position), seq.camera.K)
        fx0, fy0, _, _ = flat.clipped_bounds(1e9, 1e9)
        moved.append(math.hypot(fx0 - x0, fy0 - y0))
    assert max(moved) > 3.0


def test_gyro_integrates_to_the_attitude_change_within_its_noise():
    """Noise-free gyro: integrating the rates reproduces every logged attitude
    to 1e-9 rad. With noise: the final error is within 4 sigma of the random
    walk ``N sqrt(T)`` plus ``|bias| T``."""
    exact = make_params(
        SimParams,
        {
            "profile": "quick",
            "gyro": {"noise_dps_rt_hz": 0.0, "bias_dps": 0.0},
            "attitude_jitter": {"airframe_deg_rms": 0.4, "vibration_deg_rms": 0.1},
        },
        "t",
    )
    dt = 1 / 15.0
    for params, noisy in ((exact, False), (SHAKY, True)):
        seq = SimSequence(params, "ocean", "no", "crossing", "same")
        rates = seq.gyro
        r0 = seq.body_rotation_at(seq.sim_time(0) - dt)
        est = integrate(r0, rates, dt)[1:]
        logged = np.stack([body_rotation(*seq.ownship(k).attitude) for k in range(seq.n_frames)])
        err = Rotation.from_matrix(np.einsum("nji,njk->nik", est, logged)).magnitude()
        if not noisy:
            assert err.max() < 1e-9
            assert np.abs(rates).max() > 1e-3  # the attitude does move
        else:
            g = params.gyro
            horizon = seq.n_frames * dt
            bound = math.radians(g.bias_dps) * 4 * math.sqrt(3) * horizon + 4 * math.sqrt(
                3
            ) * math.radians(g.noise_dps_rt_hz) * math.sqrt(horizon)
            assert 0 < err[-1] < bound


def test_true_rates_of_a_constant_turn():
    """Yaw at 3 deg/s: the body rate is (0, 0, 3 deg/s) exactly."""
    w = math.radians(3.0)
    r = np.stack([body_rotation(0.0, 0.0, w * k * 0.1) for k in range(5)])
    np.testing.assert_allclose(true_rates(r, 0.1), [[0, 0, w]] * 4, atol=1e-12)


def test_without_attitude_jitter_the_logged_attitude_is_the_track():
    seq = SimSequence(SimParams(profile="quick"), "ocean", "no", "crossing", "same")
    assert seq.ownship(3).attitude == (0.0, 0.0, 0.0)
    assert seq.attitude_jitter is None


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        (
            "airframe_deg_rms",
            -0.1,
            r"^JitterParams\.airframe_deg_rms: must be in \[0, 2\], got -0\.1$",
        ),
        ("vibration_deg_rms", -0.1, r"^JitterParams\.vibration_deg_rms: must be in \[0, 2\]"),
        ("vibration_hz", 0.0, r"^JitterParams\.vibration_hz: must be in \[0\.1, 1000\], got 0\.0$"),
        ("airframe_corner_hz", float("inf"), r"^JitterParams\.airframe_corner_hz: .* got inf$"),
    ],
)
def test_bad_jitter_names_the_field_and_its_range(field, value, message):
    with pytest.raises(ValueError, match=message):
        JitterParams(**{field: value})


def test_negative_gyro_noise_is_refused():
    with pytest.raises(
        ValueError, match=r"GyroParams\.noise_dps_rt_hz: must be in \[0, 10\], got -1\.0"
    ):
        GyroParams(noise_dps_rt_hz=-1.0)


def test_vibration_above_nyquist_needs_an_exposure():
    table = {"attitude_jitter": {"vibration_deg_rms": 0.1, "vibration_hz": 80.0}}
    with pytest.raises(
        ParamError,
        match=r"SimParams\.attitude_jitter\.vibration_hz: must be in \[0\.1, 7\.5\] Hz"
        r".*Nyquist.*got 80\.0",
    ):
        make_params(SimParams, table, "dataset 'sim'")
    smeared = make_params(SimParams, {**table, "camera_profile": "realistic"}, "dataset 'sim'")
    assert smeared.attitude_jitter.vibration_hz == 80.0


def test_the_exposure_smears_a_vibration_above_nyquist_along_its_path():
    """An 80 Hz vibration (above the 7.5 Hz Nyquist frequency: allowed with an
    exposure) inside a 12 ms exposure: every sub-exposure displacement of the
    image centre (sky, at infinity: rotation only) is fx times the attitude
    change since the frame time, so the blur follows the vibration's path."""
    from datasets.sim.camera import PROFILES

    params = make_params(
        SimParams,
        {
            "profile": "quick",
            "camera_profile": "harsh",
            "attitude_jitter": {"vibration_deg_rms": 0.3, "vibration_hz": 80.0},
        },
        "test",
    )
    seq = SimSequence(params, "ocean", "no", "crossing", "same")
    k = 10
    pose = seq.pose(k)
    _, inv = seq.scene.render_layers(pose, None)
    inv[...] = 0.0  # treat every pixel as sky: the rotation alone
    flows = seq.exposure_flows(k, pose, inv, PROFILES["harsh"])
    assert len(flows) >= 4
    fx = seq.camera.fx
    h, w = seq.camera.height, seq.camera.width
    from datasets.sim.blur import sample_offsets

    offsets = sample_offsets(PROFILES["harsh"].exposure_s, len(flows))
    for d, s in zip(flows, offsets, strict=True):
        change = seq.attitude_at(pose.t + s) - seq.attitude_at(pose.t)
        got = math.hypot(d[0, h // 2, w // 2], d[1, h // 2, w // 2])
        assert got == pytest.approx(fx * math.hypot(change[1], change[2]), rel=0.03, abs=0.02)
    paths = np.array([[d[0, h // 2, w // 2], d[1, h // 2, w // 2]] for d in flows])
    # Not a straight line at constant speed: the vibration turns within the exposure.
    steps = np.diff(paths, axis=0)
    assert np.ptp(np.hypot(*steps.T)) > 0.1
