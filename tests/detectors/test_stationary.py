"""The stationary-feature stage on synthetic frames with known motion."""

import cv2
import numpy as np
import pytest

from detectors.stationary import StationaryFilter, StationaryParams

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
