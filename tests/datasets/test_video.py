import pickle
import warnings

import cv2
import numpy as np
import pandas as pd
import pytest

from datasets.labels import read_halmstad_csv
from datasets.model import DataWarning
from datasets.registry import create
from datasets.video import sequence_id_from_name
from plumbing.params import ParamError
from tests.datasets.footage import BUNDLED, copy_clip, decode_all, mjpg_copy, truncate


def _simple_csv_from_halmstad(src, dest, extra_rows=""):
    df = read_halmstad_csv(src)
    out = pd.DataFrame(
        {
            "frame": df["frame"],
            "x": df["x0"],
            "y": df["y0"],
            "width": df["x1"] - df["x0"],
            "height": df["y1"] - df["y0"],
            "label": "airplane",
        }
    )
    dest.write_text(out.to_csv(index=False) + extra_rows)
    return dest


def test_video_file_with_simple_csv_labels(tmp_path):
    labels = _simple_csv_from_halmstad(
        BUNDLED / "V_AIRPLANE_004_LABELS.csv", tmp_path / "labels.csv"
    )
    ds = create("video", path=str(BUNDLED / "V_AIRPLANE_004.mp4"), labels=str(labels))
    assert ds.group_columns == ("clip",)
    (seq,) = ds.sequences()
    assert seq.id == "V_AIRPLANE_004"
    assert seq.meta == {"source": "video", "clip": "V_AIRPLANE_004"}
    assert (seq.camera.size, seq.camera.fps, seq.n_frames) == ((640, 512), 30.0, 319)
    halmstad = create("halmstad", root=str(BUNDLED), clips=["V_AIRPLANE_004"]).sequences()[0]
    pd.testing.assert_frame_equal(seq.truth(), halmstad.truth())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sum(1 for _ in seq.frames()) == 319


def test_video_labels_for_frames_the_video_does_not_have(tmp_path):
    labels = _simple_csv_from_halmstad(
        BUNDLED / "V_AIRPLANE_006_LABELS.csv",
        tmp_path / "labels.csv",
        extra_rows="400,10,10,5,5,airplane\n",
    )
    (seq,) = create(
        "video", path=str(BUNDLED / "V_AIRPLANE_006.mp4"), labels=str(labels)
    ).sequences()
    with pytest.warns(DataWarning, match=r"labels go up to frame 400\); those rows are dropped"):
        truth = seq.truth()
    assert len(truth) == 312


def test_video_with_mot_labels_and_an_explicit_id_and_fps(tmp_path):
    gt = tmp_path / "gt.txt"
    gt.write_text("1,3,11,21,5,4,1,1,1\n2,3,12,21,5,4,1,1,0.25\n")
    ds = create(
        "video",
        path=str(BUNDLED / "V_AIRPLANE_006.mp4"),
        labels=str(gt),
        sequence_id="my-clip",
        fps=15.0,
    )
    (seq,) = ds.sequences()
    truth = seq.truth()
    assert seq.id == "my-clip" and seq.camera.fps == 15.0
    assert truth[["frame", "target", "x0", "y0", "x1", "y1", "visible"]].to_numpy().tolist() == [
        [0, 3, 10, 20, 15, 24, 1.0],
        [1, 3, 11, 20, 16, 24, 0.25],
    ]
    assert truth["t"].tolist() == [0.0, 1 / 15]


def test_video_without_labels_has_empty_truth():
    (seq,) = create("video", path=str(BUNDLED / "V_AIRPLANE_006.mp4")).sequences()
    truth = seq.truth()
    assert truth.empty and "range_m" in truth.columns


def test_truncated_video_raises_naming_the_file(tmp_path):
    video = truncate(copy_clip("V_AIRPLANE_006", tmp_path, labels=False), 0.9)
    ds = create("video", path=str(video))
    with pytest.raises(ValueError, match=r"V_AIRPLANE_006\.mp4' cannot be opened"):
        ds.sequences()


def test_truncated_avi_streams_what_it_has_and_warns(tmp_path):
    video = mjpg_copy(tmp_path / "clip.avi", n_frames=30)
    truncate(video, 0.7)
    (seq,) = create("video", path=str(video)).sequences()
    assert seq.n_frames == 30
    with pytest.warns(DataWarning, match="decoding stopped at frame"):
        indices = [f.index for f in seq.frames()]
    assert 0 < len(indices) < 30 and indices == list(range(len(indices)))


def _image_folder(tmp_path, n=6, skip=(), size=(40, 30)):
    folder = tmp_path / "frames"
    folder.mkdir()
    for k in range(n):
        if k in skip:
            continue
        image = np.full((size[1], size[0], 3), 30 * k, np.uint8)
        cv2.imwrite(str(folder / f"frame{k + 1:04d}.png"), image)
    return folder


def test_image_folder_with_a_missing_and_an_unreadable_frame(tmp_path):
    folder = _image_folder(tmp_path, skip=(2,))
    (folder / "frame0005.png").write_bytes(b"not a png")
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,x,y,width,height\n0,1,1,5,5\n2,1,1,5,5\n9,1,1,5,5\n")
    ds = create("video", path=str(folder), labels=str(labels), fps=10.0)
    (seq,) = ds.sequences()
    assert seq.id == "frames" and seq.n_frames == 6 and seq.camera.size == (40, 30)
    with pytest.warns(DataWarning) as rec:
        frames = list(seq.frames())
    messages = " | ".join(str(w.message) for w in rec)
    assert "no image file for frames 2" in messages
    assert "frame0005.png' (frame 4) cannot be decoded" in messages
    assert [f.index for f in frames] == [0, 1, 3, 5]
    assert [int(f.image[0, 0, 0]) for f in frames] == [0, 30, 90, 150]
    assert [f.t for f in frames] == [0.0, 0.1, 0.3, 0.5]
    # Frame 2 has a label but no image: its label stays (the frame exists, it is
    # only unreadable); frame 9 is beyond the folder's numbering and is dropped.
    with pytest.warns(DataWarning, match="1 label rows are for frames the video does not have"):
        assert seq.truth()["frame"].tolist() == [0, 2]


def test_image_folder_needs_fps_and_a_readable_image(tmp_path):
    folder = _image_folder(tmp_path, n=2)
    with pytest.raises(ValueError, match="set the frame rate"):
        create("video", path=str(folder)).sequences()
    for p in folder.iterdir():
        p.write_bytes(b"broken")
    with pytest.raises(ValueError, match="no image file can be read"):
        create("video", path=str(folder), fps=5.0).sequences()


def test_video_params_errors():
    with pytest.raises(ValueError, match="parameter 'path' is required"):
        create("video")
    with pytest.raises(
        ParamError, match=r"VideoParams\.hfov_deg: must be in \(0, 180\), got 200\.0"
    ):
        create("video", path="x.mp4", hfov_deg=200.0)
    with pytest.raises(ParamError, match="is not one of 'auto', 'csv', 'mot'"):
        create("video", path="x.mp4", labels_format="yolo")
    with pytest.raises(ValueError, match="does not exist"):
        create("video", path="/no/such/video.mp4").sequences()
    with pytest.raises(ValueError, match=r"label file '/no/labels\.csv' does not exist"):
        create(
            "video", path=str(BUNDLED / "V_AIRPLANE_006.mp4"), labels="/no/labels.csv"
        ).sequences()


def test_sequence_id_from_name():
    assert sequence_id_from_name("my clip (2).mp4") == "my_clip_2_.mp4"
    assert sequence_id_from_name("???") == "sequence"


def test_frames_match_direct_decoding_and_are_read_only(tmp_path):
    video = mjpg_copy(tmp_path / "clip.avi", n_frames=8)
    (seq,) = create("video", path=str(video)).sequences()
    seq = pickle.loads(pickle.dumps(seq))
    reference = decode_all(video)
    frames = list(seq.frames())
    assert len(frames) == 8
    for f, ref in zip(frames, reference, strict=True):
        assert not f.image.flags.writeable
        np.testing.assert_array_equal(f.image, ref)
