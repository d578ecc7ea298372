"""The vector grid and the conformance test, on hand-worked cases."""

import numpy as np
import pytest

from detectors.ofdbscan.vectors import (
    VectorParams,
    deviation_angles,
    make_grid,
    residual_flow,
    sample_vectors,
)
from tests.detectors.ofdbscan.fields import expansion_flow


def test_grid_cells_cover_the_image_with_centres_in_corner_coordinates():
    grid = make_grid(640, 480, 8)
    assert (grid.nx, grid.ny) == (80, 60) and grid.cell == (8.0, 8.0)
    assert (grid.x[0], grid.y[0]) == (4.0, 4.0)
    assert (grid.x[-1], grid.y[-1]) == (636.0, 476.0)
    odd = make_grid(100, 30, 8)  # 100 / 8 = 12.5 -> 12 cells of 8.33 px
    assert odd.nx == 12 and odd.cell[0] == pytest.approx(100 / 12)


def test_constant_flow_gives_the_same_vector_in_every_cell():
    flow = np.tile(np.float32([1.5, -0.5]), (48, 64, 1))
    cmo = np.full((48, 64), 50, np.uint8)
    vectors, n_textured = sample_vectors(flow, cmo, make_grid(64, 48, 8), VectorParams())
    assert vectors.shape == (48, 4) and n_textured == 48
    np.testing.assert_allclose(vectors[:, 2:], np.tile([1.5, -0.5], (48, 1)), rtol=1e-6)


def test_the_cell_mean_of_a_linear_field_is_its_value_at_the_cell_centre():
    flow = expansion_flow((20.0, 10.0), 64, 48, rate=0.1)
    cmo = np.full((48, 64), 50, np.uint8)
    vectors, _ = sample_vectors(flow, cmo, make_grid(64, 48, 8), VectorParams(min_magnitude=0.0))
    expected = 0.1 * (vectors[:, :2] - (20.0, 10.0))
    np.testing.assert_allclose(vectors[:, 2:], expected, atol=1e-5)


def test_downscaled_flow_is_mapped_to_full_resolution_pixels():
    half = np.tile(np.float32([1.0, 0.5]), (24, 32, 1))  # flow of a half-size pair
    cmo = np.full((48, 64), 50, np.uint8)
    vectors, _ = sample_vectors(half, cmo, make_grid(64, 48, 8), VectorParams())
    np.testing.assert_allclose(vectors[:, 2:], np.tile([2.0, 1.0], (48, 1)), rtol=1e-6)


def test_untextured_and_slow_cells_give_no_vector():
    flow = np.tile(np.float32([1.0, 0.0]), (48, 64, 1))
    flow[:, 48:] = 0.05  # right quarter too slow (0.07 px < 0.1)
    cmo = np.full((48, 64), 50, np.uint8)
    cmo[:, :16] = 0  # left quarter without texture (the clear sky)
    params = VectorParams(min_texture=1.0)  # the texture test (off by default)
    vectors, n_textured = sample_vectors(flow, cmo, make_grid(64, 48, 8), params)
    assert n_textured == 6 * 6
    assert vectors.shape == (6 * 4, 4)
    assert vectors[:, 0].min() > 16 and vectors[:, 0].max() < 48
    # Without it (the default, as the paper) the flat cells give vectors too.
    vectors, n_textured = sample_vectors(flow, cmo, make_grid(64, 48, 8), VectorParams())
    assert n_textured == 6 * 8 and vectors.shape == (6 * 6, 4)


def test_deviation_angles_hand_worked():
    foe = np.array([100.0, 100.0, 1.0])  # expansion about (100, 100)
    vectors = np.array(
        [
            [200.0, 100.0, 1.0, 0.0],  # away from the FOE: 0
            [200.0, 100.0, 0.0, 1.0],  # across: 90 degrees
            [200.0, 100.0, -1.0, 0.0],  # towards: 180 degrees
            [200.0, 200.0, 0.0, 1.0],  # 45 degrees off the diagonal
            [100.0, 100.0, 3.0, 0.0],  # on the FOE: undefined, taken as conforming
        ]
    )
    np.testing.assert_allclose(
        np.degrees(deviation_angles(vectors, foe)), [0, 90, 180, 45, 0], atol=1e-9
    )
    contraction = -foe  # flow towards (100, 100)
    assert np.degrees(deviation_angles(vectors[:1], contraction))[0] == pytest.approx(180)
    translation = np.array([-1.0, 0.0, 0.0])  # FOE at infinity: flow along +x everywhere
    np.testing.assert_allclose(
        np.degrees(deviation_angles(vectors, translation)), [0, 90, 180, 90, 0], atol=1e-9
    )
    np.testing.assert_array_equal(deviation_angles(vectors, None), np.pi)


def test_residual_flow_hand_worked():
    foe = np.array([100.0, 100.0, 1.0])
    vectors = np.array([[200.0, 100.0, 3.0, 4.0], [200.0, 100.0, -3.0, 4.0]])
    # (3, 4) keeps 4 across the radial direction; (-3, 4) goes backwards: all of it.
    np.testing.assert_allclose(residual_flow(vectors, foe), [4.0, 5.0])
    np.testing.assert_allclose(residual_flow(vectors, None), [5.0, 5.0])


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("grid_step", 0, r"VectorParams\.grid_step: must be an integer >= 1, got 0$"),
        ("min_magnitude", -1.0, r"VectorParams\.min_magnitude: must be >= 0, got -1\.0$"),
        ("min_texture", -1.0, r"VectorParams\.min_texture: must be >= 0, got -1\.0$"),
        (
            "max_deviation_deg",
            180.0,
            r"VectorParams\.max_deviation_deg: must be in \(0, 180\), got 180\.0$",
        ),
        (
            "min_candidate_magnitude",
            0.05,
            r"VectorParams\.min_candidate_magnitude: must be >= min_magnitude = 0\.1, got 0\.05$",
        ),
    ],
)
def test_bad_params_are_refused_naming_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        VectorParams(**{field: value})
