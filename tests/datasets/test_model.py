import math

import numpy as np
import pytest

from datasets.model import Camera, Frame, Ownship, validate_sequence_id


def test_camera_from_fov_matches_pinhole_geometry():
    cam = Camera.from_fov(640, 480, hfov_deg=50.0, fps=15.0)
    # The image's half width subtends half the field of view.
    assert math.degrees(2 * math.atan(320 / cam.fx)) == pytest.approx(50.0)
    assert (cam.cx, cam.cy, cam.fy) == (320.0, 240.0, cam.fx)
    assert cam.K[0, 0] == cam.fx and cam.K[2, 2] == 1.0
    assert cam.size == (640, 480) and cam.shape == (480, 640, 3)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"width": 0}, "width"),
        ({"height": -3}, "height"),
        ({"width": 64.5}, "width"),
        ({"fx": 0.0}, "fx"),
        ({"fps": float("nan")}, "fps"),
        ({"cx": float("inf")}, "cx"),
    ],
)
def test_camera_rejects_bad_fields_by_name(kwargs, field):
    base = {"width": 64, "height": 48, "fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0, "fps": 15.0}
    with pytest.raises(ValueError, match=rf"^Camera\.{field}: must be .*, got "):
        Camera(**{**base, **kwargs})


@pytest.mark.parametrize("fov", [0.0, 180.0, -5.0, 200.0])
def test_camera_field_of_view_outside_open_interval_is_refused(fov):
    with pytest.raises(ValueError, match=r"^Camera\.hfov_deg: must be in \(0, 180\) degrees, got "):
        Camera.from_fov(64, 48, fov, 15.0)


def test_frame_image_is_a_read_only_view():
    image = np.zeros((4, 5, 3), np.uint8)
    frame = Frame(0, 0.0, image)
    assert not frame.image.flags.writeable
    with pytest.raises(ValueError):
        frame.image[0, 0, 0] = 1
    image[0, 0, 0] = 7  # the caller's array stays writable
    assert frame.image[0, 0, 0] == 7


@pytest.mark.parametrize(
    "image",
    [np.zeros((4, 5), np.uint8), np.zeros((4, 5, 3), np.float32), np.zeros((4, 5, 4), np.uint8)],
)
def test_frame_rejects_images_that_are_not_bgr_uint8(image):
    with pytest.raises(ValueError, match="Frame 3: field 'image'"):
        Frame(3, 0.2, image)


def test_frame_rejects_negative_index_and_nan_time():
    img = np.zeros((2, 2, 3), np.uint8)
    with pytest.raises(ValueError, match=r"^Frame\.index: must be an integer >= 0, got -1$"):
        Frame(-1, 0.0, img)
    with pytest.raises(ValueError, match=r"^Frame\.t: must be a finite number, got nan$"):
        Frame(0, float("nan"), img)


def test_ownship_normalises_vectors_and_rejects_bad_ones():
    own = Ownship(1.0, np.array([1, 2, 3]), [55.6, 0, 0], (0, 0, 0.5))
    assert own.position == (1.0, 2.0, 3.0) and isinstance(own.velocity, tuple)
    with pytest.raises(
        ValueError, match=r"^Ownship\.velocity: must be 3 finite numbers, got \(1, 2\)$"
    ):
        Ownship(0.0, (0, 0, 0), (1, 2), (0, 0, 0))
    with pytest.raises(ValueError, match=r"^Ownship\.attitude: must be 3 finite numbers, got "):
        Ownship(0.0, (0, 0, 0), (0, 0, 0), (0, float("nan"), 0))


@pytest.mark.parametrize("bad", ["", "a/b", "with space", "../x", 3])
def test_sequence_ids_must_be_safe_file_names(bad):
    with pytest.raises(ValueError, match="sequence id"):
        validate_sequence_id(bad)
    assert validate_sequence_id("ocean_clear-head-on.same") == "ocean_clear-head-on.same"
