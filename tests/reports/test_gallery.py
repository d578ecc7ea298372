"""Repeated false alarms, galleries and timelines, on hand-made matches."""

import cv2
import numpy as np
import pandas as pd

from reports.gallery import (
    ClusterParams,
    cluster_name,
    false_alarm_clusters,
    false_alarm_gallery,
    gallery_figure,
    miss_gallery,
)
from reports.timeline import axis_labels, runs, sequence_tracks, timeline_pages


def _detections():
    """Detector a on sequence s: a false alarm at (50, 40) in frames 0-11 (jitter
    1 px), scattered false alarms, and true positives; detector b: one false alarm."""
    rows = []
    for f in range(12):
        jitter = f % 2
        rows.append(("a", "s", f, 48.0 + jitter, 38.0, 52.0 + jitter, 42.0, 0.5 + f / 100, "fp"))
        rows.append(("a", "s", f, 10.0 * f, 100.0, 10.0 * f + 4, 104.0, 0.1, "fp"))
        rows.append(("a", "s", f, 0.0, 0.0, 4.0, 4.0, 0.9, "tp"))
    rows.append(("b", "s", 3, 50.0, 40.0, 54.0, 44.0, 0.7, "fp"))
    return pd.DataFrame(
        rows,
        columns=["detector", "sequence", "frame", "x0", "y0", "x1", "y1", "score", "status"],
    )


def test_a_false_alarm_repeated_at_one_place_is_one_cluster():
    dets = _detections()
    clusters, labels = false_alarm_clusters(dets, ClusterParams(radius_px=3, min_frames=10))
    assert len(clusters) == 1
    c = clusters.iloc[0]
    assert (c["detector"], c["sequence"], c["frames"]) == ("a", "s", 12)
    assert (c["first_frame"], c["last_frame"]) == (0, 11)
    assert (c["x"], c["y"]) == (50.5, 40.0)
    assert c["share"] == 12 / 24  # of detector a's 24 false alarms
    assert cluster_name(c) == "repeated at (50, 40) px in 12 frames"
    repeated = dets["x0"].isin([48.0, 49.0]) & (dets["detector"] == "a")
    assert (labels[repeated] == 0).all() and (labels[~repeated] == -1).all()
    # Fewer frames than min_frames: no cluster.
    assert len(false_alarm_clusters(dets, ClusterParams(radius_px=3, min_frames=13))[0]) == 0


def _jpeg(value):
    ok, buf = cv2.imencode(".jpg", np.full((32, 32, 3), value, np.uint8))
    assert ok
    return buf.tobytes()


def _crops(dets):
    fa = dets[dets["status"] != "tp"].copy()
    fa = pd.concat([fa, dets[dets["status"] == "tp"].head(1)])  # a TP crop: never shown
    out = fa.assign(kind="false_alarm", target=pd.array([pd.NA] * len(fa), dtype="Int64"))
    out = out.drop(columns="status")
    out["window_x"], out["window_y"], out["window_px"] = 0, 0, 32
    out["jpeg"] = [_jpeg(i % 255) for i in range(len(out))]
    return out.reset_index(drop=True)


def test_the_gallery_shows_the_highest_scoring_real_false_alarms_named():
    dets = _detections()
    clusters, labels = false_alarm_clusters(dets, ClusterParams(radius_px=3, min_frames=10))
    gallery = false_alarm_gallery(_crops(dets), dets, labels, clusters, "a", n=3)
    assert list(gallery["frame"]) == [11, 10, 9]  # scores 0.61, 0.60, 0.59; the TP is out
    assert gallery["label"].iloc[0] == (
        "s\nframe 11, score 0.61\nrepeated at (50, 40) px in 12 frames"
    )
    b = false_alarm_gallery(_crops(dets), dets, labels, clusters, "b")
    assert list(b["label"]) == ["s\nframe 3, score 0.7"]
    fig = gallery_figure(gallery, "a: false alarms", "red")
    assert len(fig.axes[0].images) == 3


def test_the_miss_gallery_lists_never_detected_targets_largest_first():
    first = pd.DataFrame(
        {
            "detector": ["a", "a", "a"],
            "sequence": ["s", "s", "t"],
            "target": [0, 1, 0],
            "detected": [False, True, False],
        }
    )
    crops = pd.DataFrame(
        {
            "detector": ["", "", ""],
            "sequence": ["s", "s", "t"],
            "frame": [5, 6, 7],
            "kind": ["target"] * 3,
            "target": pd.array([0, 1, 0], dtype="Int64"),
            "score": [np.nan] * 3,
            "x0": [10.0, 10, 10],
            "y0": [10.0, 10, 10],
            "x1": [14.0, 20, 30],
            "y1": [12.0, 20, 30],
            "window_x": [0, 0, 0],
            "window_y": [0, 0, 0],
            "window_px": [32, 32, 32],
            "jpeg": [_jpeg(1), _jpeg(2), _jpeg(3)],
        }
    )
    truth = pd.DataFrame(
        {"sequence": ["s", "s", "t"], "frame": [5, 6, 7], "target": [0, 1, 0],
         "range_m": [800.0, 300.0, np.nan]}
    )  # fmt: skip
    gallery, total = miss_gallery(crops, first, truth, "a")
    assert total == 2
    assert list(gallery["label"]) == ["t\nframe 7: 20 px, no range data", "s\nframe 5: 4 px, 800 m"]


def test_runs_and_timeline_tracks():
    assert runs(np.array([], bool)) == []
    assert runs(np.array([1, 1, 0, 0, 1], bool)) == [(0, 2), (4, 1)]
    frames = np.arange(5)
    targets = pd.DataFrame(
        {
            "detector": ["a"] * 3,
            "sequence": ["s"] * 3,
            "frame": [1, 2, 3],
            "counted": [True, True, False],
            "hit": [False, True, True],
        }
    )
    dets = pd.DataFrame({"detector": ["a", "a"], "sequence": ["s", "s"], "frame": [0, 0],
                         "status": ["fp", "fp"]})  # fmt: skip
    tracks = sequence_tracks("s", frames, targets, dets, ["a"])["a"]
    assert tracks["present"].tolist() == [False, True, True, False, False]
    assert tracks["detected"].tolist() == [False, False, True, False, False]
    assert tracks["false_alarm"].tolist() == [True, False, False, False, False]


def test_the_axis_shows_time_to_closest_approach_else_range_else_time():
    frames, times = np.arange(0, 31), np.arange(0, 31) / 10
    truth = pd.DataFrame({"frame": [10, 20], "ttc_s": [5.0, 4.0], "range_m": [500.0, 400.0]})
    labels, what = axis_labels(truth, frames, times, np.array([0, 30]))
    assert what == "frame / time to closest approach" and labels == ["0\n6.0 s", "30\n3.0 s"]
    labels, what = axis_labels(truth.assign(ttc_s=np.nan), frames, times, np.array([10, 30]))
    assert what == "frame / range" and labels == ["10\n500 m", "30\n"]
    blind = truth.assign(ttc_s=np.nan, range_m=np.nan)
    labels, what = axis_labels(blind, frames, times, np.array([30]))
    assert what == "frame / time" and labels == ["30\n3.0 s"]


def test_timeline_pages_hold_six_sequences_each():
    seqs = [f"s{i}" for i in range(7)]
    frames = pd.DataFrame(
        {"sequence": np.repeat(seqs, 4), "frame": np.tile(np.arange(4), 7), "t": 0.0}
    )
    truth = pd.DataFrame(columns=["sequence", "frame", "ttc_s", "range_m"])
    targets = pd.DataFrame(columns=["detector", "sequence", "frame", "counted", "hit"])
    dets = pd.DataFrame(columns=["detector", "sequence", "frame", "status"])
    pages = timeline_pages(seqs, frames, truth, targets, dets, ["a", "b"])
    assert len(pages) == 2
    titles = [ax.get_title() for ax in pages[1].axes if ax.get_title()]
    assert titles == ["s6"]
