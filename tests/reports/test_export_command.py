"""``python -m experiments export DIR --format mot|aot`` on stored results."""

import configparser
import json

import pandas as pd

from datasets.labels import read_mot
from experiments.cli import main
from experiments.scoring import load_results


def test_mot_export_holds_the_stored_detections_and_truth(tiny_report, tmp_path, capsys):
    out = tmp_path / "mot"
    assert main(["export", str(tiny_report), "--format", "mot", "--out", str(out)]) == 0
    assert "exported cmo-hmm, frame-diff (3 sequences)" in capsys.readouterr().err
    results = load_results(tiny_report)
    bench = out / "gt" / "mot_challenge" / "AIRPROX-test"
    ini = configparser.ConfigParser()
    ini.read(bench / "synthetic-diagonal" / "seqinfo.ini")
    # The synthetic clips: 160 x 120 px, 30 frames (the config of the fixture).
    assert (ini["Sequence"]["imWidth"], ini["Sequence"]["imHeight"]) == ("160", "120")
    assert ini["Sequence"]["seqLength"] == "30"
    for detector in ("frame-diff", "cmo-hmm"):
        path = out / "trackers" / "mot_challenge" / "AIRPROX-test" / detector / "data"
        stored = results.detections[
            (results.detections["detector"] == detector)
            & (results.detections["sequence"] == "synthetic-diagonal")
        ]
        text = (path / "synthetic-diagonal.txt").read_text()
        if stored.empty:  # a detector that found nothing still has its (empty) file
            assert text == ""
            continue
        lines = pd.read_csv(path / "synthetic-diagonal.txt", header=None)
        assert len(lines) == len(stored)
        # MOTChallenge counts frames and pixels from 1.
        assert sorted(lines[0]) == sorted(stored["frame"] + 1)
        assert sorted(lines[2]) == sorted(stored["x0"] + 1.0)
    gt = read_mot(bench / "synthetic-diagonal" / "gt" / "gt.txt")
    truth = results.truth[results.truth["sequence"] == "synthetic-diagonal"]
    assert len(gt) == len(truth) and sorted(gt["x0"]) == sorted(truth["x0"])


def test_aot_export_names_the_same_images_in_results_and_groundtruth(tiny_report, tmp_path):
    out = tmp_path / "aot"
    assert main(["export", str(tiny_report), "--format", "aot", "--out", str(out)]) == 0
    results = load_results(tiny_report)
    records = json.loads((out / "frame-diff.json").read_text())
    n_boxes = sum(len(r["detections"]) for r in records)
    assert n_boxes == int((results.detections["detector"] == "frame-diff").sum())
    groundtruth = (out / "groundtruth.json").read_text()
    assert all(r["img_name"] in groundtruth for r in records)


def test_export_of_a_directory_without_results_is_a_usage_error(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--format", "mot"]) == 2
    assert "no manifest.json" in capsys.readouterr().err
