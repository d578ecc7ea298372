"""The fast variant's optional refinement: crops around the candidates, the
faithful flow on them, the same FOE."""

import cv2
import numpy as np
import pytest

from detectors.ofdbscan import OFDBSCANFastDetector
from detectors.ofdbscan.flow import FarnebackParams
from detectors.ofdbscan.refine import RefineParams, candidate_crops, refine_cells
from detectors.ofdbscan.vectors import make_grid
from plumbing.params import ParamError, make_params
from tests.detectors.ofdbscan.fields import moving_scene, patch_box, texture


def _candidates(*cells_xy, grid):
    """Candidates at the centres of the given (col, row) cells."""
    return np.array(
        [[grid.x[r * grid.nx + c], grid.y[r * grid.nx + c], 2.0, 0.0] for c, r in cells_xy]
    )


def test_crops_are_the_dilated_candidate_cells_one_per_connected_group():
    grid = make_grid(640, 480, 8)  # 80 x 60 cells of 8 px
    assert candidate_crops(np.zeros((0, 4)), grid, 2) == []
    # One candidate at cell (10, 5), 2 cells of margin: columns 8-12, rows 3-7.
    assert candidate_crops(_candidates((10, 5), grid=grid), grid, 2) == [(8, 3, 5, 5)]
    # Two candidates 3 cells apart: their dilations touch, one crop.
    assert candidate_crops(_candidates((10, 5), (13, 5), grid=grid), grid, 2) == [(8, 3, 8, 5)]
    # Far apart: two crops; at the image corner the crop is clipped to the grid.
    crops = sorted(candidate_crops(_candidates((0, 0), (40, 30), grid=grid), grid, 1))
    assert crops == [(0, 0, 2, 2), (39, 29, 3, 3)]


def test_refined_cells_are_the_full_resolution_flow_of_the_crop():
    width, height = 320, 240
    previous = texture(width, height, seed=3, blur=1.5).astype(np.uint8)
    shift = np.float32([[1, 0, 2.5], [0, 1, -1.0]])  # content moves (2.5, -1) px
    current = cv2.warpAffine(previous, shift, (width, height), borderMode=cv2.BORDER_REFLECT)
    grid = make_grid(width, height, 8)  # 40 x 30 cells
    coarse = np.zeros((grid.nx * grid.ny, 2))
    params = RefineParams(enabled=True, margin_cells=3)
    refined, area = refine_cells(
        coarse, _candidates((20, 15), grid=grid), previous, current, grid, params
    )
    # The crop: columns 17-23, rows 12-18 (7 x 7 cells = 56 x 56 px).
    assert area == 56 * 56
    cells = refined.reshape(grid.ny, grid.nx, 2)
    expected = cv2.calcOpticalFlowFarneback(
        previous[96:152, 136:192], current[96:152, 136:192], None, *FarnebackParams().args()
    )
    expected = cv2.resize(expected, (7, 7), interpolation=cv2.INTER_AREA)
    # Inside the crop's outer ring: the crop's flow, which is the known shift.
    np.testing.assert_array_equal(cells[13:18, 18:23], expected[1:-1, 1:-1])
    np.testing.assert_allclose(cells[13:18, 18:23].reshape(-1, 2).mean(0), [2.5, -1.0], atol=0.1)
    # The ring and everything outside the crop keep the coarse (zero) flow.
    ring = np.ones((grid.ny, grid.nx), bool)
    ring[13:18, 18:23] = False
    assert not cells[ring].any()


def test_refinement_refuses_a_pair_of_another_size_and_bad_params():
    grid = make_grid(320, 240, 8)
    cells = np.zeros((grid.nx * grid.ny, 2))
    small = np.zeros((120, 160), np.uint8)
    with pytest.raises(ValueError, match="320"):
        refine_cells(cells, _candidates((1, 1), grid=grid), small, small, grid, RefineParams())
    with pytest.raises(ParamError, match="margin_cells"):
        RefineParams(margin_cells=-1)


def _refined_detector(enabled):
    params = make_params(OFDBSCANFastDetector.Params, {"refine": {"enabled": enabled}}, "test")
    return OFDBSCANFastDetector(params)


def test_the_refined_fast_detector_keeps_the_foe_and_finds_the_patch():
    kwargs = {"zoom": 0.02}
    sequence = moving_scene(**kwargs)
    plain, refined = _refined_detector(False), _refined_detector(True)
    plain.reset(sequence.camera)
    refined.reset(sequence.camera)
    for k, frame in enumerate(sequence.frames()):
        a, b = plain.explain(frame), refined.explain(frame)
        if k == 0:
            assert b.detections == () and b.foe is None
            continue
        # The FOE comes from the half-size flow of every cell: the same estimate
        # (same random pairs) with and without the refinement.
        np.testing.assert_array_equal(a.foe, b.foe)
        assert len(b.detections) == 1
        box = b.detections[0]
        centre = patch_box(kwargs, k)
        cx, cy = (centre[0] + centre[2]) / 2, (centre[1] + centre[3]) / 2
        assert box.x0 <= cx <= box.x1 and box.y0 <= cy <= box.y1
