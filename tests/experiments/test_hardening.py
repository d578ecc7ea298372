"""Bad input and collisions, end to end through ``python -m experiments run``
(README, "Reliability"; the rest is in test_containment and test_dask).

Each test reproduces what a deliberately broken input did on main and checks
the named error, the exit code and that nothing is written where it must not be.
"""

import json
import math

import cv2
import pandas as pd
import pytest

from datasets.aot import load_groundtruth, parse_flight
from datasets.decoding import list_image_files
from datasets.labels import read_mot, read_simple_csv
from experiments.cli import main
from experiments.config import ConfigError, check_name
from experiments.store import ResultStore
from tests.datasets.footage import aot_flight, gray_frame, mjpg_copy, truncate, write_aot
from tests.experiments.test_run import _config

# -- item 1: nothing is written outside --out ---------------------------------------


@pytest.mark.parametrize("name", ["..", ".", "../../../../escaped_variant", "a/b", "-x", ""])
def test_names_that_would_be_paths_elsewhere_are_refused(name):
    with pytest.raises(ConfigError, match="must be a plain file name"):
        check_name(name, "variant name")


def test_a_variant_named_like_a_path_is_refused_and_nothing_is_written(tmp_path, capsys):
    extra = '[detectors.variants."../../../../escaped_variant"]\nbase = "frame-diff"\n'
    config = _config(tmp_path, names=("../../../../escaped_variant",), extra=extra)
    before = set(tmp_path.parent.rglob("*"))
    code = main(["run", "all", "--config", str(config), "--out", str(tmp_path / "out")])
    assert code == 2
    err = capsys.readouterr().err
    assert "variant name '../../../../escaped_variant' must be a plain file name" in err
    assert set(tmp_path.parent.rglob("*")) == before


def _image_folder(root, n=6, names=None):
    folder = root / "frames"
    folder.mkdir(parents=True)
    for k, name in enumerate(names or [f"f_{k}.png" for k in range(n)]):
        cv2.imwrite(str(folder / name), gray_frame(k))
    return folder


def _video_config(tmp_path, folder, labels=None, extra=""):
    path = tmp_path / "video.toml"
    lines = [
        '[experiment]\nname = "footage"\n[dataset]\nname = "video"\n[dataset.params]',
        f"path = {json.dumps(str(folder))}\nfps = 10.0",
    ]
    if labels is not None:
        lines.append(f"labels = {json.dumps(str(labels))}")
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def _run(config, out, *more):
    return main(["run", "frame-diff", "--config", str(config), "--out", str(out), *more])


def test_a_sequence_id_of_dotdot_is_refused(tmp_path, capsys):
    config = _video_config(tmp_path, _image_folder(tmp_path), extra='sequence_id = ".."\n')
    assert _run(config, tmp_path / "out") == 2
    assert "sequence id '..' must be a non-empty string" in capsys.readouterr().err
    assert not (tmp_path / "out" / "manifest.json").exists()


def test_store_paths_stay_inside_the_root(tmp_path):
    store = ResultStore(tmp_path / "out")
    assert store.detections_path("det", "seq") == tmp_path / "out" / "detections/det/seq.parquet"
    for detector, sequence in [("..", "seq"), ("det", ".."), ("a/b", "seq"), ("det", "../x")]:
        with pytest.raises(ValueError, match="is not a plain file name"):
            store.detections_path(detector, sequence)
    # A directory of the store that is a link to elsewhere is not followed.
    (tmp_path / "out").mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "out" / "timings").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="resolves outside the output directory"):
        store.timings_path("det", "seq")


def test_an_aot_image_name_outside_the_flight_folder_is_refused(tmp_path):
    flight = aot_flight(n_frames=3)
    flight["entities"][1]["img_name"] = "../../../secret.png"
    with pytest.raises(ValueError, match=r"entity 1: field 'img_name' must be a file name inside"):
        parse_flight("f", flight, "AOT ground truth 'g.json'", 60.0)


# -- items 2 and 9: a job that fails on bad input ----------------------------------


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("frame,x,y\n0,1,1\n", "line 1: header must be 'frame,x,y,width,height'"),
        ("frame,x,y,width,height\n0,1,nan,4,4\n", "line 2: column 'y' must be a finite number"),
        ("frame,x,y,width,height\n0,1,1,-4,4\n", "line 2: width and height must be > 0"),
        ("frame,x,y,width,height\n0,1,1,4,4\n1,1,1\n", "line 3: expected 5 fields, got 3"),
        ("", "is empty (expected a header line)"),
        (
            "frame,label,x,y,width,height\n0,AIRPLANE,1,1,4,4\n",
            'that is the Halmstad form: labels_format = "halmstad" reads it',
        ),
    ],
)
def test_malformed_labels_are_reported_with_file_and_line_and_exit_2(
    tmp_path, capsys, text, fragment
):
    labels = tmp_path / "labels.csv"
    labels.write_text(text)
    # "csv": with "auto" an empty file is taken as a MOTChallenge file without boxes.
    extra = 'labels_format = "csv"\n'
    config = _video_config(tmp_path, _image_folder(tmp_path), labels, extra=extra)
    assert _run(config, tmp_path / "out", "--jobs", "1") == 2
    err = capsys.readouterr().err
    assert (
        "FAILED dataset/frames: dataset error in sequence 'frames': ValueError: "
        f"label file {str(labels)!r}" in err
    )
    assert fragment in err
    assert "no detector finished on any sequence: no tables or report written" in err
    assert "counts table" not in err
    if not text:
        assert main(["report", str(tmp_path / "out")]) == 1
        assert "no detector finished on any sequence" in capsys.readouterr().err


TWO_SEQUENCES = """
from dataclasses import dataclass

import numpy as np

from datasets.labels import labels_to_truth, read_labels
from datasets.memory import InMemorySequence
from datasets.model import Camera


@dataclass(frozen=True)
class P:
    labels: str = ""


class BadLabels(InMemorySequence):
    def __init__(self, id, camera, images, labels):
        super().__init__(id, camera, images)
        self.labels = labels

    def truth(self):
        labels = read_labels(self.labels, "csv")
        return labels_to_truth(labels, sequence=self.id, camera=self.camera, n_frames=4, where="x")


class TwoSequences:
    Params = P
    group_columns = ()

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else P()

    def sequences(self):
        camera = Camera.from_fov(64, 48, 50.0, 10.0)
        images = [np.full((48, 64, 3), 20 * k, np.uint8) for k in range(4)]
        bad = BadLabels("bad", camera, images, self.params.labels)
        return [InMemorySequence("good", camera, images), bad]
"""


def test_tables_are_built_from_the_sequences_that_finished(tmp_path, capsys, plugin_dist):
    plugin_dist(
        "airprox-two",
        {"two_sequences": TWO_SEQUENCES},
        {"airprox.datasets": {"two": "two_sequences:TwoSequences"}},
    )
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,x,y,width,height\n0,1,1,4,4\n2,1\n")
    config = tmp_path / "two.toml"
    config.write_text(
        f'[dataset]\nname = "two"\n[dataset.params]\nlabels = {json.dumps(str(labels))}\n'
    )
    out = tmp_path / "out"
    assert (
        main(["run", "frame-diff", "--config", str(config), "--out", str(out), "--no-report"]) == 2
    )
    err = capsys.readouterr().err
    assert (
        "FAILED dataset/bad: dataset error in sequence 'bad': ValueError: label file "
        f"{str(labels)!r}, line 3: expected 5 fields, got 2" in err
    )
    comparison = pd.read_csv(out / "tables" / "comparison.csv", index_col="detector")
    assert comparison.loc["frame-diff", "tn"] + comparison.loc["frame-diff", "fp"] > 0
    frames = pd.read_parquet(out / "sequences" / "good" / "frames.parquet")
    assert list(frames["frame"]) == [0, 1, 2, 3]
    assert not (out / "sequences" / "bad").exists()


def test_a_detector_failure_alone_exits_1(tmp_path, plugin_dist, capsys):
    from tests.experiments.plugins import install_broken

    install_broken(plugin_dist)
    config = _config(tmp_path, names=("frame-diff", "raises"), motions=("diagonal",), n_frames=4)
    assert (
        main(["run", "all", "--config", str(config), "--out", str(tmp_path / "o"), "--no-report"])
        == 1
    )
    assert "FAILED raises/synthetic-diagonal" in capsys.readouterr().err


# -- item 3: a video that stops in the middle ---------------------------------------


def test_truth_of_frames_never_decoded_is_dropped_with_a_warning(tmp_path, capsys):
    video = truncate(mjpg_copy(tmp_path / "clip.avi", n_frames=30), 0.6)
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,x,y,width,height\n" + "".join(f"{k},100,100,8,6\n" for k in range(30)))
    config = _video_config(tmp_path, video, labels)
    out = tmp_path / "out"
    assert _run(config, out, "--no-report") == 0
    err = capsys.readouterr().err
    assert "decoding stopped at frame" in err
    frames = pd.read_parquet(out / "sequences" / "clip" / "frames.parquet")
    truth = pd.read_parquet(out / "sequences" / "clip" / "truth.parquet")
    decoded = len(frames)
    assert 0 < decoded < 30 and list(truth["frame"]) == list(range(decoded))
    assert (
        f"sequence 'clip': {30 - decoded} truth rows are for {30 - decoded} frames that were not "
        f"decoded (first {decoded}, last 29); they are dropped"
    ) in err
    assert (out / "tables" / "comparison.csv").is_file()


# -- item 4: numbers out of range ----------------------------------------------------


def test_a_label_frame_beyond_the_limit_is_an_error_not_a_wrapped_integer(tmp_path):
    labels = tmp_path / "labels.csv"
    labels.write_text("frame,x,y,width,height\n0,1,1,4,4\n1e20,1,1,4,4\n")
    with pytest.raises(ValueError, match=r"line 3: frame '1e20' is beyond the largest accepted"):
        read_simple_csv(labels)
    mot = tmp_path / "gt.txt"
    mot.write_text("1,1,5,5,3,3,1\n1e20,1,5,5,3,3,1\n")
    with pytest.raises(ValueError, match=r"line 2: frame '1e20' is beyond the largest accepted"):
        read_mot(mot)
    mot.write_text("1,1e20,5,5,3,3,1\n")
    with pytest.raises(ValueError, match=r"line 1: id must be a whole number of at most 2\*\*53"):
        read_mot(mot)


@pytest.mark.parametrize(
    ("frame", "fragment"),
    [
        (10**8, "field 'frame' is 100000000, beyond the largest accepted frame number"),
        (1e300, "field 'frame' is 1e+300, beyond the largest accepted frame number"),
        (math.inf, "field 'frame' must be a whole number >= 0, got inf"),
        (math.nan, "field 'frame' must be a whole number >= 0, got nan"),
    ],
)
def test_aot_frames_out_of_range_are_named_errors(frame, fragment):
    flight = aot_flight(n_frames=3)
    flight["entities"][2]["blob"]["frame"] = frame
    with pytest.raises(ValueError, match="entity 2 blob: " + fragment.replace("+", r"\+")):
        parse_flight("f", flight, "AOT ground truth 'g.json'", 60.0)


def test_aot_json_nested_too_deeply_names_the_file(tmp_path):
    root = write_aot(
        tmp_path / "part", {}, text='{"samples": ' + "[" * 100_000 + "]" * 100_000 + "}"
    )
    with pytest.raises(ValueError, match=r"groundtruth.json' is nested too deeply to parse"):
        load_groundtruth(root)


def test_image_numbers_far_apart_are_refused_before_any_work(tmp_path, capsys):
    folder = _image_folder(tmp_path, names=["f_0.png", "f_100000000.png"])
    with pytest.raises(ValueError, match=r"file 'f_100000000.png' has number 100000000"):
        list_image_files(folder)
    assert _run(_video_config(tmp_path, folder), tmp_path / "out") == 2
    assert "at most 10000000 are accepted" in capsys.readouterr().err


def test_a_long_gap_in_the_numbering_is_reported_in_constant_memory(tmp_path):
    from datasets.decoding import read_images

    folder = _image_folder(tmp_path, names=["f_0.png", "f_9000000.png"])
    files, n_frames = list_image_files(folder)
    with pytest.warns(Warning, match=r"no image file for frames 1-8999999;"):
        indices = [i for i, _ in read_images(files, size=(64, 48), n_frames=n_frames, where="w")]
    assert indices == [0, 9_000_000]


# -- item 8: leftovers and collisions -----------------------------------------------


def test_stale_temporaries_of_our_naming_are_removed_on_start(tmp_path, capsys):
    config = _config(tmp_path, names=("frame-diff",), motions=("diagonal",), n_frames=4)
    out = tmp_path / "out"
    stale = [
        out / ".report.pdf.k2j_9x0q.tmp",
        out / "sequences" / "s" / ".truth.parquet.abcdefgh.tmp",
    ]
    kept = [out / ".notes.tmp", out / "mine.abcdefgh.tmp", out / "report.pdf.tmp"]
    for path in stale + kept:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x")
    assert main(["run", "all", "--config", str(config), "--out", str(out), "--no-report"]) == 0
    err = capsys.readouterr().err
    for path in stale:
        assert not path.exists() and f"removed {path}, left by a run that was stopped" in err
    assert all(path.exists() for path in kept)


def test_a_second_experiment_into_the_same_folder_is_refused_unless_forced(tmp_path, capsys):
    out = tmp_path / "out"
    first = _config(tmp_path, names=("frame-diff",), motions=("diagonal",), n_frames=4)
    assert main(["run", "all", "--config", str(first), "--out", str(out), "--no-report"]) == 0
    old = out / "detections" / "frame-diff" / "synthetic-diagonal.parquet"
    assert old.is_file()
    second = _video_config(tmp_path, _image_folder(tmp_path, n=4))
    manifest = (out / "manifest.json").read_bytes()
    assert _run(second, out, "--no-report") == 2
    err = capsys.readouterr().err
    assert (
        f"output directory {out} holds the results of experiment 'tiny' (dataset 'synthetic'" in err
    )
    assert "give another --out, or --force to replace its results" in err
    assert (out / "manifest.json").read_bytes() == manifest and old.is_file()

    assert _run(second, out, "--no-report", "--force") == 0
    assert json.loads((out / "manifest.json").read_text())["experiment"]["name"] == "footage"
    assert not old.exists() and not (out / "sequences" / "synthetic-diagonal").exists()
    assert list(pd.read_csv(out / "tables" / "comparison.csv")["detector"]) == ["frame-diff"]
    # The same experiment again is its own folder: no question asked.
    assert _run(second, out, "--no-report") == 0


def test_halmstad_reader_hint_through_the_video_dataset(tmp_path):
    labels = tmp_path / "x.csv"
    labels.write_text("frame,label,x,y,width,height\n0,AIRPLANE,1,1,4,4\n")
    with pytest.raises(ValueError, match='labels_format = "halmstad" reads it'):
        read_simple_csv(labels)
