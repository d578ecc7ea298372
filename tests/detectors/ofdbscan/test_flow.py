"""The flow stage: parameters, both methods, downscaling, initial flow."""

import itertools

import cv2
import numpy as np
import pytest

from detectors.ofdbscan.flow import (
    DenseFlow,
    DISParams,
    FarnebackParams,
    FlowParams,
    SparseToDenseParams,
)
from detectors.ofdbscan.vectors import VectorParams, cell_flow, make_grid, sample_vectors
from tests.detectors.ofdbscan.fields import texture


def _pair(shift=(2.0, -1.0), size=(160, 120)):
    tex = texture(*size, seed=4)
    m = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
    moved = cv2.warpAffine(tex, m, size, borderMode=cv2.BORDER_REFLECT)
    return tex.astype(np.uint8), moved.astype(np.uint8)


def test_farneback_args_are_the_opencv_call_in_order():
    p = FarnebackParams()
    assert p.args() == (0.5, 3, 15, 3, 5, 1.2, 0)
    flags = FarnebackParams(gaussian_window=True, use_initial_flow=True).flags
    assert flags == cv2.OPTFLOW_FARNEBACK_GAUSSIAN | cv2.OPTFLOW_USE_INITIAL_FLOW


@pytest.mark.parametrize(
    "params",
    [
        FlowParams(),
        FlowParams(farneback=FarnebackParams(gaussian_window=True, winsize=21, poly_n=7)),
        FlowParams(method="dis"),
        FlowParams(method="dis", dis=DISParams(finest_scale=0)),
        FlowParams(method="sparse_to_dense"),
        FlowParams(
            method="sparse_to_dense",
            sparse_to_dense=SparseToDenseParams(grid_step=8, use_post_proc=False),
        ),
    ],
    ids=["farneback", "farneback-gaussian", "dis", "dis-finest", "s2d", "s2d-grid8-raw"],
)
def test_a_translation_is_recovered_to_a_tenth_of_a_pixel(params):
    previous, current = _pair(size=(320, 240))
    flow = DenseFlow(params)(previous, current)
    assert flow.shape == (240, 320, 2) and flow.dtype == np.float32
    inner = flow[20:-20, 20:-20].reshape(-1, 2)
    np.testing.assert_allclose(np.median(inner, axis=0), [2.0, -1.0], atol=0.1)


def test_a_downscaled_flow_is_in_full_resolution_pixels_after_sampling():
    previous, current = _pair(shift=(4.0, 2.0))
    dense = DenseFlow(FlowParams(scale=0.5))
    small_prev, small_cur = dense.prepare(previous), dense.prepare(current)
    assert small_prev.shape == (60, 80)
    flow = dense(small_prev, small_cur)
    vectors, _ = sample_vectors(flow, previous, make_grid(160, 120, 8), VectorParams())
    inner = vectors[(vectors[:, 0] > 30) & (vectors[:, 0] < 130) & (vectors[:, 1] > 30)]
    np.testing.assert_allclose(np.median(inner[:, 2:], axis=0), [4.0, 2.0], atol=0.2)


def test_initial_flow_is_carried_from_frame_to_frame():
    frames = [_pair(shift=(1.5 * k, 0.0))[1] for k in range(4)]
    dense = DenseFlow(FlowParams(farneback=FarnebackParams(use_initial_flow=True)))
    flows = [dense(a, b) for a, b in itertools.pairwise(frames)]
    assert dense._previous is flows[-1]
    for flow in flows:
        assert np.median(flow[20:-20, 20:-20, 0]) == pytest.approx(1.5, abs=0.1)


@pytest.mark.parametrize(
    ("cls", "field", "value", "match"),
    [
        (
            FarnebackParams,
            "pyr_scale",
            1.0,
            r"FarnebackParams\.pyr_scale: must be in \(0, 1\), got 1\.0$",
        ),
        (FarnebackParams, "levels", 0, r"FarnebackParams\.levels: must be an integer >= 1, got 0$"),
        (FarnebackParams, "poly_n", 6, r"FarnebackParams\.poly_n: must be one of 5, 7, got 6$"),
        (
            FarnebackParams,
            "poly_sigma",
            0.0,
            r"FarnebackParams\.poly_sigma: must be > 0, got 0\.0$",
        ),
        (DISParams, "patch_stride", 9, r"DISParams\.patch_stride: must be <= patch_size, got 9$"),
        (
            DISParams,
            "finest_scale",
            -1,
            r"DISParams\.finest_scale: must be an integer >= 0, got -1$",
        ),
        (
            DISParams,
            "variational_refinement_alpha",
            -1.0,
            r"DISParams\.variational_refinement_alpha: must be >= 0, got -1\.0$",
        ),
        (
            FlowParams,
            "method",
            "lk",
            r"FlowParams\.method: must be one of 'farneback', 'dis', 'sparse_to_dense', got 'lk'$",
        ),
        (FlowParams, "scale", 1.5, r"FlowParams\.scale: must be in \[0\.05, 1\], got 1\.5$"),
        (
            SparseToDenseParams,
            "grid_step",
            0,
            r"SparseToDenseParams\.grid_step: must be an integer >= 1, got 0$",
        ),
    ],
)
def test_bad_params_are_refused_naming_the_field(cls, field, value, match):
    with pytest.raises(ValueError, match=match):
        cls(**{field: value})


def _fast_and_faithful():
    from detectors.ofdbscan.detector import OFDBSCANFastParams, OFDBSCANParams

    return OFDBSCANFastParams().flow, OFDBSCANParams().flow


def _cells(params, previous, current, grid):
    dense = DenseFlow(params)
    return cell_flow(dense(dense.prepare(previous), dense.prepare(current)), grid)


def test_the_fast_flow_agrees_with_the_faithful_one_on_an_expanding_texture():
    # Known field: content at p moves to s (p - c) + c + t (a 2 % expansion about
    # c plus a translation): flow (s - 1)(p - c) + t, -1.5..3.7 px on this image.
    width, height = 320, 240
    previous = texture(width, height, seed=7, blur=1.5).astype(np.uint8)
    c, s, t = np.array([170.0, 110.0]), 1.02, np.array([1.3, -0.7])
    warp = np.float32([[s, 0, (1 - s) * c[0] + t[0]], [0, s, (1 - s) * c[1] + t[1]]])
    current = cv2.warpAffine(previous, warp, (width, height), flags=cv2.INTER_LINEAR)
    grid = make_grid(width, height, 8)
    inner = (grid.x > 24) & (grid.x < width - 24) & (grid.y > 24) & (grid.y < height - 24)
    truth = (s - 1) * (np.column_stack([grid.x, grid.y]) - c) + t
    fast_params, faithful_params = _fast_and_faithful()
    fast = _cells(fast_params, previous, current, grid)[inner]
    faithful = _cells(faithful_params, previous, current, grid)[inner]
    # Measured: faithful within 0.08 px of the truth, fast within 0.13 px of it
    # and 0.11 px of the faithful flow (largest over the inner cells).
    assert np.hypot(*(faithful - truth[inner]).T).max() < 0.15
    assert np.hypot(*(fast - truth[inner]).T).max() < 0.2
    assert np.hypot(*(fast - faithful).T).max() < 0.2


def test_the_fast_flow_spreads_a_small_target_no_farther_than_the_faithful_one():
    # A 16 px textured target moving 3 px/frame over a flat (textureless) sky:
    # Farnebäck spreads its motion over its window around it. The fast variant's
    # window has the faithful one's full-size footprint, so the spread (cells
    # moving at least the 1.5 px/frame candidate magnitude) is about the same:
    # measured 21 cells faithful, 25 fast; 46 with the half-size image's 15 px
    # window (30 full-size pixels), the fast default before issue 14's analysis.
    width, height, size, shift = 320, 240, 16, 3
    target = texture(size, size, seed=5, blur=1.5).astype(np.uint8)
    previous = np.zeros((height, width), np.uint8)
    current = previous.copy()
    x0, y0 = 140, 100
    previous[y0 : y0 + size, x0 : x0 + size] = target
    current[y0 : y0 + size, x0 + shift : x0 + shift + size] = target
    grid = make_grid(width, height, 8)
    fast_params, faithful_params = _fast_and_faithful()
    wide = FlowParams(scale=0.5, farneback=FarnebackParams(iterations=1))
    spread = {}
    for name, params in {"fast": fast_params, "faithful": faithful_params, "wide": wide}.items():
        cells = _cells(params, previous, current, grid)
        on = (grid.x > x0 + 4) & (grid.x < x0 + size - 4) & (grid.y > y0 + 4)
        on &= grid.y < y0 + size - 4
        np.testing.assert_allclose(cells[on].mean(axis=0), [shift, 0.0], atol=0.1)
        spread[name] = int(np.count_nonzero(np.hypot(*cells.T) >= 1.5))
    assert spread["fast"] <= 1.3 * spread["faithful"]
    assert spread["wide"] >= 2 * spread["faithful"]
