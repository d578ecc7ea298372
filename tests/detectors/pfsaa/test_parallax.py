import re

import cv2
import numpy as np
import pytest

from detectors.pfsaa.candidates import (
    CandidateParams,
    Candidates,
    extract_candidates,
    robust_threshold,
)
from detectors.pfsaa.parallax import ParallaxParams, explained_by_parallax, ring_shift

PARAMS = ParallaxParams()


def _texture(shape, seed=0, sigma=2.0, spread=40.0):
    rng = np.random.default_rng(seed)
    tex = rng.normal(128.0, spread, shape).astype(np.float32)
    return cv2.GaussianBlur(tex, (0, 0), sigma)


def _moved(image, d):
    """``out(x) = image(x - d)``: the content moved by ``d`` px."""
    m = np.array([[1.0, 0.0, d[0]], [0.0, 1.0, d[1]]])
    shape = (image.shape[1], image.shape[0])
    return cv2.warpAffine(image, m, shape, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def _ring_shift(previous, current, inner):
    """`ring_shift` over the whole patch minus ``inner``, gradients as the detector
    computes them."""
    gx = cv2.Sobel(previous, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(previous, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    h, w = previous.shape
    ring = np.ones((h, w), np.float32)
    ring[inner] = 0
    return ring_shift(gx, gy, previous, current, (0, 0, w, h), ring, PARAMS)


INNER = (slice(30, 50), slice(30, 50))


@pytest.mark.parametrize("d", [(1.3, -0.7), (3.0, 2.0), (-0.4, 0.25)])
def test_ring_shift_recovers_a_known_translation(d):
    tex = _texture((80, 80))
    # Whatever the inner part holds (here something moving the other way), the
    # ring alone decides.
    current = _moved(tex, d)
    current[INNER] = _moved(tex, (-d[0], -d[1]))[INNER]
    np.testing.assert_allclose(_ring_shift(tex, current, INNER), d, atol=0.05)


def test_ring_shift_estimates_only_the_normal_component_of_an_edge():
    # A vertical edge: its horizontal motion is measurable, its vertical motion is
    # not (the aperture problem), so that component is 0 rather than noise.
    x = np.arange(80, dtype=np.float32)
    edge = cv2.GaussianBlur(np.tile(np.clip((x - 40) * 20, 0, 200), (80, 1)), (0, 0), 1.5)
    d = _ring_shift(edge, _moved(edge, (1.5, 1.0)), INNER)
    np.testing.assert_allclose(d, (1.5, 0.0), atol=0.02)


def test_ring_shift_is_zero_without_texture():
    rng = np.random.default_rng(1)
    flat = np.full((80, 80), 150, np.float32) + rng.normal(0, 1.5, (80, 80)).astype(np.float32)
    noisy = flat + rng.normal(0, 1.5, (80, 80)).astype(np.float32)
    np.testing.assert_array_equal(_ring_shift(flat, noisy, INNER), (0.0, 0.0))


def test_ring_shift_is_clipped_to_max_shift():
    tex = _texture((80, 80), sigma=4.0)
    d = _ring_shift(tex, _moved(tex, (7.0, 0.0)), INNER)
    assert np.hypot(*d) <= PARAMS.max_shift_px + 1e-9


def _puffs(shape, centres, d=(0.0, 0.0)):
    """Soft bright cloud puffs (Gaussian, sigma 7 px) on a sky of 150, moved by ``d``."""
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float32) + 0.5
    image = np.full(shape, 150.0, np.float32)
    for cx, cy in centres:
        r2 = (cols - cx - d[0]) ** 2 + (rows - cy - d[1]) ** 2
        image += 80.0 * np.exp(-r2 / (2 * 7.0**2))
    return image


def _scene():
    """Cloud puffs moving by (1.5, 0.5) px against the registered background (the
    parallax of a cloud off the registered plane), a dark target in the clear sky
    moving by (3, 0), and one in front of a puff moving by (-3, 1)."""
    rng = np.random.default_rng(2)
    shape = (200, 240)
    puffs = [(40.0, 40.0), (110.0, 60.0), (190.0, 35.0)]
    previous, current = _puffs(shape, puffs), _puffs(shape, puffs, (1.5, 0.5))
    previous[148:154, 60:70] = 40.0  # the target in the sky, then moved by (3, 0)
    current[148:154, 63:73] = 40.0
    previous[57:63, 105:115] = 40.0  # the target in front of a puff, moved by (-3, 1)
    current[58:64, 102:112] = 40.0
    noise = rng.normal(0, 1.0, (2, *shape)).astype(np.float32)
    return tuple(
        np.clip(im + n, 0, 255).astype(np.uint8) for im, n in zip((previous, current), noise)
    )


def test_residue_that_moves_with_its_background_is_parallax_and_targets_are_not():
    previous, current = _scene()
    params = CandidateParams(merge_px=2)
    diff = cv2.absdiff(previous, current)
    candidates = extract_candidates(diff, params)
    threshold = robust_threshold(diff, params)
    found = explained_by_parallax(previous, current, candidates, threshold)
    x, y = candidates.centres.T
    # The sky target's leading and trailing edges are two candidates (merge_px 2):
    # the ring of each holds the other and the target's body, which must not count
    # as its background.
    sky_target = (np.abs(x - 66.5) < 7) & (np.abs(y - 151) < 4)
    cloud_target = (np.abs(x - 108.5) < 6) & (np.abs(y - 60.5) < 4)
    assert sky_target.sum() == 2 and cloud_target.sum() == 1
    residue = ~sky_target & ~cloud_target
    assert residue.sum() >= 2  # the puffs' edges
    assert not found.parallax[sky_target | cloud_target].any()
    assert found.parallax[residue].all()
    # The local motion of the residue is the puffs'.
    np.testing.assert_allclose(
        found.shift[residue], np.tile((1.5, 0.5), (residue.sum(), 1)), atol=0.25
    )
    assert np.abs(found.shift[sky_target, 0]).max() < PARAMS.min_shift_px


def test_small_local_motion_is_not_parallax():
    # A target that only grows in front of a background moving by 0.3 px (below
    # min_shift_px) is never dropped, however well the shift explains it.
    tex = _texture((120, 120), seed=4, spread=60.0)
    previous = np.clip(tex, 0, 255).astype(np.uint8)
    current = np.clip(_moved(tex, (0.3, 0.0)), 0, 255).astype(np.uint8)
    boxes = np.array([[50.0, 50.0, 70.0, 70.0]])
    found = explained_by_parallax(
        previous, current, Candidates(boxes[:, :2] + 10, boxes, [1.0]), 1.0
    )
    assert found.shift[0, 0] == pytest.approx(0.3, abs=0.05)
    assert not found.parallax[0]


def test_no_candidates_and_bad_input():
    image = np.zeros((20, 30), np.uint8)
    found = explained_by_parallax(image, image, Candidates.empty(), 12.0)
    assert found.parallax.shape == (0,) and found.shift.shape == (0, 2)
    with pytest.raises(ValueError, match="one shape"):
        explained_by_parallax(image, np.zeros((20, 31), np.uint8), Candidates.empty(), 12.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("ring_px", 1),
        ("gap_px", -1),
        ("min_texture", 0.0),
        ("min_shift_px", -0.1),
        ("max_shift_px", 0.5),
        ("explained_fraction", 1.0),
        ("iterations", 0),
        ("max_tested", 0),
    ],
)
def test_params_are_checked(field, value):
    with pytest.raises(
        ValueError, match=rf"ParallaxParams\.{field}: must be .*, got {re.escape(repr(value))}$"
    ):
        ParallaxParams(**{field: value})
