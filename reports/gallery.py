"""What the detectors see: false-alarm and miss galleries, and repeated false alarms.

From stored results only: the crops the runner kept at job time
(`experiments.crops`), the matching result and the first detections. A crop is
shown as a false alarm only if the experiment's own matching rule counts its
detection as one (status ``"fp"``).

Repeated false alarms: a detector that fires at the same place of the image
frame after frame (a cloud edge, a peak on the horizon, the sun's glint) shows
up in the false-alarm counts as hundreds of independent errors. They are found
with DBSCAN (scikit-learn) over the box centres of a detector's false alarms on
one sequence: a cluster of centres within ``radius_px`` of each other over at
least ``min_frames`` frames is named a repeated false alarm at that place.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from sklearn.cluster import DBSCAN

from plumbing.params import param, validate
from reports.figures import PAGE


@dataclass(frozen=True)
class ClusterParams:
    """What counts as a repeated false alarm.

    Attributes
    ----------
    radius_px : float
        DBSCAN's eps: box centres closer than this (px) are neighbours. Default 6,
        a few pixels of jitter of a box drawn around the same feature.
    min_frames : int
        Neighbours needed (DBSCAN's min_samples) and distinct frames a cluster must
        span. Default 10 (two thirds of a second at 15 fps).
    """

    radius_px: float = param(6.0, gt=0, finite=True)
    min_frames: int = param(10, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


def false_alarm_clusters(
    detections: pd.DataFrame, params: ClusterParams | None = None
) -> tuple[pd.DataFrame, pd.Series]:
    """Repeated false alarms at one place.

    Parameters
    ----------
    detections : DataFrame
        Matched detections (`metrics.matching.MatchResult.detections`):
        ``detector, sequence, frame, x0, y0, x1, y1, status``.
    params : ClusterParams, optional

    Returns
    -------
    clusters : DataFrame
        One row per repeated false alarm: ``detector, sequence, cluster, x, y``
        (median centre, px), ``frames`` (distinct), ``first_frame, last_frame``,
        ``share`` (of the detector's false alarms on all sequences); most frames first.
    labels : Series of int
        Per row of ``detections``: its cluster id (-1: none, or not a false alarm).
    """
    params = params or ClusterParams()
    labels = pd.Series(-1, index=detections.index, dtype=np.int64)
    fps = detections[detections["status"] == "fp"]
    totals = fps.groupby("detector").size()
    rows = []
    for (detector, sequence), g in fps.groupby(["detector", "sequence"], sort=True):
        if len(g) < params.min_frames:
            continue
        centres = np.column_stack(
            [(g["x0"] + g["x1"]).to_numpy() / 2, (g["y0"] + g["y1"]).to_numpy() / 2]
        )
        found = DBSCAN(eps=params.radius_px, min_samples=params.min_frames).fit_predict(centres)
        next_id = 0
        for k in np.unique(found[found >= 0]):
            members = found == k
            frames = g["frame"].to_numpy()[members]
            if len(np.unique(frames)) < params.min_frames:
                continue
            labels.loc[g.index[members]] = next_id
            rows.append(
                {
                    "detector": detector,
                    "sequence": sequence,
                    "cluster": next_id,
                    "x": float(np.median(centres[members, 0])),
                    "y": float(np.median(centres[members, 1])),
                    "frames": len(np.unique(frames)),
                    "first_frame": int(frames.min()),
                    "last_frame": int(frames.max()),
                    "share": members.sum() / totals[detector],
                }
            )
            next_id += 1
    columns = ["detector", "sequence", "cluster", "x", "y", "frames", "first_frame",
               "last_frame", "share"]  # fmt: skip
    clusters = pd.DataFrame(rows, columns=columns)
    if len(clusters):
        clusters = clusters.sort_values(
            ["detector", "frames", "sequence", "cluster"], ascending=[True, False, True, True]
        ).reset_index(drop=True)
    return clusters, labels


def cluster_name(row: pd.Series) -> str:
    """``"repeated at (312, 140) px in 240 frames"``."""
    return f"repeated at ({row['x']:.0f}, {row['y']:.0f}) px in {row['frames']} frames"


def false_alarm_gallery(
    crops: pd.DataFrame,
    detections: pd.DataFrame,
    labels: pd.Series,
    clusters: pd.DataFrame,
    detector: str,
    n: int = 12,
) -> pd.DataFrame:
    """The ``n`` highest-scoring stored false-alarm crops of ``detector``.

    Parameters
    ----------
    crops : DataFrame
        `reports.results.Results.crops`.
    detections, labels, clusters
        Matched detections and `false_alarm_clusters` of them.

    Returns
    -------
    DataFrame
        The crops rows, best first, with ``label`` (sequence, frame, score and the
        repeated false alarm it belongs to, if any).
    """
    mine = crops[(crops["kind"] == "false_alarm") & (crops["detector"] == detector)]
    if not len(mine):
        return mine.assign(label=pd.Series(dtype=str))
    keys = ["detector", "sequence", "frame", "x0", "y0", "x1", "y1"]
    dets = detections[detections["detector"] == detector][[*keys, "status", "score"]]
    dets = dets.assign(cluster=labels.reindex(dets.index).to_numpy())
    joined = mine.merge(dets.drop(columns="score"), on=keys, how="inner")
    joined = joined[joined["status"] == "fp"].drop_duplicates(keys)
    joined = joined.sort_values(["score", "sequence", "frame"], ascending=[False, True, True])
    joined = joined.head(n).reset_index(drop=True)
    mine_clusters = clusters[clusters["detector"] == detector].set_index(["sequence", "cluster"])
    label = []
    for row in joined.itertuples():
        text = f"{row.sequence}\nframe {row.frame}, score {row.score:.3g}"
        if row.cluster >= 0:
            text += "\n" + cluster_name(mine_clusters.loc[(row.sequence, row.cluster)])
        label.append(text)
    return joined.assign(label=label)


def miss_gallery(
    crops: pd.DataFrame, first: pd.DataFrame, truth: pd.DataFrame, detector: str, n: int = 12
) -> tuple[pd.DataFrame, int]:
    """Targets ``detector`` never stably detected, largest first, with their crops.

    Parameters
    ----------
    crops : DataFrame
        `reports.results.Results.crops` (its ``kind == "target"`` rows).
    first : DataFrame
        `metrics.encounters.first_detections`.
    truth : DataFrame
        The truth table (size and range of the target at the crop's frame).

    Returns
    -------
    gallery : DataFrame
        At most ``n`` target crops with ``label`` (sequence, frame, size, range).
    total : int
        How many targets it missed in all.
    """
    missed = first[(first["detector"] == detector) & ~first["detected"].astype(bool)]
    targets = crops[crops["kind"] == "target"]
    joined = targets.merge(
        missed[["sequence", "target"]].astype({"target": "Int64"}),
        on=["sequence", "target"],
        how="inner",
    )
    at = truth[["sequence", "frame", "target", "range_m"]].astype({"target": "Int64"})
    joined = joined.merge(at, on=["sequence", "frame", "target"], how="left")
    joined["size_px"] = np.maximum(joined["x1"] - joined["x0"], joined["y1"] - joined["y0"])
    joined = joined.sort_values(["size_px", "sequence"], ascending=[False, True]).head(n)
    label = []
    for row in joined.itertuples():
        where = "no range data" if pd.isna(row.range_m) else f"{row.range_m:,.0f} m"
        label.append(f"{row.sequence}\nframe {row.frame}: {row.size_px:.0f} px, {where}")
    return joined.assign(label=label).reset_index(drop=True), len(missed)


def gallery_figure(gallery: pd.DataFrame, title: str, box_colour: str, note: str = "") -> Figure:
    """A page of crops, 4 by 3, each with its box outlined and its label under it.

    One axes holds all the crops (each placed with ``imshow(extent=...)``): a page
    of twelve axes costs several times as much to draw.
    """
    fig = Figure(figsize=PAGE)
    fig.text(0.04, 0.96, title, fontsize=13, weight="bold", va="top")
    if note:
        fig.text(0.04, 0.915, note, fontsize=8, va="top", color="0.3")
    ax = fig.add_axes((0.03, 0.02, 0.94, 0.86))
    cols, rows = 4, 3
    # Inches per data unit along x and y.
    x_in, y_in = 0.94 * PAGE[0] / cols, 0.86 * PAGE[1] / rows
    ax.set_xlim(0, cols)
    ax.set_ylim(rows, 0)
    ax.axis("off")
    if not len(gallery):
        ax.text(0.02, 0.1, "(nothing to show)", fontsize=10, va="top")
    for k, row in enumerate(gallery.itertuples()):
        if k >= cols * rows:
            break
        c, r = k % cols, k // cols
        image = cv2.imdecode(np.frombuffer(row.jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            continue
        # The crop square on paper (aspect "auto": the axes' units are not square).
        w, h = 0.6, 0.6 * x_in / y_in
        x0, y0 = c + (1 - w) / 2, r + 0.03
        ax.imshow(cv2.cvtColor(image, cv2.COLOR_BGR2RGB), extent=(x0, x0 + w, y0 + h, y0),
                  interpolation="nearest", aspect="auto")  # fmt: skip
        sx, sy = w / row.window_px, h / row.window_px
        bx, by = (row.x0 - row.window_x) * sx, (row.y0 - row.window_y) * sy
        bw, bh = (row.x1 - row.x0) * sx, (row.y1 - row.y0) * sy
        ax.add_patch(Rectangle((x0 + bx, y0 + by), bw, bh, fill=False, ec=box_colour, lw=1.0))
        ax.text(x0, y0 + h + 0.02, row.label, fontsize=6.5, va="top")
    return fig
