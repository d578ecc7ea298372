import cv2
import numpy as np
import pytest

from detectors.registration import RegistrationParams, estimate_homography, warp_previous
from plumbing.params import ParamError


def _texture(h=240, w=320, seed=0):
    rng = np.random.default_rng(seed)
    img = rng.normal(128, 60, (h, w)).astype(np.float32)
    img = cv2.GaussianBlur(img, (0, 0), 2.0)
    return cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def test_recovers_a_known_homography():
    previous = _texture()
    # Small rotation + zoom + shift + a little perspective: the kind of
    # frame-to-frame motion a flying camera sees.
    angle = np.deg2rad(1.0)
    h_true = np.array(
        [
            [1.01 * np.cos(angle), -np.sin(angle), 3.0],
            [np.sin(angle), 1.01 * np.cos(angle), -2.0],
            [1e-5, -2e-5, 1.0],
        ]
    )
    current = cv2.warpPerspective(previous, h_true, (320, 240), borderMode=cv2.BORDER_REFLECT)
    result = estimate_homography(previous, current)
    assert result.homography is not None and result.n_inliers >= 50
    # Compare where the two homographies send the interior of the image.
    pts = np.array([[x, y] for x in (60, 160, 260) for y in (50, 120, 190)], np.float64)
    mapped_true = cv2.perspectiveTransform(pts[None], h_true)[0]
    mapped = cv2.perspectiveTransform(pts[None], result.homography)[0]
    assert np.abs(mapped - mapped_true).max() < 0.25
    registered = warp_previous(previous, result.homography)
    interior = (slice(30, 210), slice(30, 290))
    assert np.abs(registered[interior].astype(int) - current[interior]).mean() < 3.0


def test_featureless_frames_give_no_homography():
    flat = np.full((120, 160), 90, np.uint8)
    result = estimate_homography(flat, flat)
    assert result.homography is None and result.n_inliers == 0


def test_mask_restricts_where_features_are_taken():
    previous = _texture()
    mask = np.zeros_like(previous)
    mask[120:] = 255  # below the "horizon" only
    shifted = np.roll(previous, 2, axis=1)
    result = estimate_homography(previous, shifted, mask=mask)
    assert result.homography is not None
    assert abs(result.homography[0, 2] - 2.0) < 0.2


@pytest.mark.parametrize(
    ("field", "value", "rule"),
    [
        ("max_corners", 0, "an integer >= 1"),
        ("quality_level", 1.0, "in (0, 1)"),
        ("lk_window", 2, "an integer >= 3"),
        ("ransac_threshold", 0.0, "a finite number > 0"),
        ("min_inliers", 3, "an integer >= 4"),
    ],
)
def test_bad_registration_params_name_field_rule_and_value(field, value, rule):
    # A homography needs 4 point pairs, hence min_inliers >= 4.
    with pytest.raises(ParamError) as caught:
        RegistrationParams(**{field: value})
    assert str(caught.value) == f"RegistrationParams.{field}: must be {rule}, got {value!r}"
