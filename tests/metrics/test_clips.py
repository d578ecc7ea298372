"""Known answers for the per-clip characteristics (`metrics.clips`)."""

import math

import numpy as np
import pandas as pd
import pytest

from metrics.clips import (
    ClipStatsParams,
    background_texture,
    box_difference,
    centre_speeds,
    homography_displacement,
    object_extent,
    residual_speeds,
    size_summary,
    textured_share,
)
from plumbing.params import ParamError


def _labels(rows):
    """Labels from (frame, cx, cy, width, height) rows."""
    df = pd.DataFrame(rows, columns=["frame", "cx", "cy", "w", "h"])
    return pd.DataFrame(
        {
            "frame": df.frame,
            "x0": df.cx - df.w / 2,
            "y0": df.cy - df.h / 2,
            "x1": df.cx + df.w / 2,
            "y1": df.cy + df.h / 2,
        }
    )


def test_size_summary_percentiles_and_shares_of_the_widest_target():
    # Widths 2, 4, 10, 20, 40 in frames 0-4; frame 4 also has a 1 px wide target,
    # which does not change that frame's widest.
    labels = _labels(
        [(f, 100, 100, w, w / 2) for f, w in enumerate([2, 4, 10, 20, 40])] + [(4, 300, 50, 1, 1)]
    )
    out = size_summary(labels, ClipStatsParams(percentiles=(50.0,)))
    assert out["labelled_frames"] == 5
    # Six rows: widths 1, 2, 4, 10, 20, 40: the median is (4 + 10) / 2.
    assert out["width_p50"] == pytest.approx(7.0)
    assert out["height_p50"] == pytest.approx(3.5)
    assert out["share_wide_3"] == pytest.approx(4 / 5)
    assert out["share_wide_8"] == pytest.approx(3 / 5)
    assert out["share_wide_16"] == pytest.approx(2 / 5)
    assert out["share_wide_32"] == pytest.approx(1 / 5)


def test_size_summary_without_labels_is_nan_and_names_missing_columns():
    empty = _labels([])
    out = size_summary(empty)
    assert out["labelled_frames"] == 0 and math.isnan(out["width_p50"])
    assert math.isnan(out["share_wide_32"])
    with pytest.raises(ValueError, match=r"clip A: labels have no column\(s\) \['x1'\]"):
        size_summary(empty.drop(columns="x1"), where="clip A")


def test_centre_speeds_pair_nearest_centres_and_skip_gaps():
    # Target A moves (3, 4) px per frame: 5 px/frame. Target B, far away, moves
    # 1 px per frame in x. Frame 5 follows a gap (no frame 4): no speed.
    rows = []
    for f in range(4):
        rows.append((f, 10 + 3 * f, 10 + 4 * f, 6, 6))
        rows.append((f, 400 + f, 300, 6, 6))
    rows.append((5, 500, 500, 6, 6))
    speeds = centre_speeds(_labels(rows))
    assert sorted(speeds) == pytest.approx([1, 1, 1, 5, 5, 5])
    assert len(centre_speeds(_labels([(0, 1, 1, 2, 2)]))) == 0


def test_homography_displacement_of_a_translation_identity_and_failure():
    shift = np.array([[1, 0, 2.0], [0, 1, -3.0], [0, 0, 1]])
    assert homography_displacement(shift, 640, 512) == pytest.approx(math.hypot(2, 3))
    assert homography_displacement(np.eye(3), 640, 512) == 0.0
    assert math.isnan(homography_displacement(None, 640, 512))
    # A zoom by 2 about the origin moves the grid cell centre (x, y) by (x, y):
    # the median of the distances over a 3 x 3 grid of a 30 x 30 frame.
    zoom = np.diag([2.0, 2.0, 1.0])
    centres = np.array([5.0, 15.0, 25.0])
    expected = np.median(np.hypot(*np.meshgrid(centres, centres)))
    assert homography_displacement(zoom, 30, 30, grid=3) == pytest.approx(expected)
    with pytest.raises(ValueError, match="finite 3x3"):
        homography_displacement(np.eye(2), 640, 512)


def test_background_texture_of_flat_ramp_and_textured_box():
    flat = np.full((100, 100), 120, dtype=np.uint8)
    box = (40.0, 40.0, 60.0, 60.0)
    assert background_texture(flat, [box]) == 0.0
    # A ramp of 1 gray level per px along x: Sobel / 8 gives 1 everywhere inside.
    ramp = np.tile(np.arange(100, dtype=np.uint8), (100, 1))
    assert background_texture(ramp, [box], ring_px=10) == pytest.approx(1.0)
    # Noise inside the box only: the ring, one px off the box, stays flat except
    # where the Sobel kernel reaches into the box (the ring's inner edge).
    rng = np.random.default_rng(0)
    noisy = flat.copy()
    noisy[40:60, 40:60] = rng.integers(0, 255, (20, 20), dtype=np.uint8)
    inner_edge = background_texture(noisy, [box], ring_px=10)
    far = background_texture(noisy, [(38.0, 38.0, 62.0, 62.0)], ring_px=10)
    assert far == 0.0 and inner_edge > 0.0
    assert math.isnan(background_texture(flat, []))
    with pytest.raises(ValueError, match="2-D"):
        background_texture(np.zeros((4, 4, 3), np.uint8), [box])


def test_textured_share_counts_the_noisy_half():
    rng = np.random.default_rng(1)
    image = np.full((64, 64), 100, dtype=np.uint8)
    image[32:, :] = rng.integers(0, 255, (32, 64), dtype=np.uint8)
    # Blocks of 16 px: 8 of the 16 are noise (mean gradient tens of gray levels
    # per px); the flat blocks that touch the noisy half see it through the Sobel
    # kernel in their last row only: about 1/16 of that, under 8.
    assert textured_share(image, threshold=8.0, block=16) == pytest.approx(0.5)
    assert textured_share(np.full((64, 64), 7, np.uint8)) == 0.0
    with pytest.raises(ValueError, match="smaller than one 16 px block"):
        textured_share(np.zeros((8, 8), np.uint8))


def test_object_extent_of_a_small_blob_in_a_loose_box():
    image = np.full((120, 120), 180, dtype=np.uint8)
    image[50:53, 60:65] = 40  # a 5 px wide, 3 px high dark object
    box = (45.0, 40.0, 75.0, 65.0)  # 30 x 25 px label box around it
    assert object_extent(image, box) == (5.0, 3.0)
    # Faint (within the contrast) or absent: no object.
    faint = np.full((120, 120), 180, dtype=np.uint8)
    faint[50:53, 60:65] = 175
    assert object_extent(faint, box) == (0.0, 0.0)
    # Two objects: the larger one's extent.
    image[42:44, 47:49] = 40
    assert object_extent(image, box) == (5.0, 3.0)


def test_params_refuse_bad_values_by_name():
    with pytest.raises(
        ParamError, match=r"ClipStatsParams.ring_px: must be a finite number > 0, got -1"
    ):
        ClipStatsParams(ring_px=-1)
    with pytest.raises(ParamError, match=r"ClipStatsParams.percentiles: must be"):
        ClipStatsParams(percentiles=(50.0, 120.0))
    with pytest.raises(ParamError, match=r"ClipStatsParams.min_widths_px: must be non-empty"):
        ClipStatsParams(min_widths_px=())


def test_residual_speeds_take_out_the_background_motion():
    # The camera pans: the background moves (+4, 0) px; a target that the camera
    # follows moves (+1, 0) in the image, so (-3, 0) against the background. A
    # second target, far off, rides with the background.
    pan = np.array([[1, 0, 4.0], [0, 1, 0], [0, 0, 1]])
    before = np.array([[100.0, 100.0], [400.0, 300.0]])
    now = np.array([[101.0, 100.0], [404.0, 300.0]])
    assert residual_speeds(before, now, pan) == pytest.approx([3.0, 0.0])
    assert np.isnan(residual_speeds(before, now, None)).all()
    assert np.isnan(residual_speeds(np.zeros((0, 2)), now, pan)).all()


def test_box_difference_is_the_largest_change_inside_the_boxes():
    before = np.full((50, 50), 100, dtype=np.uint8)
    after = before.copy()
    after[10, 10] = 130  # inside the first box: +30
    after[40, 40] = 0  # outside every box: not counted
    assert box_difference(after, before, [(5.0, 5.0, 15.0, 15.0)]) == 30.0
    assert box_difference(after, before, [(20.0, 20.0, 30.0, 30.0), (5, 5, 15, 15)]) == 30.0
    assert box_difference(after, before, [(20.0, 20.0, 30.0, 30.0)]) == 0.0
    assert np.isnan(box_difference(after, before, [(60.0, 60.0, 70.0, 70.0)]))
    with pytest.raises(ValueError, match="one shape"):
        box_difference(after, before[:10], [(5, 5, 15, 15)])
