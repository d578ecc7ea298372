import numpy as np
import pytest

from datasets.labels import (
    labels_to_truth,
    read_halmstad_csv,
    read_labels,
    read_mot,
    read_simple_csv,
    sniff_format,
)
from datasets.model import Camera, DataWarning
from datasets.truth import TRUTH_COLUMNS


def _write(tmp_path, text, name="labels.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_simple_csv_known_answer(tmp_path):
    path = _write(
        tmp_path,
        "frame,x,y,width,height,label\n0,10,20,5,4,plane\n\n2,1.5,2.5,3,3,bird\n2,7,8,1,2,plane\n",
    )
    df = read_simple_csv(path)
    assert df["frame"].tolist() == [0, 2, 2]
    assert df["target"].tolist() == [0, 0, 1]  # numbered within each frame, file order
    assert df[["x0", "y0", "x1", "y1"]].to_numpy().tolist() == [
        [10, 20, 15, 24],
        [1.5, 2.5, 4.5, 5.5],
        [7, 8, 8, 10],
    ]
    assert df["label"].tolist() == ["plane", "bird", "plane"]
    assert (df["visible"] == 1.0).all()


def test_simple_csv_without_label_column(tmp_path):
    df = read_simple_csv(_write(tmp_path, "frame,x,y,width,height\n3,0,0,2,2\n"))
    assert df["frame"].tolist() == [3] and df["label"].tolist() == [""]


def test_mot_known_answer_one_based_frames_and_pixels(tmp_path):
    path = _write(
        tmp_path,
        "1,7,11,21,5,4,1,1,0.5\n1,8,1,1,2,2,0,1,1.0\n3,7,12,21,5,4,1,1,1.0\n",
        "gt.txt",
    )
    df = read_mot(path)
    # conf 0 is MOTChallenge's "ignore": dropped.
    assert df["frame"].tolist() == [0, 2]
    assert df["target"].tolist() == [7, 7]
    assert df[["x0", "y0", "x1", "y1"]].to_numpy().tolist() == [[10, 20, 15, 24], [11, 20, 16, 24]]
    assert df["visible"].tolist() == [0.5, 1.0]


def test_mot_results_file_without_visibility(tmp_path):
    df = read_mot(_write(tmp_path, "2,1,5,5,3,3,0.9,-1,-1,-1\n", "det.txt"))
    assert df["frame"].tolist() == [1] and df["visible"].tolist() == [1.0]


def test_halmstad_csv_shifts_matlab_coordinates_by_half_a_pixel(tmp_path):
    df = read_halmstad_csv(
        _write(tmp_path, "frame,label,x,y,width,height\n0,AIRPLANE,313.00,205.00,36.00,24.00\n")
    )
    assert df[["x0", "y0", "x1", "y1"]].to_numpy().tolist() == [[312.5, 204.5, 348.5, 228.5]]
    assert df["label"].tolist() == ["AIRPLANE"]


@pytest.mark.parametrize(
    "reader, text, message",
    [
        (read_simple_csv, "frame,x,y,width,height\n0,1,2,3\n", r"line 2: expected 5 fields, got 4"),
        (
            read_simple_csv,
            "frame,x,y,width,height\n0,1,2,3,4\n1,a,2,3,4\n",
            r"line 3: column 'x' must be a finite number, got 'a'",
        ),
        (
            read_simple_csv,
            "frame,x,y,width,height\n0,1,2,nan,4\n",
            r"line 2: column 'width' must be a finite number",
        ),
        (
            read_simple_csv,
            "frame,x,y,width,height\n0,1,2,0,4\n",
            r"line 2: width and height must be > 0",
        ),
        (
            read_simple_csv,
            "frame,x,y,width,height\n1.5,1,2,3,4\n",
            r"line 2: frame must be a whole number >= 0",
        ),
        (read_simple_csv, "frame,x,y,w,h\n", r"line 1: header must be 'frame,x,y,width,height'"),
        (read_simple_csv, "", r"is empty"),
        (read_mot, "0,1,5,5,3,3,1\n", r"line 1: frame must be a whole number >= 0 \(counted"),
        (read_mot, "1,1,5,5,3,3,1\n1,1,6,6,3,3,1\n", r"line 2: id 1 appears twice in frame 1"),
        (read_mot, "1,1.5,5,5,3,3,1\n", r"line 1: id must be a whole number"),
        (read_mot, "1,1,5,5,3,3,1,1,1.5\n", r"line 1: visibility must be in \[0, 1\]"),
        (read_mot, "1,1,5,5\n", r"line 1: expected 6 or 7 or 8 or 9 or 10 fields, got 4"),
        (
            read_halmstad_csv,
            "frame,x,y,width,height,label\n",
            r"header must be 'frame,label,x,y,width,height'",
        ),
    ],
)
def test_bad_rows_raise_naming_file_line_and_column(tmp_path, reader, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ValueError, match=message) as exc:
        reader(path)
    assert str(path) in str(exc.value)


def test_missing_and_binary_label_files(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_simple_csv(tmp_path / "none.csv")
    binary = tmp_path / "bin.csv"
    binary.write_bytes(bytes(range(128, 256)))
    with pytest.raises(ValueError, match="not a readable CSV text file"):
        read_simple_csv(binary)


def test_sniff_and_dispatch(tmp_path):
    csv_path = _write(tmp_path, "frame,x,y,width,height\n0,1,1,2,2\n", "a.csv")
    mot_path = _write(tmp_path, "1,1,2,2,2,2,1\n", "b.txt")
    assert sniff_format(csv_path) == "csv" and sniff_format(mot_path) == "mot"
    a, b = read_labels(csv_path, "auto"), read_labels(mot_path, "auto")
    assert a[["x0", "y0", "x1", "y1"]].to_numpy().tolist() == [[1, 1, 3, 3]]
    assert b[["x0", "y0", "x1", "y1"]].to_numpy().tolist() == [[1, 1, 3, 3]]
    with pytest.raises(ValueError, match="is not one of auto, csv, mot, halmstad"):
        read_labels(csv_path, "yolo")


CAM = Camera.from_fov(100, 80, 60.0, 20.0)


def test_labels_to_truth_clips_and_drops_frames_the_video_does_not_have(tmp_path):
    labels = read_simple_csv(
        _write(
            tmp_path,
            "frame,x,y,width,height\n0,-5,10,10,10\n1,95,75,10,10\n4,10,10,5,5\n7,10,10,5,5\n",
        )
    )
    with pytest.warns(DataWarning, match=r"2 label rows are for frames the video does not have"):
        truth = labels_to_truth(labels, sequence="s", camera=CAM, n_frames=4, where="video v")
    assert list(truth.columns) == list(TRUTH_COLUMNS)
    assert truth["frame"].tolist() == [0, 1]
    assert truth[["x0", "y0", "x1", "y1"]].to_numpy().tolist() == [
        [0, 10, 5, 20],
        [95, 75, 100, 80],
    ]
    assert truth["t"].tolist() == [0.0, 0.05]
    assert truth["range_m"].isna().all() and truth["ttc_s"].isna().all()
    assert not truth["collision"].any() and (truth["visible"] == 1.0).all()


def test_labels_to_truth_drops_boxes_outside_the_image(tmp_path):
    labels = read_simple_csv(
        _write(tmp_path, "frame,x,y,width,height\n0,200,10,10,10\n1,10,10,5,5\n")
    )
    with pytest.warns(DataWarning, match=r"1 label boxes lie entirely outside the 100x80 image"):
        truth = labels_to_truth(labels, sequence="s", camera=CAM, n_frames=None, where="w")
    assert truth["frame"].tolist() == [1]
    np.testing.assert_array_equal(truth["target"], [0])
