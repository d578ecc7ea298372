"""Known answers for the predicted FOE and the gyro de-rotation (`ofownship.egomotion`)."""

import math
import re

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from datasets.model import Camera, Ownship
from datasets.sim import SimParams, SimSequence
from datasets.sim.geometry import (
    body_rotation,
    camera_rotation,
    focus_of_expansion,
    project,
)
from datasets.sim.imu import true_rates
from detectors.ofdbscan.vectors import deviation_angles
from detectors.ofownship.egomotion import (
    OwnshipParams,
    predicted_foe,
    rotation_extent,
    rotation_homography,
    rotational_flow,
    warp_previous,
    world_from_camera,
)
from plumbing.params import make_params
from plumbing.pixels import homography_to_opencv

CAMERA = Camera.from_fov(640, 480, hfov_deg=50.0, fps=15.0)

angles = st.floats(-0.4, 0.4)


def _scene(rng, r_wc, centre, n=400):
    """Static world points in front of a camera: depths 50-2000 m, inside the view."""
    x = rng.uniform(0, CAMERA.width, n)
    y = rng.uniform(0, CAMERA.height, n)
    depth = rng.uniform(50.0, 2000.0, n)
    rays = np.column_stack([(x - CAMERA.cx) / CAMERA.fx, (y - CAMERA.cy) / CAMERA.fy, np.ones(n)])
    return centre + (rays * depth[:, None]) @ r_wc.T


@settings(max_examples=40, deadline=None)
@given(roll=angles, pitch=angles, yaw=st.floats(-3.1, 3.1), vz=st.floats(-20.0, 20.0))
def test_predicted_foe_is_the_projection_of_the_velocity(roll, pitch, yaw, vz):
    velocity = (60.0 * math.cos(yaw + 0.1), 60.0 * math.sin(yaw + 0.1), vz)
    own = Ownship(0.0, (0.0, 0.0, 300.0), velocity, (roll, pitch, yaw))
    foe = predicted_foe(CAMERA, own)
    r_wc = camera_rotation(body_rotation(roll, pitch, yaw))
    expected = focus_of_expansion(np.array(velocity), r_wc, CAMERA.K)
    assert foe is not None and foe.h[2] > 0  # forward flight: an expansion
    np.testing.assert_allclose(foe.point, expected, rtol=1e-9, atol=1e-6)


def test_velocity_along_the_nose_gives_the_principal_point_and_a_mount_moves_it():
    own = Ownship(0.0, (0.0, 0.0, 300.0), (50.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(predicted_foe(CAMERA, own).point, (CAMERA.cx, CAMERA.cy))
    # Camera pitched 5 degrees down on the airframe: the FOE moves up by f tan 5 deg.
    mount = OwnshipParams(mount_pitch_deg=-5.0).mount
    point = predicted_foe(CAMERA, own, mount).point
    assert point[0] == pytest.approx(CAMERA.cx)
    assert point[1] == pytest.approx(CAMERA.cy - CAMERA.fy * math.tan(math.radians(5.0)))


def test_still_ownship_has_no_foe_and_sideways_motion_has_one_at_infinity():
    still = Ownship(0.0, (0.0, 0.0, 300.0), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert predicted_foe(CAMERA, still) is None
    # Flying along body -y (right): the scene moves left in the image.
    sideways = Ownship(0.0, (0.0, 0.0, 300.0), (0.0, -50.0, 0.0), (0.0, 0.0, 0.0))
    foe = predicted_foe(CAMERA, sideways)
    assert foe.point is None
    np.testing.assert_allclose(foe.direction, (-1.0, 0.0), atol=1e-12)


def test_translating_camera_flow_conforms_to_the_predicted_foe():
    """A synthetic flow field of static points seen from a translating camera: every
    vector points exactly away from the predicted FOE."""
    rng = np.random.default_rng(0)
    attitude = (0.05, -0.03, 0.7)
    velocity = np.array([55.0 * math.cos(0.75), 55.0 * math.sin(0.75), 2.0])
    own = Ownship(0.0, (0.0, 0.0, 300.0), tuple(velocity), attitude)
    r_wc = world_from_camera(own)
    c0 = np.array([0.0, 0.0, 300.0])
    points = _scene(rng, r_wc, c0)
    p0, _ = project(points, r_wc, c0, CAMERA.K)
    p1, _ = project(points, r_wc, c0 + velocity / CAMERA.fps, CAMERA.K)
    vectors = np.column_stack([p0, p1 - p0])
    foe = predicted_foe(CAMERA, own)
    assert np.degrees(deviation_angles(vectors, foe.array)).max() < 1e-6


@settings(max_examples=40, deadline=None)
@given(
    rates=st.tuples(*(st.floats(-0.5, 0.5),) * 3),
    attitude=st.tuples(angles, angles, st.floats(-3.1, 3.1)),
    mount_pitch=st.floats(-10.0, 10.0),
)
def test_rotating_camera_flow_is_derotated_to_zero(rates, attitude, mount_pitch):
    """A camera rotating at a known body rate (no translation): the measured flow of
    static points minus the rotational flow is zero at every depth."""
    rng = np.random.default_rng(1)
    mount = OwnshipParams(mount_pitch_deg=mount_pitch).mount
    dt = 1.0 / CAMERA.fps
    r_wb0 = body_rotation(*attitude)
    r_wb1 = r_wb0 @ Rotation.from_rotvec(np.array(rates) * dt).as_matrix()
    centre = np.array([0.0, 0.0, 300.0])
    points = _scene(rng, camera_rotation(r_wb0, mount), centre)
    p0, _ = project(points, camera_rotation(r_wb0, mount), centre, CAMERA.K)
    p1, d1 = project(points, camera_rotation(r_wb1, mount), centre, CAMERA.K)
    keep = d1 > 0
    measured = (p1 - p0)[keep]
    # The simulator's gyro model gives back the same rate from the two attitudes.
    omega = true_rates(np.stack([r_wb0, r_wb1]), dt)[0]
    np.testing.assert_allclose(omega, rates, atol=1e-9)
    h = rotation_homography(CAMERA, omega, dt, mount)
    residual = measured - rotational_flow(h, p0[keep, 0], p0[keep, 1])
    assert np.abs(measured).max() > 0.5 or max(map(abs, rates)) < 0.05
    assert np.abs(residual).max() < 1e-6


def test_yaw_rate_left_moves_the_image_right():
    """Hand-worked: yawing left (body +z rate) by a small angle a moves the principal
    point's scene to the right by f tan a."""
    a = math.radians(1.0)
    h = rotation_homography(CAMERA, (0.0, 0.0, a * CAMERA.fps), 1.0 / CAMERA.fps)
    flow = rotational_flow(h, np.array([CAMERA.cx]), np.array([CAMERA.cy]))[0]
    np.testing.assert_allclose(flow, (CAMERA.fx * math.tan(a), 0.0), atol=1e-9)


def test_translation_and_rotation_derotated_conform_to_the_predicted_foe():
    """Both motions at once: after de-rotation the vectors point away from the FOE
    of the current frame, to within the small shift of the de-rotated positions."""
    rng = np.random.default_rng(2)
    dt = 1.0 / CAMERA.fps
    rates = np.array([0.05, -0.04, 0.08])  # rad/s: 3-5 deg/s, an airframe in gusts
    r_wb0 = body_rotation(0.0, 0.02, 0.3)
    r_wb1 = r_wb0 @ Rotation.from_rotvec(rates * dt).as_matrix()
    velocity = np.array([50.0 * math.cos(0.3), 50.0 * math.sin(0.3), 0.0])
    c0 = np.array([0.0, 0.0, 300.0])
    points = _scene(rng, camera_rotation(r_wb0), c0)
    p0, _ = project(points, camera_rotation(r_wb0), c0, CAMERA.K)
    p1, _ = project(points, camera_rotation(r_wb1), c0 + velocity * dt, CAMERA.K)
    attitude1 = tuple(Rotation.from_matrix(r_wb1).as_euler("ZYX")[::-1] * [1, -1, 1])
    own = Ownship(dt, tuple(c0), tuple(velocity), attitude1, tuple(rates))
    np.testing.assert_allclose(body_rotation(*own.attitude), r_wb1, atol=1e-12)
    foe = predicted_foe(CAMERA, own)
    moving = np.linalg.norm(p1 - p0, axis=1)
    h = rotation_homography(CAMERA, rates, dt)
    derotated = (p1 - p0) - rotational_flow(h, p0[:, 0], p0[:, 1])
    raw = np.degrees(deviation_angles(np.column_stack([p0, p1 - p0]), foe.array))
    fixed = np.degrees(deviation_angles(np.column_stack([p0, derotated]), foe.array))
    long = np.linalg.norm(derotated, axis=1) > 0.5
    assert moving.mean() > 1.0
    assert np.median(raw) > 20.0  # the rotation dominates the raw flow
    assert np.percentile(fixed[long], 95) < 2.0


def test_simulator_predicted_foe_and_rotation_match_its_exact_pose():
    """The simulator's frames with airframe attitude jitter: the predicted FOE equals
    the exact FOE of `frame_truth`, and the homography of the true gyro rate equals
    the exact rotation between the two frames' cameras."""
    params = make_params(
        SimParams,
        {
            "profile": "quick",
            "attitude_jitter": {"airframe_deg_rms": 1.0, "vibration_deg_rms": 0.3},
        },
        "test",
    )
    seq = SimSequence(params, "ocean", "no", "crossing", "same", seed=1)
    truth = seq.frame_truth()
    camera = seq.camera
    dt = 1.0 / camera.fps
    errors, rot_errors = [], []
    for k in range(1, seq.n_frames, 7):
        own = seq.ownship(k)
        foe = predicted_foe(camera, own)
        row = truth.iloc[k]
        errors.append(math.hypot(foe.point[0] - row.foe_x, foe.point[1] - row.foe_y))
        r_prev, r_now = seq.pose(k - 1).r_wc, seq.pose(k).r_wc
        exact = camera.K @ r_now.T @ r_prev @ np.linalg.inv(camera.K)
        rate = true_rates(np.stack([seq.body_rotation_at(seq.sim_time(j)) for j in (k - 1, k)]), dt)
        h = rotation_homography(camera, rate[0], dt)
        xs, ys = np.meshgrid(np.linspace(0, camera.width, 5), np.linspace(0, camera.height, 5))
        diff = rotational_flow(h, xs.ravel(), ys.ravel()) - rotational_flow(
            exact / exact[2, 2], xs.ravel(), ys.ravel()
        )
        rot_errors.append(np.abs(diff).max())
    assert max(errors) < 1e-6
    assert max(rot_errors) < 1e-6


@pytest.mark.parametrize(("field", "value"), [("mount_pitch_deg", 200.0), ("min_speed_mps", -1.0)])
def test_params_name_the_bad_field(field, value):
    with pytest.raises(
        ValueError, match=rf"OwnshipParams\.{field}: must be .*, got {re.escape(repr(value))}$"
    ):
        OwnshipParams(**{field: value})


def test_warp_previous_moves_the_image_by_the_homography_at_any_scale():
    image = np.zeros((48, 64), np.uint8)
    image[20:24, 30:34] = 200
    shift = np.array([[1.0, 0.0, 4.0], [0.0, 1.0, 2.0], [0.0, 0.0, 1.0]])  # +4, +2 px
    moved = warp_previous(image, shift, (64, 48))
    assert (moved[22:26, 34:38] == 200).all() and moved.sum() == image.sum()
    # The same full-size homography on the half-size prepared image: +2, +1 px there.
    half = warp_previous(image[::2, ::2].copy(), shift, (64, 48))
    assert (half[11:13, 17:19] == 200).all()
    assert rotation_extent(shift, 64, 48) == pytest.approx(math.hypot(4, 2))


def test_yaw_rate_warp_then_flow_is_near_zero_on_a_rotating_texture():
    """A textured frame and its pure-rotation successor (the homography of a known
    gyro rate): after `warp_previous` the two frames agree."""
    rng = np.random.default_rng(3)
    texture = cv2.GaussianBlur(rng.uniform(0, 255, (480, 640)).astype(np.float32), (0, 0), 3)
    texture = cv2.normalize(texture, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    h = rotation_homography(CAMERA, (0.02, -0.15, 0.3), 1.0 / CAMERA.fps)
    current = cv2.warpPerspective(
        texture, homography_to_opencv(h), (640, 480), flags=cv2.INTER_LINEAR
    )
    warped = warp_previous(texture, h, (640, 480))
    inner = (slice(40, 440), slice(40, 600))
    assert rotation_extent(h, 640, 480) > 5.0
    assert np.abs(warped[inner].astype(int) - current[inner]).max() <= 1
    assert np.abs(texture[inner].astype(int) - current[inner]).mean() > 5
