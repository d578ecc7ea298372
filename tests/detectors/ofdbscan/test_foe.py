"""The FOE stage on vector sets with a known focus of expansion."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from detectors.ofdbscan import OFDBSCANDetector
from detectors.ofdbscan.foe import FocusOfExpansion, FOELineModel, FOEParams, estimate_foe
from detectors.ofdbscan.vectors import deviation_angles
from tests.detectors.ofdbscan.fields import expansion_vectors, grid_points, perturb

W, H = 640, 480
METHODS = ["quadrants", "lstsq", "ransac"]


def _estimate(vectors, method="quadrants", seed=0, **kw):
    return estimate_foe(vectors, W, H, FOEParams(method=method, **kw), np.random.default_rng(seed))


@pytest.mark.parametrize("method", METHODS)
def test_pure_expansion_is_found_exactly(method):
    foe, reason = _estimate(expansion_vectors((200.3, 151.7), W, H), method)
    assert reason == ""
    np.testing.assert_allclose(foe.point, (200.3, 151.7), atol=1e-6)
    assert foe.h[2] > 0  # expansion: the flow points away from the point
    assert foe.inlier_fraction == 1.0
    assert foe.method == method


@given(
    fx=st.floats(-W, 2 * W),
    fy=st.floats(-H, 2 * H),
    rate=st.floats(0.002, 0.05) | st.floats(-0.05, -0.002),
)
@settings(max_examples=40, deadline=None)
def test_any_noise_free_expansion_or_contraction_is_found(fx, fy, rate):
    vectors = expansion_vectors((fx, fy), W, H, rate=rate, step=32)
    foe, _ = _estimate(vectors)
    np.testing.assert_allclose(foe.point, (fx, fy), atol=1e-6 * (1 + abs(fx) + abs(fy)))
    assert np.sign(foe.h[2]) == np.sign(rate)  # contraction: W < 0
    assert deviation_angles(vectors, foe.array).max() < 1e-6  # everything conforms


@pytest.mark.parametrize("method", ["quadrants", "ransac"])
def test_noisy_expansion_with_outliers_within_two_pixels(method):
    rng = np.random.default_rng(5)
    truth = (371.0, 208.0)
    vectors = perturb(expansion_vectors(truth, W, H), rng, angle_sigma_deg=3.0, outliers=0.2)
    foe, _ = _estimate(vectors, method)
    assert np.hypot(*(np.subtract(foe.point, truth))) < 2.0


def test_ransac_finds_the_foe_where_the_papers_average_breaks_down():
    """40 % random vectors: the quadrant average is pulled off, skimage's RANSAC
    (`FOELineModel`) is not."""
    rng = np.random.default_rng(7)
    truth = (250.0, 300.0)
    vectors = perturb(expansion_vectors(truth, W, H), rng, angle_sigma_deg=2.5, outliers=0.4)
    ransac, reason = _estimate(vectors, "ransac")
    quadrants, _ = _estimate(vectors, "quadrants")
    assert reason == ""
    assert np.hypot(*np.subtract(ransac.point, truth)) < 2.0
    assert np.hypot(*np.subtract(quadrants.point, truth)) > 5.0
    assert 0.5 < ransac.inlier_fraction < 0.7  # the 60 % radial vectors, within 5 degrees


def test_line_model_hand_worked():
    # Lines through (1, 0) along (1, 0) and through (0, 2) along (0, 1) meet at the origin.
    points = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 3.0], [1.0, 1.0]])
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.0, 1.0]])
    normals = np.column_stack([-directions[:, 1], directions[:, 0]])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    lines = np.column_stack([normals, -(normals * points).sum(axis=1)])
    model = FOELineModel.from_estimate(lines[:2], points[:2])
    np.testing.assert_allclose(model.e / model.e[2], (0.0, 0.0, 1.0), atol=1e-12)
    # Radial (3, 3) along (1, 1): 0; (1, 1) along (0, 1): 45 degrees off the radial.
    np.testing.assert_allclose(
        model.residuals(lines, points), [0.0, 0.0, 0.0, np.sqrt(0.5)], atol=1e-12
    )
    assert FOELineModel.from_estimate(lines[[0, 0]], points[[0, 0]]) is None  # one line


def test_robust_average_beats_plain_least_squares_under_outliers():
    rng = np.random.default_rng(6)
    truth = (300.0, 260.0)
    vectors = perturb(expansion_vectors(truth, W, H), rng, angle_sigma_deg=2.0, outliers=0.2)
    quadrants, _ = _estimate(vectors, "quadrants")
    lstsq, _ = _estimate(vectors, "lstsq")
    err_q = np.hypot(*np.subtract(quadrants.point, truth))
    err_l = np.hypot(*np.subtract(lstsq.point, truth))
    assert err_q < 2.0 < err_l


@pytest.mark.parametrize("method", METHODS)
def test_pure_translation_puts_the_foe_at_infinity_in_the_flow_direction(method):
    points = grid_points(W, H, 16)
    vectors = np.column_stack([points, np.tile([3.0, -1.0], (len(points), 1))])
    foe, _ = _estimate(vectors, method)
    assert foe.point is None
    np.testing.assert_allclose(foe.direction, np.array([3.0, -1.0]) / np.sqrt(10), atol=1e-9)
    assert deviation_angles(vectors, foe.array).max() < 1e-9


def test_noisy_translation_gives_a_far_foe_with_the_right_direction():
    rng = np.random.default_rng(2)
    points = grid_points(W, H, 16)
    vectors = perturb(
        np.column_stack([points, np.tile([-2.0, 0.0], (len(points), 1))]), rng, 2.0, 0.0
    )
    foe, _ = _estimate(vectors)
    assert foe.point is None or np.hypot(*foe.point) > 10 * np.hypot(W, H)
    assert np.degrees(np.arccos(np.dot(foe.direction, (-1.0, 0.0)))) < 2.0
    # The background conforms: almost no vector deviates by more than 30 degrees.
    assert np.mean(deviation_angles(vectors, foe.array) > np.radians(30)) < 0.01


def test_still_camera_has_no_foe():
    # Only a small patch moves among 1200 textured cells: no ego-motion.
    points = grid_points(64, 48, 8) + np.array([300.0, 200.0])
    vectors = np.column_stack([points, np.tile([-3.0, 0.0], (len(points), 1))])
    foe, reason = estimate_foe(
        vectors, W, H, FOEParams(), np.random.default_rng(0), n_textured=1200
    )
    assert foe is None
    assert reason.startswith("no ego-motion: 48 of 1200 textured cells move")


def test_too_few_vectors_and_one_quadrant_have_no_foe():
    few = expansion_vectors((320, 240), W, H, step=8)[:10]
    assert _estimate(few) == (None, "fewer than 16 moving vectors (10)")
    points = grid_points(200, 200, 10)  # all in the top-left quadrant
    vectors = np.column_stack([points, 0.01 * (points - 50)])
    foe, reason = _estimate(vectors)
    assert foe is None and reason == "all moving vectors lie in one quadrant"


def test_zero_length_vectors_are_ignored():
    vectors = expansion_vectors((312.0, 232.0), W, H, step=16)  # one lies on the FOE
    vectors[:5, 2:] = 0.0
    foe, _ = _estimate(vectors)
    np.testing.assert_allclose(foe.point, (312.0, 232.0), atol=1e-6)
    assert foe.n_vectors == len(vectors) - 5 - 1


def test_same_seed_same_estimate():
    rng = np.random.default_rng(1)
    vectors = perturb(expansion_vectors((310, 250), W, H), rng, 3.0, 0.1)
    assert _estimate(vectors, seed=3) == _estimate(vectors, seed=3)


def test_ransac_without_consensus_gives_no_foe():
    rng = np.random.default_rng(3)
    points = grid_points(W, H, 16)
    theta = rng.uniform(0, 2 * np.pi, len(points))
    vectors = np.column_stack([points, np.cos(theta), np.sin(theta)])
    foe, reason = _estimate(vectors, "ransac")
    assert foe is None and reason.startswith("RANSAC consensus")


def test_focus_of_expansion_accessors():
    finite = FocusOfExpansion((0.6, 0.8, 0.002), "quadrants", 10, 10, 1.0)
    assert finite.point == pytest.approx((300.0, 400.0))
    at_infinity = FocusOfExpansion((-0.6, -0.8, 0.0), "quadrants", 10, 10, 1.0)
    assert at_infinity.point is None
    assert at_infinity.direction == pytest.approx((0.6, 0.8))


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        (
            "method",
            "hough",
            r"FOEParams\.method: must be one of 'quadrants', 'lstsq', 'ransac', got 'hough'$",
        ),
        (
            "pairs_per_quadrant_pair",
            0,
            r"FOEParams\.pairs_per_quadrant_pair: must be an integer >= 1, got 0$",
        ),
        ("min_vectors", 1, r"FOEParams\.min_vectors: must be an integer >= 2, got 1$"),
        ("outlier_factor", 0.0, r"FOEParams\.outlier_factor: must be > 0, got 0\.0$"),
        (
            "ransac_threshold_deg",
            90.0,
            r"FOEParams\.ransac_threshold_deg: must be in \(0, 90\), got 90\.0$",
        ),
        (
            "min_moving_fraction",
            1.5,
            r"FOEParams\.min_moving_fraction: must be in \[0, 1\], got 1\.5$",
        ),
        ("smoothing_s", -1.0, r"FOEParams\.smoothing_s: must be a finite number >= 0, got -1\.0$"),
        (
            "smoothing_s",
            float("nan"),
            r"FOEParams\.smoothing_s: must be a finite number >= 0, got nan$",
        ),
        (
            "smoothing_s",
            float("inf"),
            r"FOEParams\.smoothing_s: must be a finite number >= 0, got inf$",
        ),
    ],
)
def test_bad_params_are_refused_naming_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        FOEParams(**{field: value})


def test_bad_vector_array_is_refused():
    with pytest.raises(ValueError, match=r"\(N, 4\) array"):
        _estimate(np.zeros((5, 3)))


def test_farneback_flow_of_the_synthetic_dataset_finds_its_foe():
    """The whole front end (CMO, Farneback, grid, FOE) on an expanding texture.

    `SyntheticSequence` zooms about ``foe * size`` = (320, 216) in the project's
    pixel coordinates.
    """
    seq = SyntheticSequence(
        "foe", SyntheticSequenceParams(width=W, height=H, n_frames=8, zoom_per_frame=0.01), seed=1
    )
    detector = OFDBSCANDetector()
    detector.reset(seq.camera)
    errors = []
    for frame in seq.frames():
        explanation = detector.explain(frame)
        if frame.index > 0:
            errors.append(np.hypot(explanation.foe[0] - 320.0, explanation.foe[1] - 216.0))
    assert np.median(errors) < 1.0 and max(errors) < 2.5, errors


def test_large_vector_sets_are_subsampled_without_changing_an_exact_answer():
    vectors = expansion_vectors((701.0, 301.0), 1280, 720)  # 14400 vectors
    foe, _ = estimate_foe(vectors, 1280, 720, FOEParams(), np.random.default_rng(0))
    np.testing.assert_allclose(foe.point, (701.0, 301.0), atol=1e-6)
    assert foe.n_vectors == 14400
    with pytest.raises(
        ValueError, match=r"FOEParams\.max_vectors: must be >= min_vectors = 16, got 10$"
    ):
        FOEParams(max_vectors=10)
