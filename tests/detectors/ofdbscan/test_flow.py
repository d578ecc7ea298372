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
from detectors.ofdbscan.vectors import VectorParams, make_grid, sample_vectors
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
