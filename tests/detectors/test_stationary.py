"""The stationary-feature stage on synthetic frames with known motion."""

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from datasets.model import Camera, Ownship
from datasets.sim.geometry import body_rotation, camera_rotation, project
from detectors.stationary import (
    StationaryFilter,
    StationaryParams,
    rotation_angle,
    rotation_remainder,
)
from plumbing.params import ParamError

SIZE = 240


def texture(rng: np.random.Generator, size: int = 2 * SIZE) -> np.ndarray:
    """A smooth random texture (blurred noise), uint8, like rocks or foliage."""
    noise = rng.uniform(0, 255, (size, size)).astype(np.float32)
    image = cv2.GaussianBlur(noise, (0, 0), 2.0)
    image = (image - image.mean()) / image.std() * 30 + 128
    return np.clip(image, 0, 255).astype(np.uint8)


def blob(image: np.ndarray, x: int, y: int) -> None:
    """Draw a dark 8x8 px blob with its top-left corner at (x, y), in place."""
    image[y : y + 8, x : x + 8] = 20


def scene(pan: tuple[int, int], n: int, blob_at) -> list[np.ndarray]:
    """Frames of a texture panned by ``pan`` px per frame with a blob at ``blob_at(k)``:
    ``("world", x, y)`` painted on the texture (moves with it) or ``("image", x, y)``
    drawn in image coordinates after the pan."""
    world = texture(np.random.default_rng(7))
    frames = []
    for k in range(n):
        w = world.copy()
        where, x, y = blob_at(k)
        ox, oy = 100 + pan[0] * k, 100 + pan[1] * k
        if where == "world":
            blob(w, x, y)
        frame = w[oy : oy + SIZE, ox : ox + SIZE].copy()
        if where == "image":
            blob(frame, x, y)
        frames.append(frame)
    return frames


def run(frames, box_at):
    stage = StationaryFilter(StationaryParams(baseline=5))
    for frame in frames:
        stage.push(frame)
    return stage.test(np.array([box_at(len(frames) - 1)], float))


def image_box(x, y):
    return (x - 1, y - 1, x + 9, y + 9)


def test_blob_fixed_on_a_panned_background_is_attached():
    # The blob is painted at world (220, 220); the camera pans 2 px right, 1 px down
    # per frame, so in the image it moves by (-2, -1) per frame like the texture.
    frames = scene((2, 1), 8, lambda k: ("world", 220, 220))
    out = run(frames, lambda k: image_box(220 - 100 - 2 * k, 220 - 100 - k))
    assert out.measured[0] and out.attached[0]
    # Five frames earlier the content sat 10 px right and 5 px lower in the image.
    np.testing.assert_allclose(out.background[0], (10, 5), atol=0.3)
    np.testing.assert_allclose(out.candidate[0], (10, 5), atol=0.3)


def test_blob_fixed_with_a_still_camera_is_attached():
    frames = scene((0, 0), 8, lambda k: ("world", 220, 220))
    out = run(frames, lambda k: image_box(120, 120))
    assert out.attached[0]


def test_blob_moving_against_the_background_is_kept():
    # Still camera, the blob moves 2 px per frame to the right over the texture.
    frames = scene((0, 0), 8, lambda k: ("image", 80 + 2 * k, 120))
    out = run(frames, lambda k: image_box(80 + 2 * k, 120))
    assert out.measured[0] and not out.attached[0]
    np.testing.assert_allclose(out.candidate[0], (-10, 0), atol=0.5)
    np.testing.assert_allclose(out.background[0], (0, 0), atol=0.3)


def test_blob_still_in_the_image_while_the_background_pans_is_kept():
    # A collision-course intruder seen from a moving camera: constant bearing, so
    # still in the image, while the ground behind it pans by 2 px per frame.
    frames = scene((2, 0), 8, lambda k: ("image", 120, 120))
    out = run(frames, lambda k: image_box(120, 120))
    assert out.measured[0] and not out.attached[0]
    np.testing.assert_allclose(out.candidate[0], (0, 0), atol=0.3)
    np.testing.assert_allclose(out.background[0], (10, 0), atol=0.3)


def test_blob_on_a_textureless_background_is_never_attached():
    # A still blob on flat sky: the background's motion cannot be measured.
    frames = [np.full((SIZE, SIZE), 180, np.uint8) for _ in range(8)]
    for f in frames:
        blob(f, 120, 120)
    out = run(frames, lambda k: image_box(120, 120))
    assert not out.measured[0] and not out.attached[0]


def test_no_decision_before_the_baseline_is_filled_and_bad_input():
    stage = StationaryFilter(StationaryParams(baseline=3))
    frames = scene((0, 0), 3, lambda k: ("world", 220, 220))
    for f in frames:
        stage.push(f)
    assert not stage.test(np.array([image_box(120, 120)])).measured.any()
    with pytest.raises(ValueError, match=r"uint8 gray frame"):
        stage.push(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(
        ValueError, match=r"StationaryParams\.min_textured: must be in \(0, 1\], got 0\.0"
    ):
        StationaryParams(min_textured=0.0)


def test_blob_fixed_at_the_frame_edge_is_attached():
    # A sign on a building at the image's left edge: half its ring is off the image.
    frames = scene((1, 0), 8, lambda k: ("world", 107, 200))
    out = run(frames, lambda k: image_box(7 - k, 100))
    assert out.measured[0] and out.attached[0]


def test_blob_on_a_large_moving_textured_object_is_kept():
    # A bright part of a large aircraft: its ring lies on the aircraft's textured
    # body, which moves with it (2 px per frame), but against the still ground.
    world = texture(np.random.default_rng(7))[:SIZE, :SIZE]
    body = texture(np.random.default_rng(8), 64)
    frames = []
    for k in range(8):
        frame = world.copy()
        x = 40 + 2 * k
        frame[90:154, x : x + 64] = body
        blob(frame, x + 28, 118)
        frames.append(frame)
    out = run(frames, lambda k: image_box(40 + 2 * k + 28, 118))
    assert out.measured[0] and not out.attached[0]
    np.testing.assert_allclose(out.candidate[0], (-10, 0), atol=0.5)
    np.testing.assert_allclose(out.background[0], (-10, 0), atol=0.5)
    np.testing.assert_allclose(out.ground[0], (0, 0), atol=0.3)


# -- the camera translates (navigation data), and the ground homography's support --

CAMERA = Camera.from_fov(SIZE, SIZE, hfov_deg=50.0, fps=30.0)


def flying(k: int, speed: float = 40.0, yaw: float = 0.0) -> Ownship:
    """Navigation data of frame ``k`` of an ownship flying straight along +x."""
    return Ownship(k / 30.0, (speed * k / 30.0, 0.0, 300.0), (speed, 0.0, 0.0), (0.0, 0.0, yaw))


def run_with(frames, box_at, ownship_at, **params):
    stage = StationaryFilter(StationaryParams(baseline=5, **params), CAMERA)
    for k, frame in enumerate(frames):
        stage.push(frame, ownship_at(k))
    return stage.test(np.array([box_at(len(frames) - 1)], float))


def test_still_target_before_still_ground_is_kept_when_the_camera_flies():
    # A collision-course intruder near the focus of expansion, in front of distant
    # terrain: target and ground are both still in the image. Without navigation
    # data that is a fixed feature (attached); with data saying the camera flies at
    # 40 m/s, the ground has no parallax and the test cannot decide (kept).
    frames = scene((0, 0), 8, lambda k: ("image", 120, 120))
    out = run_with(frames, lambda k: image_box(120, 120), flying)
    assert out.measured[0] and out.ambiguous[0] and not out.attached[0]
    np.testing.assert_allclose(out.ground[0], (0, 0), atol=0.3)
    assert run(frames, lambda k: image_box(120, 120)).attached[0]


def test_fixed_feature_with_a_still_or_hovering_camera_is_attached_with_navigation_data():
    # Still camera (the navigation data say 0 m/s, then 0.5 m/s < min_speed): a
    # feature painted on the texture is still with it, and attached.
    frames = scene((0, 0), 8, lambda k: ("world", 220, 220))
    for speed in (0.0, 0.5):
        out = run_with(frames, lambda k: image_box(120, 120), lambda k, v=speed: flying(k, v))
        assert not out.ambiguous[0] and out.attached[0]


def test_fixed_feature_moving_with_the_ground_of_a_flying_camera_is_attached():
    # The camera flies and the ground flows past by 1 px per frame (parallax 5 px
    # over the baseline, above min_parallax_px = 2): a feature on the ground flows
    # with it and is attached.
    frames = scene((1, 0), 8, lambda k: ("world", 220, 220))
    out = run_with(frames, lambda k: image_box(120 - k, 120), flying)
    assert not out.ambiguous[0] and out.attached[0]
    np.testing.assert_allclose(out.ground[0], (5, 0), atol=0.3)


def test_target_moving_against_a_moving_background_is_kept():
    # The ground flows 2 px per frame to the left, the target moves 1 px per frame
    # to the right: against its background, whatever the navigation data say.
    frames = scene((2, 0), 8, lambda k: ("image", 100 + k, 120))
    for ownship_at in (flying, lambda k: None):
        out = run_with(frames, lambda k: image_box(100 + k, 120), ownship_at)
        assert out.measured[0] and not out.attached[0]
        np.testing.assert_allclose(out.candidate[0], (-5, 0), atol=0.5)
        np.testing.assert_allclose(out.background[0], (10, 0), atol=0.5)


def test_rotation_raises_the_parallax_needed():
    # The ownship yaws 0.002 rad per frame (0.01 rad over the baseline, 2.6 px at
    # f = 257 px): ground that moves 5 px then has at most 2.4 px of parallax at the
    # image centre, more than 2, and at 3 px of yaw per frame less (ambiguous).
    assert rotation_angle(flying(0), flying(5, yaw=0.01)) == pytest.approx(0.01)
    assert rotation_angle(flying(0), Ownship(0, (0, 0, 0), (0, 0, 0), (0.02, -0.01, 0))) == (
        pytest.approx(np.hypot(0.02, 0.01), rel=1e-3)
    )
    frames = scene((1, 0), 8, lambda k: ("world", 220, 220))
    box = lambda k: image_box(120 - k, 116)  # noqa: E731 (centre at the image centre)
    slow = run_with(frames, box, lambda k: flying(k, yaw=0.002 * k))
    fast = run_with(frames, box, lambda k: flying(k, yaw=0.003 * k))
    assert not slow.ambiguous[0] and slow.attached[0]
    assert fast.ambiguous[0] and not fast.attached[0]


def test_part_of_a_large_aircraft_over_smooth_sky_is_kept():
    # V_AIRPLANE_044's case: a large textured aircraft over flat sky holds most of
    # the frame's corners, a still textured strip of ground at the bottom a few.
    # The whole-frame homography is then the aircraft's motion, and its own bright
    # part "moves with the ground" (ground_distance = 0); without the corners near
    # the candidate the homography is the ground strip's, and the part is kept.
    rng = np.random.default_rng(3)
    body = texture(rng, 80)
    ground = texture(np.random.default_rng(4))[:16, :100]
    frames = []
    for k in range(8):
        frame = np.full((SIZE, SIZE), 190, np.uint8)
        frame[SIZE - 16 :, 70:170] = ground
        x = 60 + 2 * k
        frame[40:120, x : x + 80] = body
        blob(frame, x + 36, 76)
        frames.append(frame)
    box = lambda k: image_box(60 + 2 * k + 36, 76)  # noqa: E731
    whole = run_with(frames, box, lambda k: None, ground_distance=0.0)
    assert whole.measured[0] and whole.attached[0]
    np.testing.assert_allclose(whole.ground[0], (-10, 0), atol=0.5)
    kept = run_with(frames, box, lambda k: None)
    assert kept.measured[0] and not kept.attached[0]
    np.testing.assert_allclose(kept.ground[0], (0, 0), atol=0.5)


def test_navigation_data_need_the_camera_and_new_fields_refuse_bad_values():
    stage = StationaryFilter(StationaryParams())
    with pytest.raises(ValueError, match=r"needs the camera's intrinsics"):
        stage.push(np.zeros((8, 8), np.uint8), flying(0))
    for field, value, rule in [
        ("min_speed", -1.0, r"must be a finite number >= 0, got -1\.0"),
        ("min_parallax_px", float("nan"), r"must be a finite number >= 0, got nan"),
        ("ground_distance", 1.0, r"must be in \[0, 1\), got 1\.0"),
        ("min_correlation", 1.5, r"must be in \[-1, 1\], got 1\.5"),
    ]:
        with pytest.raises(ParamError, match=rf"StationaryParams\.{field}: {rule}"):
            StationaryParams(**{field: value})


def test_a_patch_not_found_again_is_undecided():
    # A still camera over a still texture, and a candidate box on fresh noise every
    # frame (a dim target in noise): the texture says "still", but the patch's
    # correlation peak in the earlier frame is noise, below min_correlation.
    rng = np.random.default_rng(5)
    frames = scene((0, 0), 8, lambda k: ("world", 220, 220))
    for frame in frames:
        frame[120:128, 120:128] = rng.integers(0, 255, (8, 8), dtype=np.uint8)
    out = run(frames, lambda k: image_box(120, 120))
    assert not out.measured[0] and not out.attached[0]
    everything = run_with(
        frames, lambda k: image_box(120, 120), lambda k: None, min_correlation=-1.0
    )
    assert everything.measured[0]


# -- step 6: the parallax of a fixed point, with navigation data and no texture --

F = CAMERA.fx  # 257.3 px; the FOE of `flying` (straight along the nose) is the centre


def over_sky(x_at, y_at=lambda k: 116, n: int = 8) -> list[np.ndarray]:
    """Frames of a smooth sky (no texture for steps 4-5) with a blob at
    (round(x_at(k)), round(y_at(k))): what a glint on calm sea looks like."""
    sky = np.tile(np.linspace(150, 190, SIZE).astype(np.uint8)[:, None], (1, SIZE))
    frames = []
    for k in range(n):
        frame = sky.copy()
        blob(frame, round(x_at(k)), round(y_at(k)))
        frames.append(frame)
    return frames


def run_parallax(x_at, ownship_at, y_at=lambda k: 116, **params):
    frames = over_sky(x_at, y_at)
    box = lambda k: image_box(round(x_at(k)), round(y_at(k)))  # noqa: E731
    return run_with(frames, box, ownship_at, parallax_test=True, **params)


def test_fixed_point_moving_out_from_the_foe_over_smooth_sky_is_attached_by_step_6():
    # The camera flies along its axis (FOE at the centre, 120, 120); a point to the
    # right moves out, 1 px per frame: 5 px over the baseline, radial. Steps 4-5
    # cannot see it (no texture); step 6 attaches it, and only when asked.
    x_at = lambda k: 150 + k  # noqa: E731
    out = run_parallax(x_at, flying)
    assert out.measured[0] and out.parallax[0] and out.attached[0]
    np.testing.assert_allclose(out.candidate[0], (-5, 0), atol=0.3)
    off = run_with(over_sky(x_at), lambda k: image_box(x_at(k), 116), flying)
    assert not off.measured[0] and not off.attached[0]
    # Without navigation data, or hovering, step 6 has no FOE to test against.
    for ownship_at in (lambda k: None, lambda k: flying(k, 0.0)):
        assert not run_parallax(x_at, ownship_at).attached[0]


def test_collision_course_and_crossing_targets_are_kept_by_step_6():
    # Constant bearing: still in the image of a camera flying straight.
    still = run_parallax(lambda k: 150, flying)
    assert still.measured[0] and not still.attached[0]
    # Moving across the line to the FOE (down, 1 px per frame): not a fixed point.
    across = run_parallax(lambda k: 150, flying, y_at=lambda k: 100 + k)
    assert across.measured[0] and not across.attached[0]
    # Moving in towards the FOE as time goes on: no fixed point does that.
    inward = run_parallax(lambda k: 170 - k, flying)
    assert inward.measured[0] and not inward.attached[0]
    # Radial but shorter than min_parallax_px (5 px over the baseline, 6 asked).
    assert not run_parallax(lambda k: 150 + k, flying, min_parallax_px=6.0).attached[0]


def test_step_6_removes_the_camera_rotation_by_the_attitudes():
    # The ownship yaws left 0.004 rad a frame, still flying along world +x. A
    # direction fixed in the world at azimuth a (right of the nose at yaw 0) is
    # seen at x = cx + f tan(a + yaw): it moves right by about 1 px a frame.
    def turning(k):
        return flying(k, yaw=0.004 * k)

    def seen(a, k):
        return CAMERA.cx + F * np.tan(a + 0.004 * k) - 4  # the blob's left edge

    # Constant bearing (a collision course) on the right of the centre: it moves
    # outwards by the rotation alone, 5.2 px over the baseline, and is kept.
    bearing = run_parallax(lambda k: seen(0.1, k), turning)
    assert bearing.measured[0] and not bearing.attached[0]
    # The same motion without the turn in the navigation data looks like parallax.
    assert run_parallax(lambda k: seen(0.1, k), flying).attached[0]
    # A fixed point: its azimuth grows (0.004 rad a frame) as the ownship nears it.
    assert run_parallax(lambda k: seen(0.1 + 0.004 * k, k), turning).attached[0]


def test_step_6_parameter_is_checked():
    with pytest.raises(ParamError, match=r"StationaryParams\.parallax_angle_deg"):
        StationaryParams(parallax_angle_deg=90.0)


angles = st.floats(-0.3, 0.3)
turns = st.floats(-0.05, 0.05)


@settings(max_examples=60, deadline=None)
@given(
    attitude=st.tuples(angles, angles, st.floats(-3.1, 3.1)),
    turn=st.tuples(turns, turns, turns),
    speed=st.floats(20.0, 70.0),
    sideslip=st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1)),
    bearing=st.tuples(st.floats(-0.35, 0.35), st.floats(-0.25, 0.25)),
    distance=st.floats(150.0, 3000.0),
)
def test_rotation_remainder_of_a_fixed_point_points_at_the_foe(
    attitude, turn, speed, sideslip, bearing, distance
):
    # Any attitude and attitude change over 1/3 s, a velocity within 0.1 rad of the
    # nose: a fixed point's remainder lies on the line to the FOE, pointing at it
    # (epipolar geometry, exact), and an intruder on a constant bearing (the same
    # world direction from the camera at both instants) has none.
    camera = Camera.from_fov(640, 480, hfov_deg=50.0, fps=30.0)
    dt = 10 / 30.0
    r_body = body_rotation(*attitude)
    velocity = speed * r_body @ np.array([1.0, *sideslip]) / np.hypot(1.0, np.hypot(*sideslip))
    earlier = Ownship(0.0, (0.0, 0.0, 300.0), velocity, attitude)
    later = tuple(a + b for a, b in zip(attitude, turn))
    current = Ownship(dt, earlier.position + velocity * dt, velocity, later)
    r_e, r_c = camera_rotation(r_body), camera_rotation(body_rotation(*later))
    los = r_e @ np.array([np.tan(bearing[0]), np.tan(bearing[1]), 1.0])
    los /= np.linalg.norm(los)
    fixed = np.asarray(earlier.position) + distance * los
    (p_e,), (z_e,) = project(fixed[None], r_e, np.asarray(earlier.position), camera.K)
    (p_c,), (z_c,) = project(fixed[None], r_c, np.asarray(current.position), camera.K)
    assert z_e > 0 and z_c > 0
    result = rotation_remainder(camera, earlier, current, p_c[None])
    assert result is not None
    offset, towards = result[0][0], result[1][0]
    remainder = (p_e - p_c) + offset
    cross = remainder[0] * towards[1] - remainder[1] * towards[0]
    assert abs(cross) <= 1e-6 * np.hypot(*remainder) * np.hypot(*towards) + 1e-9
    # Pointing at the FOE: the product is positive, zero only at the FOE itself.
    assert remainder @ towards > 0 or np.hypot(*towards) < 1e-6
    # The intruder: seen along `los` at both instants, from wherever the camera is.
    intruder = np.asarray(current.position) + 0.9 * distance * los
    (q_c,), _ = project(intruder[None], r_c, np.asarray(current.position), camera.K)
    (q_e,), _ = project(fixed[None], r_e, np.asarray(earlier.position), camera.K)
    offset, _ = rotation_remainder(camera, earlier, current, q_c[None])
    np.testing.assert_allclose((q_e - q_c) + offset[0], 0.0, atol=1e-6)


def test_rotation_remainder_needs_a_forward_moving_camera():
    camera = Camera.from_fov(640, 480, hfov_deg=50.0, fps=30.0)
    backwards = Ownship(0.0, (0, 0, 300), (-40.0, 0, 0), (0, 0, 0))
    assert rotation_remainder(camera, backwards, backwards, np.array([[100.0, 100.0]])) is None
