"""Stage 5: DBSCAN on the non-conforming vectors; clusters become detections.

"The final step involves clustering the remaining vectors via the DBSCAN
algorithm [41,42], with each cluster representing a potential incoming obstacle's
location" (Vera-Yanez et al. 2024, section 3); "DBSCAN is used to cluster the
vectors that do not match the FOE. The resulting clusters indicate where a
possible obstacle is approaching from" (section 3.4). "The algorithm can detect
obstacles as small as 32 pixels wide in an image. Objects smaller than this size
are not recognised" (section 4.1): clusters whose box is narrower are dropped.

DBSCAN is scikit-learn's (deterministic: it draws no random numbers). Each vector
stands for its grid cell, so a cluster's box is the union of its cells.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import sklearn
from sklearn.cluster import DBSCAN

from detectors.base import Detection
from plumbing.params import param, search, validate

ScoreRule = Literal["count", "mean_deviation", "mean_residual"]


@dataclass(frozen=True)
class ClusterParams:
    """Parameters of the clustering stage.

    Attributes
    ----------
    eps_px : float
        DBSCAN's ``eps``, pixels: vectors closer than this are neighbours. The paper
        gives none; 12 px (1.5 grid cells of the default 8 px grid) links a cell to
        its eight neighbours and no farther, so one gap cell separates clusters.
    min_samples : int
        DBSCAN's ``min_samples`` (the point itself included). 3: a row of four cells
        — the paper's smallest, 32 px wide, obstacle on the default grid — is a
        cluster, isolated pairs of stray vectors are noise.
    flow_weight : float
        Clustering features are ``(x, y, flow_weight * dx, flow_weight * dy)``
        (pixels; displacements in px/frame). 0 (default): positions only, as the
        paper's "clusters of vectors ... indicate where a possible obstacle is";
        > 0 also separates neighbouring vectors that move differently.
    min_width_px : float
        Clusters whose box is narrower than this are dropped: the paper's 32 px.
    min_height_px : float
        Clusters whose box is less tall are dropped. 0: the paper states a width
        only (a distant aircraft is much wider than tall).
    score : {"count", "mean_deviation", "mean_residual"}
        Score of a detection, for ranking and precision-recall sweeps: the number
        of vectors of the cluster (default: the larger, the more evidence), their
        mean deviation from the FOE direction divided by 180 degrees (in [0, 1]),
        or their mean residual flow (px/frame: the part of the vectors the FOE
        does not explain).
    max_detections : int
        At most this many detections per frame, the highest scores first.
        Default 1: the paper evaluates a single obstacle per frame (its scenes
        hold one intruder, and Figure 3c shows one detection), so the strongest
        cluster is the detection (an ablation on seed 1, README: precision up
        by 7-13 points at the same recall).
    """

    eps_px: float = param(12.0, gt=0, search=search(4.0, 24.0))
    min_samples: int = param(3, integer=True, ge=1, search=search(2, 8))
    flow_weight: float = param(0.0, ge=0)
    min_width_px: float = param(32.0, ge=0, search=search(8.0, 48.0))
    min_height_px: float = param(0.0, ge=0)
    score: ScoreRule = param("count", choices=get_args(ScoreRule))
    max_detections: int = param(1, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


def cluster_labels(vectors: np.ndarray, params: ClusterParams) -> np.ndarray:
    """DBSCAN labels of the candidate vectors.

    Parameters
    ----------
    vectors : (N, 4) ndarray
        ``x, y, dx, dy`` of the candidates.
    params : ClusterParams
        ``eps_px``, ``min_samples``, ``flow_weight``.

    Returns
    -------
    (N,) ndarray of int64
        Cluster index from 0, or -1 for noise.
    """
    if len(vectors) < params.min_samples:  # no core point: all noise
        return np.full(len(vectors), -1, dtype=np.int64)
    if params.flow_weight == 0:
        features = vectors[:, :2]
    else:
        features = vectors * np.array([1.0, 1.0, params.flow_weight, params.flow_weight])
    # A ball tree: exact, and from a few dozen to thousands of candidates the
    # steadiest of scikit-learn's neighbour searches (brute force took from 0.6 to
    # 6 ms for 50-500 candidates, depending on how scikit-learn chunks the work).
    model = DBSCAN(eps=params.eps_px, min_samples=params.min_samples, algorithm="ball_tree")
    # ClusterParams has checked the hyper-parameters and the features are finite:
    # skipping scikit-learn's own checks halves its overhead on small inputs.
    with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
        return model.fit_predict(features).astype(np.int64)


def cluster_detections(
    vectors: np.ndarray,
    labels: np.ndarray,
    deviation: np.ndarray,
    residual: np.ndarray,
    cell: tuple[float, float],
    size: tuple[int, int],
    params: ClusterParams,
) -> list[Detection]:
    """One detection per cluster wide enough, best scores first.

    Parameters
    ----------
    vectors : (N, 4) ndarray
        Candidate vectors ``x, y, dx, dy``.
    labels : (N,) ndarray of int
        `cluster_labels` (-1 = noise).
    deviation, residual : (N,) ndarray
        Deviation angle (radians) and residual flow (px/frame) of each vector.
    cell : (float, float)
        Grid cell width and height in pixels: each vector covers its cell.
    size : (int, int)
        Image ``(width, height)``: boxes are clipped to it.
    params : ClusterParams
        Size filter, score rule and cap.

    Returns
    -------
    list of Detection
        Sorted by decreasing score (ties: left to right, top to bottom).
    """
    clustered = labels >= 0
    if not clustered.any():
        return []
    lab = labels[clustered]
    x, y = vectors[clustered, 0], vectors[clustered, 1]
    k = int(lab.max()) + 1
    x0 = np.full(k, np.inf)
    y0 = np.full(k, np.inf)
    x1 = np.full(k, -np.inf)
    y1 = np.full(k, -np.inf)
    np.minimum.at(x0, lab, x - cell[0] / 2)
    np.minimum.at(y0, lab, y - cell[1] / 2)
    np.maximum.at(x1, lab, x + cell[0] / 2)
    np.maximum.at(y1, lab, y + cell[1] / 2)
    width, height = size
    x0, y0 = np.maximum(x0, 0.0), np.maximum(y0, 0.0)
    x1, y1 = np.minimum(x1, float(width)), np.minimum(y1, float(height))
    count = np.bincount(lab, minlength=k).astype(np.float64)
    if params.score == "count":
        score = count
    elif params.score == "mean_deviation":
        score = np.bincount(lab, weights=deviation[clustered], minlength=k) / count / np.pi
    else:
        score = np.bincount(lab, weights=residual[clustered], minlength=k) / count
    keep = (
        (x1 - x0 >= params.min_width_px) & (y1 - y0 >= params.min_height_px) & (x1 > x0) & (y1 > y0)
    )
    order = [int(i) for i in np.lexsort((y0, x0, -score)) if keep[i]]
    return [
        Detection(float(x0[i]), float(y0[i]), float(x1[i]), float(y1[i]), score=float(score[i]))
        for i in order[: params.max_detections]
    ]
