"""The shared horizon stage against the simulator's exact horizon, and the ridge estimate
on a synthetic hazy horizon."""

import math

import cv2
import numpy as np
import pytest

from datasets.model import Camera
from datasets.sim import SimParams, SimSequence
from detectors.horizon import (
    Horizon,
    HorizonParams,
    horizon_from_attitude,
    horizon_from_image,
    horizon_from_rotation,
    line_errors,
)
from plumbing.params import make_params

RIDGE = HorizonParams(image_method="ridge")


def hazy_horizon(height=480, width=640, row=240.0, roll_deg=0.0, seed=0):
    """A sky brightening down to a ridge on the line ``y = row + tan(-roll)(x - W/2)``,
    and below it a surface whose haze fades over 80 px into texture: the simulator's
    look, with the true line known."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:height, 0:width] + 0.5
    d = yy - (row - math.tan(math.radians(roll_deg)) * (xx - width / 2))  # > 0 below
    texture = cv2.GaussianBlur(rng.normal(0, 150, (height, width)).astype(np.float32), (0, 0), 2)
    sky = 220.0 + 0.3 * np.minimum(d, 0)
    haze = np.exp(-np.maximum(d, 0) / 80.0)
    surface = 220.0 - 1.2 * np.maximum(d, 0) * haze + (1 - haze) * (texture - 40)
    image = np.where(d < 0, sky, surface) + rng.normal(0, 1.0, d.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def test_line_errors_hand_worked():
    level = Horizon((0.0, -1.0, 240.0), 1.0, "attitude")  # y = 240, sky above
    higher = Horizon((0.0, -1.0, 230.0), 1.0, "image")
    assert line_errors(higher, level, 640, 480) == pytest.approx((0.0, 10.0))
    assert line_errors(level, higher, 640, 480) == pytest.approx((0.0, -10.0))
    s = math.tan(math.radians(3.0))
    tilted = Horizon(tuple(np.array([s, -1.0, 240.0 - s * 320]) / math.hypot(s, 1)), 1.0, "x")
    angle, offset = line_errors(tilted, level, 640, 480)
    assert angle == pytest.approx(3.0) and offset == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("roll_deg", [0.0, -8.0, 12.0])
def test_ridge_finds_a_hazy_horizon_that_the_otsu_split_misses(roll_deg):
    image = hazy_horizon(roll_deg=roll_deg)
    s = math.tan(math.radians(-roll_deg))
    truth = Horizon(tuple(np.array([s, -1.0, 240.0 - s * 320]) / math.hypot(s, 1)), 1.0, "t")
    ridge = horizon_from_image(image, RIDGE)
    angle, offset = line_errors(ridge, truth, 640, 480)
    assert angle <= 1.01 and abs(offset) <= 5.0
    otsu = horizon_from_image(image)
    assert otsu is None or abs(line_errors(otsu, truth, 640, 480)[1]) > 15.0


def test_ridge_params_name_the_bad_field():
    for field, value in (
        ("image_method", "hough"),
        ("ridge_half_width_px", 0.0),
        ("ridge_search_px", -1.0),
        ("min_ridge", -0.1),
    ):
        with pytest.raises(ValueError, match=field):
            HorizonParams(**{field: value})


ENVIRONMENTS = [("ocean", "no"), ("ocean", "yes"), ("mountains", "no"), ("mountains", "yes")]


@pytest.mark.parametrize(("environment", "clouds"), ENVIRONMENTS)
def test_attitude_horizon_is_exact_on_simulator_frames_with_airframe_jitter(environment, clouds):
    params = make_params(
        SimParams,
        {
            "profile": "quick",
            "attitude_jitter": {"airframe_deg_rms": 2.0, "vibration_deg_rms": 0.5},
        },
        "test",
    )
    seq = SimSequence(params, environment, clouds, "crossing", "same", seed=1)
    camera = seq.camera
    worst = (0.0, 0.0)
    tilted = 0.0
    for k in range(0, seq.n_frames, 5):
        truth = horizon_from_rotation(camera, seq.pose(k).r_wc)
        angle, offset = line_errors(
            horizon_from_attitude(camera, seq.ownship(k)), truth, camera.width, camera.height
        )
        worst = (max(worst[0], angle), max(worst[1], abs(offset)))
        level = Horizon((0.0, -1.0, camera.cy), 1.0, "level")
        tilted = max(tilted, line_errors(truth, level, camera.width, camera.height)[0])
    assert worst[0] < 1e-9 and worst[1] < 1e-6
    assert tilted > 0.5  # the jitter really tilts the horizon


#: Seed-1 frames, paper profile (640x480): bounds on the ridge estimate's error
#: (README: seed 1 measured 5 px, 15 px and 50 px; ocean with clouds: no line).
RIDGE_BOUNDS = {("ocean", "no"): 10.0, ("mountains", "no"): 25.0, ("mountains", "yes"): 60.0}


@pytest.mark.parametrize(("environment", "clouds"), ENVIRONMENTS)
def test_image_horizon_on_simulator_frames(environment, clouds):
    seq = SimSequence(SimParams(), environment, clouds, "none", "same", seed=1)
    camera: Camera = seq.camera
    frame = seq.render(60)
    gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
    truth = horizon_from_rotation(camera, seq.pose(60).r_wc)
    found = horizon_from_image(gray, RIDGE)
    if (environment, clouds) == ("ocean", "yes"):
        assert found is None  # clouds down to the horizon: no confident line
        return
    angle, offset = line_errors(found, truth, camera.width, camera.height)
    assert angle <= 1.5
    assert abs(offset) <= RIDGE_BOUNDS[(environment, clouds)]
    otsu = horizon_from_image(gray)
    # The Otsu split lies in the haze band, below the true line; the ridge above it.
    assert line_errors(otsu, truth, camera.width, camera.height)[1] < offset
