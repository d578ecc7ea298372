"""DBSCAN clusters to detections: size filter, boxes, scores."""

import numpy as np
import pytest

from detectors.ofdbscan.clustering import ClusterParams, cluster_detections, cluster_labels
from tests.detectors.ofdbscan.fields import grid_points


def _clump(x0, y0, cols, rows, flow=(1.0, 0.0)):
    points = grid_points(8 * cols, 8 * rows, 8) + np.array([x0, y0])
    return np.column_stack([points, np.tile(flow, (len(points), 1))])


def _detect(vectors, params=None, deviation=None, residual=None, size=(640, 480)):
    params = params if params is not None else ClusterParams()
    labels = cluster_labels(vectors, params)
    deviation = np.full(len(vectors), np.pi / 2) if deviation is None else deviation
    residual = np.ones(len(vectors)) if residual is None else residual
    return labels, cluster_detections(
        vectors, labels, deviation, residual, (8.0, 8.0), size, params
    )


def test_two_separate_clumps_are_two_detections_with_their_cell_boxes():
    vectors = np.vstack([_clump(96, 64, 5, 2), _clump(400, 304, 4, 3)])
    labels, detections = _detect(vectors, ClusterParams(max_detections=20))
    assert sorted(set(labels)) == [0, 1]
    boxes = [(d.x0, d.y0, d.x1, d.y1, d.score) for d in detections]
    assert boxes == [(400, 304, 432, 328, 12.0), (96, 64, 136, 80, 10.0)]
    # The default reports one obstacle per frame (the paper's single intruder):
    # the cluster of more vectors.
    assert [(d.x0, d.score) for d in _detect(vectors)[1]] == [(400, 12.0)]


def test_clusters_narrower_than_the_minimum_width_are_dropped():
    vectors = _clump(96, 64, 3, 4)  # 24 px wide
    assert _detect(vectors)[1] == []
    kept = _detect(vectors, ClusterParams(min_width_px=24.0))[1]
    assert [(d.x0, d.x1) for d in kept] == [(96.0, 120.0)]
    tall = ClusterParams(min_width_px=24.0, min_height_px=40.0)
    assert _detect(vectors, tall)[1] == []


def test_scattered_vectors_are_noise():
    vectors = np.array([[10.0 + 50 * i, 10.0 + 30 * i, 1.0, 0.0] for i in range(8)])
    labels, detections = _detect(vectors)
    assert (labels == -1).all() and detections == []
    assert cluster_labels(np.zeros((0, 4)), ClusterParams()).shape == (0,)


def test_score_rules():
    vectors = _clump(96, 64, 4, 2)
    deviation = np.linspace(np.pi / 2, np.pi, len(vectors))
    residual = np.arange(len(vectors), dtype=float)
    scores = {
        rule: _detect(vectors, ClusterParams(score=rule), deviation, residual)[1][0].score
        for rule in ("count", "mean_deviation", "mean_residual")
    }
    assert scores == pytest.approx({"count": 8.0, "mean_deviation": 0.75, "mean_residual": 3.5})


def test_at_most_max_detections_best_first():
    vectors = np.vstack([_clump(40 + 80 * i, 40, 4, 1 + i) for i in range(5)])
    detections = _detect(vectors, ClusterParams(max_detections=2))[1]
    assert [d.score for d in detections] == [20.0, 16.0]


def test_boxes_are_clipped_to_the_image():
    vectors = _clump(0, 0, 5, 2)
    vectors[:, :2] -= 2.0  # centres 2 px off the grid: the cells stick out
    (detection,) = _detect(vectors, size=(38, 480))[1]
    assert (detection.x0, detection.y0, detection.x1) == (0.0, 0.0, 38.0)


def test_flow_weight_separates_touching_clumps_that_move_differently():
    vectors = np.vstack([_clump(96, 64, 4, 2, (3.0, 0.0)), _clump(128, 64, 4, 2, (-3.0, 0.0))])
    assert len(_detect(vectors)[1]) == 1
    assert len(_detect(vectors, ClusterParams(flow_weight=4.0, max_detections=20))[1]) == 2


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("eps_px", 0.0, r"ClusterParams\.eps_px: must be > 0, got 0\.0$"),
        ("min_samples", 0, r"ClusterParams\.min_samples: must be an integer >= 1, got 0$"),
        ("min_width_px", -1.0, r"ClusterParams\.min_width_px: must be >= 0, got -1\.0$"),
        ("score", "area", r"ClusterParams\.score: must be one of 'count', .*, got 'area'$"),
        ("max_detections", 0, r"ClusterParams\.max_detections: must be an integer >= 1, got 0$"),
    ],
)
def test_bad_params_are_refused_naming_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        ClusterParams(**{field: value})
