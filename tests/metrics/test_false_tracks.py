"""False tracks: id runs and overlap links, hand-worked."""

import numpy as np
import pandas as pd
import pytest

from metrics.false_tracks import TrackParams, false_tracks, link_tracks


def dets(frames, x0, track=None, detector="d", sequence="s", width=3.0, score=None):
    n = len(frames)
    return pd.DataFrame(
        {
            "detector": detector,
            "sequence": sequence,
            "frame": frames,
            "x0": np.asarray(x0, float),
            "y0": 0.0,
            "x1": np.asarray(x0, float) + width,
            "y1": 3.0,
            "score": np.linspace(0.1, 0.9, n) if score is None else score,
            "track": pd.array([None] * n if track is None else track, dtype="Int64"),
        }
    )


def test_track_id_runs_split_at_gaps():
    d = dets([0, 1, 2, 4, 0, 1], [0, 0, 0, 0, 50, 50], track=[7, 7, 7, 7, 8, 8])
    labels = link_tracks(d)
    assert labels[0] == labels[1] == labels[2]
    assert labels[3] != labels[2]  # frame 2 -> 4 is a gap of 2 > max_gap_frames 1
    assert labels[4] == labels[5] != labels[0]
    assert link_tracks(d, TrackParams(max_gap_frames=2))[3] == labels[0]


def test_overlap_links_moving_blob_and_separates_far_ones():
    # A 3 px blob moving 4 px a frame: 1 px apart, linked by the 2 px margin.
    d = dets([0, 1, 2, 0], [0, 4, 8, 200])
    labels = link_tracks(d)
    assert labels[0] == labels[1] == labels[2] != labels[3]
    assert len(set(link_tracks(d, TrackParams(link_margin_px=0.0)))) == 4
    tracks = false_tracks(d)
    assert tracks["detections"].tolist() == [3, 1]
    assert tracks["peak_score"].tolist() == pytest.approx([d["score"][2], d["score"][3]])
    assert set(tracks["linked_by"]) == {"overlap"}


def test_same_frame_overlaps_do_not_link_and_sequences_never_mix():
    d = pd.concat([dets([0, 0], [0, 1]), dets([1], [0], sequence="t")], ignore_index=True)
    assert len(set(link_tracks(d))) == 3


def test_splitting_blob_stays_one_track():
    d = dets([0, 1, 1], [10, 8, 12])
    assert len(set(link_tracks(d))) == 1


def test_empty_and_bad_params():
    assert len(false_tracks(dets([], []))) == 0
    with pytest.raises(ValueError, match=r"^TrackParams\.max_gap_frames: must be an integer >= 1"):
        TrackParams(max_gap_frames=0)
    with pytest.raises(ValueError, match=r"^TrackParams\.link_margin_px: must be .* >= 0, got -1$"):
        TrackParams(link_margin_px=-1)
