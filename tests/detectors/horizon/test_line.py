import math

import cv2
import numpy as np
import pytest

from datasets.model import Camera, Ownship
from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.horizon import (
    Horizon,
    HorizonParams,
    below_horizon_mask,
    camera_to_world,
    estimate_horizon,
    horizon_from_attitude,
    horizon_from_image,
)


def sky_over_ground(height=480, width=640, roll_deg=0.0, row=200.0, seed=0, inverted=False):
    """Smooth bright sky above the line ``y = row + tan(-roll) (x - W/2)``, texture below."""
    rng = np.random.default_rng(seed)
    texture = cv2.GaussianBlur(rng.normal(100, 50, (height, width)).astype(np.float32), (0, 0), 2)
    yy, xx = np.mgrid[0:height, 0:width] + 0.5
    line = row - math.tan(math.radians(roll_deg)) * (xx - width / 2)
    sky = 200.0 + 10.0 * yy / height
    above = yy < line
    image = np.where(above, texture, sky) if inverted else np.where(above, sky, texture)
    image = image + rng.normal(0, 2, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def level_ownship(roll=0.0, pitch=0.0, yaw=0.0):
    return Ownship(0.0, (0.0, 0.0, 300.0), (50.0, 0.0, 0.0), (roll, pitch, yaw))


@pytest.mark.parametrize("roll_deg", [-30.0, -12.0, 0.0, 10.0, 25.0])
@pytest.mark.parametrize("row", [150.0, 300.0])
def test_image_horizon_recovers_a_known_skyline(roll_deg, row):
    image = sky_over_ground(roll_deg=roll_deg, row=row)
    found = horizon_from_image(image)
    assert found is not None and found.source == "image"
    assert found.separation > 0.4
    for x in (40.0, 320.0, 600.0):
        expected = row - math.tan(math.radians(roll_deg)) * (x - 320.0)
        # The refinement grid is 2.5 px at 640 px; one grid step plus rounding.
        assert abs(found.row_at(x) - expected) <= 4.0, (x, found.row_at(x), expected)


def test_image_horizon_sky_side_is_positive():
    found = horizon_from_image(sky_over_ground(row=200.0))
    a, b, c = found.line
    assert math.isclose(a * a + b * b, 1.0)
    assert a * 320 + b * 20 + c > 0  # a sky pixel
    assert a * 320 + b * 400 + c < 0  # a ground pixel


def test_image_horizon_refuses_random_texture_and_uniform_frames():
    for seed in range(3):
        sequence = SyntheticSequence(
            "t", SyntheticSequenceParams(width=640, height=480, n_frames=1), seed=seed
        )
        gray = cv2.cvtColor(next(sequence.frames()).image, cv2.COLOR_BGR2GRAY)
        assert horizon_from_image(gray) is None
    assert horizon_from_image(np.full((120, 160), 77, np.uint8)) is None


def test_image_horizon_refuses_texture_above_a_smooth_region():
    # Well separated, but the smooth side is below: not a sky over ground.
    assert horizon_from_image(sky_over_ground(inverted=True)) is None


def test_image_horizon_rejects_a_colour_image():
    with pytest.raises(ValueError, match="2-D gray image"):
        horizon_from_image(np.zeros((48, 64, 3), np.uint8))


CAMERA = Camera.from_fov(640, 480, 50.0, 15.0)


def test_attitude_horizon_of_level_flight_is_the_row_of_the_principal_point():
    found = horizon_from_attitude(CAMERA, level_ownship(yaw=1.234))
    assert found.source == "attitude"
    for x in (0.0, 320.0, 640.0):
        assert found.row_at(x) == pytest.approx(CAMERA.cy, abs=1e-9)
    a, b, c = found.line
    assert a * 320 + b * 10 + c > 0  # the top of the image is sky


def test_attitude_horizon_moves_down_by_f_tan_pitch_when_the_nose_is_up():
    pitch = math.radians(5.0)
    found = horizon_from_attitude(CAMERA, level_ownship(pitch=pitch))
    assert found.row_at(CAMERA.cx) == pytest.approx(CAMERA.cy + CAMERA.fy * math.tan(pitch))


def test_attitude_horizon_tilts_up_on_the_right_in_a_right_bank():
    roll = math.radians(20.0)
    found = horizon_from_attitude(CAMERA, level_ownship(roll=roll))
    # Through the principal point, slope dy/dx = -tan(roll): the right side is higher.
    assert found.row_at(CAMERA.cx) == pytest.approx(CAMERA.cy)
    assert found.row_at(CAMERA.cx + 100) == pytest.approx(CAMERA.cy - 100 * math.tan(roll))


def test_camera_to_world_axes():
    rotation = camera_to_world((0.0, 0.0, 0.0))
    np.testing.assert_allclose(rotation @ [0, 0, 1], [1, 0, 0], atol=1e-12)  # forward = +x
    np.testing.assert_allclose(rotation @ [0, 1, 0], [0, 0, -1], atol=1e-12)  # down = -z
    np.testing.assert_allclose(rotation @ [1, 0, 0], [0, -1, 0], atol=1e-12)  # right = -y
    nose_up = camera_to_world((0.0, math.radians(10), 0.0)) @ [0, 0, 1]
    assert nose_up[2] == pytest.approx(math.sin(math.radians(10)))
    right_wing_down = camera_to_world((math.radians(10), 0.0, 0.0)) @ [1, 0, 0]
    assert right_wing_down[2] == pytest.approx(-math.sin(math.radians(10)))
    heading_y = camera_to_world((0.0, 0.0, math.pi / 2)) @ [0, 0, 1]
    np.testing.assert_allclose(heading_y, [0, 1, 0], atol=1e-12)


def test_mask_is_exact_on_pixel_centres():
    horizon = Horizon((0.0, -1.0, 100.0), 1.0, "attitude")  # y = 100, sky above
    mask = below_horizon_mask((240, 320), horizon, margin_px=0.0)
    assert mask.dtype == np.uint8
    assert (mask[:100] == 0).all() and (mask[100:] == 255).all()  # centre 100.5 > 100
    mask = below_horizon_mask((240, 320), horizon, margin_px=6.0)
    assert (mask[:106] == 0).all() and (mask[106:] == 255).all()
    assert (below_horizon_mask((24, 32), None) == 255).all()


def test_estimate_horizon_sources():
    texture_only = cv2.cvtColor(
        next(
            SyntheticSequence(
                "t", SyntheticSequenceParams(width=640, height=480, n_frames=1), seed=0
            ).frames()
        ).image,
        cv2.COLOR_BGR2GRAY,
    )
    own = level_ownship()
    assert estimate_horizon(texture_only, CAMERA, own).source == "attitude"  # auto falls back
    assert estimate_horizon(texture_only, CAMERA, None) is None
    assert estimate_horizon(texture_only, CAMERA, own, HorizonParams(source="image")) is None
    assert estimate_horizon(texture_only, CAMERA, own, HorizonParams(source="none")) is None
    skyline = sky_over_ground()
    assert estimate_horizon(skyline, CAMERA, own).source == "image"
    assert estimate_horizon(skyline, CAMERA, own, HorizonParams(source="attitude")).source == (
        "attitude"
    )
    assert estimate_horizon(skyline, CAMERA, None, HorizonParams(source="attitude")) is None


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("source", "sky"),
        ("analysis_width", 8),
        ("refine_width", 5000),
        ("max_roll_deg", 90.0),
        ("roll_step_deg", 0.0),
        ("min_separation", 1.5),
        ("min_fraction", 0.5),
        ("margin_px", -1.0),
    ],
)
def test_params_name_the_bad_field(field, value):
    with pytest.raises(ValueError, match=rf"HorizonParams\.{field}: must be"):
        HorizonParams(**{field: value})
