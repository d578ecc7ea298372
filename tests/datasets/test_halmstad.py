import pickle
import shutil
import tomllib
import warnings

import numpy as np
import pandas as pd
import pytest

from datasets.halmstad import HalmstadParams
from datasets.model import DataWarning
from datasets.registry import create
from plumbing.params import ParamError
from tests.datasets.footage import BUNDLED, CHECKOUT, CLIPS, copy_clip, truncate


def test_default_root_is_the_bundled_clips_relative_to_the_checkout(monkeypatch):
    monkeypatch.chdir(CHECKOUT)
    ds = create("halmstad")
    assert ds.group_columns == ("label", "clip")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        seqs = ds.sequences()
    assert [s.id for s in seqs] == sorted(CLIPS)
    for s in seqs:
        assert s.meta == {"source": "halmstad", "clip": s.id, "label": "airplane"}
        assert (s.camera.width, s.camera.height, s.camera.fps, s.n_frames) == (
            640,
            512,
            30.0,
            CLIPS[s.id],
        )


def test_truth_has_one_row_per_labelled_frame_in_project_coordinates():
    seq = create("halmstad", root=str(BUNDLED), clips=["V_AIRPLANE_001"]).sequences()[0]
    truth = seq.truth()
    assert len(truth) == 327 and truth["frame"].tolist() == list(range(327))
    first = truth.iloc[0]
    # CSV row 0: 313.00,205.00,36.00,24.00 in MATLAB coordinates (pixel centres at integers).
    assert (first.x0, first.y0, first.x1, first.y1) == (312.5, 204.5, 348.5, 228.5)
    assert truth["sequence"].eq("V_AIRPLANE_001").all() and truth["target"].eq(0).all()
    assert truth["range_m"].isna().all() and truth["ttc_s"].isna().all()
    assert np.allclose(truth["t"], truth["frame"] / 30.0)


def test_the_label_box_lies_on_the_dark_airplane():
    # The airplane is darker than the overcast sky around it: the labelled box of
    # frame 0 is clearly darker on average than a ring of sky around it.
    seq = create("halmstad", root=str(BUNDLED), clips=["V_AIRPLANE_001"]).sequences()[0]
    frame = next(seq.frames())
    box = seq.truth().iloc[0]
    gray = frame.image.mean(axis=2)
    x0, y0, x1, y1 = (round(v) for v in (box.x0, box.y0, box.x1, box.y1))
    inside = gray[y0:y1, x0:x1].min()
    ring = gray[y0 - 20 : y1 + 20, x0 - 20 : x1 + 20].copy()
    ring[20:-20, 20:-20] = np.nan
    assert inside < np.nanmin(ring) - 20


def test_sequences_are_picklable_and_decode_after_unpickling():
    seq = create("halmstad", root=str(BUNDLED), clips=["V_AIRPLANE_006"]).sequences()[0]
    blob = pickle.dumps(seq)
    assert len(blob) < 2000  # a handle, not the footage
    clone = pickle.loads(blob)
    n = sum(1 for _ in clone.frames())
    assert n == 312
    pd.testing.assert_frame_equal(clone.truth(), seq.truth())


def test_selection_by_label_and_clip():
    with pytest.raises(ValueError, match=r"clips \['V_AIRPLANE_999'\] are not in .* found V_"):
        create("halmstad", root=str(BUNDLED), clips=["V_AIRPLANE_999"]).sequences()
    with pytest.raises(
        ValueError, match=r"no V_\*\.mp4 clip with a _LABELS\.csv file of the classes BIRD"
    ):
        create("halmstad", root=str(BUNDLED), labels=["BIRD"]).sequences()
    with pytest.raises(
        ParamError,
        match=r"HalmstadParams\.labels: must be a tuple whose elements are each one of "
        r"'AIRPLANE'.*got \('UFO',\)",
    ):
        create("halmstad", labels=["UFO"])
    with pytest.raises(ValueError, match=r"root folder .* does not exist"):
        create("halmstad", root="/no/such/folder").sequences()


def test_mat_only_and_unlabelled_clips_are_skipped_with_warnings(tmp_path):
    copy_clip("V_AIRPLANE_004", tmp_path)
    shutil.copy(BUNDLED / "V_AIRPLANE_006.mp4", tmp_path / "V_DRONE_002.mp4")
    (tmp_path / "V_DRONE_002_LABELS.mat").write_bytes(b"MATLAB 5.0 MAT-file")
    shutil.copy(BUNDLED / "V_AIRPLANE_006.mp4", tmp_path / "V_BIRD_003.mp4")
    shutil.copy(BUNDLED / "V_AIRPLANE_006.mp4", tmp_path / "V_KITE_001.mp4")
    with pytest.warns(DataWarning) as rec:
        seqs = create("halmstad", root=str(tmp_path)).sequences()
    messages = " | ".join(str(w.message) for w in rec)
    assert [s.id for s in seqs] == ["V_AIRPLANE_004"]
    assert "V_DRONE_002 has only the MATLAB label file" in messages
    assert "V_BIRD_003 has no label file" in messages
    assert "V_KITE_001.mp4' is not named V_<LABEL>_<NNN>" in messages
    (tmp_path / "V_AIRPLANE_004_LABELS.csv").unlink()
    with pytest.warns(DataWarning), pytest.raises(ValueError, match=r"1 clips have only \.mat"):
        create("halmstad", root=str(tmp_path)).sequences()


def test_labels_root_and_helicopter_label_mapping(tmp_path):
    videos, labels = tmp_path / "Video_V", tmp_path / "output_V"
    videos.mkdir()
    labels.mkdir()
    shutil.copy(BUNDLED / "V_AIRPLANE_004.mp4", videos / "V_HELICOPTER_010.mp4")
    text = (BUNDLED / "V_AIRPLANE_004_LABELS.csv").read_text().replace("AIRPLANE", "HELICOPTER")
    (labels / "V_HELICOPTER_010_LABELS.csv").write_text(text)
    ds = create("halmstad", root=str(videos), labels_root=str(labels))
    (seq,) = ds.sequences()
    assert seq.meta["label"] == "helicopter" and len(seq.truth()) == 319


def test_labels_for_frames_the_video_does_not_have_are_dropped_with_a_warning(tmp_path):
    copy_clip("V_AIRPLANE_006", tmp_path)
    csv = tmp_path / "V_AIRPLANE_006_LABELS.csv"
    extra = "".join(f"{k},AIRPLANE,100,100,10,10\n" for k in range(312, 316))
    csv.write_text(csv.read_text() + extra)
    (seq,) = create("halmstad", root=str(tmp_path)).sequences()
    with pytest.warns(DataWarning, match=r"4 label rows are for frames the video does not have"):
        truth = seq.truth()
    assert len(truth) == 312 and truth["frame"].max() == 311


def test_unknown_label_rows_are_dropped_with_a_warning(tmp_path):
    copy_clip("V_AIRPLANE_006", tmp_path)
    csv = tmp_path / "V_AIRPLANE_006_LABELS.csv"
    lines = csv.read_text().splitlines()
    lines[5] = lines[5].replace("AIRPLANE", "BALLOON")
    lines.append("0,BIRD,10,10,4,4")
    csv.write_text("\n".join(lines) + "\n")
    (seq,) = create("halmstad", root=str(tmp_path)).sequences()
    with pytest.warns(DataWarning, match=r"1 rows have labels \['BALLOON'\] \(first in frame 4\)"):
        truth = seq.truth()
    assert len(truth) == 312  # 311 airplane rows + the bird
    assert truth.loc[truth["frame"] == 0, "target"].tolist() == [0, 1]
    assert 4 not in truth["frame"].tolist()


def test_label_file_with_a_bad_row_names_file_and_line(tmp_path):
    copy_clip("V_AIRPLANE_004", tmp_path)
    csv = tmp_path / "V_AIRPLANE_004_LABELS.csv"
    lines = csv.read_text().splitlines()
    lines[10] = "9,AIRPLANE,172.75,oops,28.41,19.61"
    csv.write_text("\n".join(lines) + "\n")
    (seq,) = create("halmstad", root=str(tmp_path)).sequences()
    with pytest.raises(ValueError, match=r"V_AIRPLANE_004_LABELS\.csv', line 11: column 'y'"):
        seq.truth()


def test_truncated_clip_raises_naming_the_file(tmp_path):
    truncate(copy_clip("V_AIRPLANE_001", tmp_path), 0.6)
    with pytest.raises(ValueError, match=r"V_AIRPLANE_001\.mp4' cannot be opened"):
        create("halmstad", root=str(tmp_path)).sequences()


def test_config_dataset_section_creates_the_dataset(monkeypatch):
    monkeypatch.chdir(CHECKOUT)
    config = tomllib.loads((CHECKOUT / "experiments/configs/halmstad.toml").read_text())
    section = config["dataset"]
    ds = create(section["name"], seed=config["experiment"]["seed"], **section.get("params", {}))
    assert ds.params == HalmstadParams(split="test")
    assert [s.id for s in ds.sequences()] == sorted(CLIPS)
    assert config["metrics"]["match"]["rule"] == "paper" and config["detectors"]["names"] == "all"


VALIDATION = {
    "V_AIRPLANE_010": ("airplane", 323),
    "V_AIRPLANE_021": ("airplane", 319),
    "V_AIRPLANE_030": ("airplane", 320),
    "V_AIRPLANE_044": ("airplane", 304),
    "V_BIRD_010": ("bird", 317),
    "V_HELICOPTER_010": ("helicopter", 303),
}


def test_validation_split_reads_the_six_validation_clips_with_their_classes():
    seqs = create("halmstad", root=str(BUNDLED), split="validation").sequences()
    assert {s.id: (s.meta["label"], s.n_frames) for s in seqs} == VALIDATION


def test_test_split_and_the_default_read_the_three_original_clips(monkeypatch):
    assert [s.id for s in create("halmstad", root=str(BUNDLED), split="test").sequences()] == (
        sorted(CLIPS)
    )
    # "auto" on the bundled folder named absolutely is still the test split.
    assert [s.id for s in create("halmstad", root=str(BUNDLED)).sequences()] == sorted(CLIPS)


def test_split_all_reads_every_bundled_clip_and_auto_elsewhere_reads_every_clip(tmp_path):
    seqs = create("halmstad", root=str(BUNDLED), split="all").sequences()
    assert [s.id for s in seqs] == sorted([*CLIPS, *VALIDATION])
    copy_clip("V_AIRPLANE_004", tmp_path)
    copy_clip("V_BIRD_010", tmp_path)
    assert [s.id for s in create("halmstad", root=str(tmp_path)).sequences()] == [
        "V_AIRPLANE_004",
        "V_BIRD_010",
    ]


def test_explicit_clips_pick_validation_clips_from_the_bundled_folder():
    (seq,) = create("halmstad", root=str(BUNDLED), clips=["V_HELICOPTER_010"]).sequences()
    assert seq.meta["label"] == "helicopter"


def test_unknown_clip_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match=r"clips \['V_BIRD_999'\] are not in") as info:
        create("halmstad", root=str(BUNDLED), clips=["V_BIRD_999"]).sequences()
    for name in [*CLIPS, *VALIDATION]:
        assert name in str(info.value)


def test_a_named_split_missing_from_root_names_the_split_and_the_clips(tmp_path):
    copy_clip("V_AIRPLANE_004", tmp_path)
    with pytest.raises(
        ValueError, match=r"split 'validation': clips \['V_AIRPLANE_010'.*found V_AIRPLANE_004"
    ):
        create("halmstad", root=str(tmp_path), split="validation").sequences()


def test_bad_split_and_split_with_clips_are_errors():
    with pytest.raises(
        ParamError,
        match=r"parameter 'split': 'train' is not one of 'auto', 'test', 'validation', 'all'",
    ):
        create("halmstad", split="train")
    with pytest.raises(ParamError, match=r"^HalmstadParams\.split: must be one of 'auto', 'all'"):
        HalmstadParams(split="train")
    with pytest.raises(
        ValueError,
        match=r"^HalmstadParams\.clips: must be empty with split = 'test' \(give either clips or "
        r"a named split\), got \('V_AIRPLANE_001',\)$",
    ):
        HalmstadParams(clips=("V_AIRPLANE_001",), split="test")
