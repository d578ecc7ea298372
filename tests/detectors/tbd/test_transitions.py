import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from detectors.tbd.transitions import (
    filter_bank_patches,
    sector_patch,
    translate,
    velocity_filters,
)


def test_a_rightward_sector_without_floor_allows_only_rightward_moves_and_staying():
    patch = sector_patch(2, 0.0, math.pi / 4, 0.0)
    # Offsets (dx, dy) with dx >= |dy| (boundaries included) and (0, 0): 9 of 25.
    allowed = {(dx, dy) for dx in range(-2, 3) for dy in range(-2, 3) if dx >= abs(dy)}
    for (iy, ix), value in np.ndenumerate(patch):
        dx, dy = ix - 2, iy - 2
        assert (value > 0) == ((dx, dy) in allowed), (dx, dy)
    assert np.allclose(patch[patch > 0], 1 / 9)


def test_downward_is_positive_y_the_image_convention():
    patch = sector_patch(1, math.pi / 2, math.pi / 4, 0.0)
    assert patch[2, 1] > 0 and patch[0, 1] == 0  # row 2 is dy = +1: down


def test_floor_and_spread_weights():
    patch = sector_patch(2, 0.0, math.pi / 4, 0.5, spread=1.0)
    # Weights before normalisation: in-sector 1, out 0.5, times exp(-ring^2 / 2)
    # with ring = max(|dx|, |dy|).
    raw = np.empty((5, 5))
    for iy in range(5):
        for ix in range(5):
            dx, dy = ix - 2, iy - 2
            inside = dx >= abs(dy)
            ring = max(abs(dx), abs(dy))
            raw[iy, ix] = (1.0 if inside else 0.5) * math.exp(-(ring**2) / 2)
    assert np.allclose(patch, raw / raw.sum(), atol=1e-7)
    assert patch.dtype == np.float32


def test_four_filter_bank_is_the_same_patch_rotated_by_quarter_turns():
    patches = filter_bank_patches(4, 2, 0.05, 1.5)
    assert len(patches) == 4
    for patch in patches:
        assert patch.shape == (5, 5) and abs(float(patch.sum()) - 1.0) < 1e-6
    # With y down, a quarter turn from +x to +y maps (dx, dy) to (-dy, dx), which
    # for an array indexed [dy, dx] is a transpose followed by a left-right flip.
    for m in range(4):
        rotated = patches[m].T[:, ::-1]
        assert np.allclose(rotated, patches[(m + 1) % 4], atol=1e-7)


def test_one_filter_is_an_isotropic_random_walk():
    (patch,) = filter_bank_patches(1, 1, 0.0)
    assert np.allclose(patch, 1 / 9)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"radius": 0}, "radius"),
        ({"half_width": 0.0}, "half_width"),
        ({"floor": 1.5}, "floor"),
        ({"spread": -1.0}, "spread"),
    ],
)
def test_bad_arguments_are_named(kwargs, fragment):
    args = {"radius": 2, "direction": 0.0, "half_width": 0.5, "floor": 0.1} | kwargs
    with pytest.raises(ValueError, match=fragment):
        sector_patch(**args)
    with pytest.raises(ValueError, match="n_filters"):
        filter_bank_patches(0, 2, 0.1)


def test_velocity_filters_shift_by_the_rounded_velocity_and_spread_flat():
    filters = velocity_filters(8, 6.0, 3)
    shifts = [shift for shift, _ in filters]
    # 6 px/frame in the 8 directions, x right and y down, rounded: 6 cos 45 = 4.24 -> 4.
    assert shifts == [(6, 0), (4, 4), (0, 6), (-4, 4), (-6, 0), (-4, -4), (0, -6), (4, -4)]
    for _, patch in filters:
        assert patch.shape == (7, 7) and patch.dtype == np.float32
        assert np.allclose(patch, 1 / 49)
    ((shift, patch),) = velocity_filters(1, 2.4, 0)
    assert shift == (2, 0) and patch.shape == (1, 1) and patch[0, 0] == 1.0


@pytest.mark.parametrize(
    ("args", "fragment"),
    [((0, 6.0, 3), "n_filters"), ((4, 0.0, 3), "speed"), ((4, 6.0, -1), "radius")],
)
def test_velocity_filters_refuse_bad_arguments(args, fragment):
    with pytest.raises(ValueError, match=fragment):
        velocity_filters(*args)


@settings(max_examples=40, deadline=None)
@given(
    values=arrays(
        np.float32,
        st.tuples(st.integers(1, 7), st.integers(1, 7)),
        elements=st.floats(0, 1, width=32),
    ),
    dx=st.integers(-8, 8),
    dy=st.integers(-8, 8),
)
def test_translate_moves_every_pixel_and_fills_the_rest(values, dx, dy):
    out = translate(values, dx, dy, -1.0)
    height, width = values.shape
    for (y, x), value in np.ndenumerate(out):  # the definition, pixel by pixel
        sy, sx = y - dy, x - dx
        expected = values[sy, sx] if 0 <= sy < height and 0 <= sx < width else -1.0
        assert value == expected
