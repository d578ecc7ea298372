"""`encounter_sources` on a hand-made run with known tracks."""

import pandas as pd
import pytest

from datasets.truth import TRUTH_COLUMNS
from detectors.fusion.confirmations import encounter_sources
from detectors.fusion.sources import track_id
from metrics.encounters import EncounterMetricsParams
from metrics.matching import MatchParams, match
from plumbing.schema import DETECTION_COLUMNS


def _tables(tracks):
    n = len(tracks)
    truth = pd.DataFrame(
        {
            "sequence": "s",
            "frame": range(n),
            "t": [k / 15 for k in range(n)],
            "target": 0,
            "x0": 100.0,
            "y0": 100.0,
            "x1": 110.0,
            "y1": 110.0,
            "range_m": [1000.0 - 10 * k for k in range(n)],
            "visible": 1.0,
            "ttc_s": [20.0 - k for k in range(n)],
            "collision": True,
        }
    ).astype(TRUTH_COLUMNS)
    rows = [
        ("fusion", "s", k, 100.0, 100.0, 110.0, 110.0, 1.0, track)
        for k, track in enumerate(tracks)
        if track is not None
    ]
    dets = pd.DataFrame(rows, columns=list(DETECTION_COLUMNS)).astype(DETECTION_COLUMNS)
    frames = truth[["sequence", "frame", "t"]]
    return truth, dets, frames


def test_the_source_at_the_first_stable_detection():
    # Hits at frames 0, 1 by a TBD-confirmed track, a miss at 2, then a
    # diff-confirmed track: 3 hits in 5 frames first at frame 3, a diff track's hit.
    tbd, diff = track_id(0, "tbd"), track_id(1, "diff")
    truth, dets, frames = _tables([tbd, tbd, None, diff, diff, diff])
    result = match(truth, dets, frames, MatchParams(), detectors=["fusion"])
    table = encounter_sources(result, EncounterMetricsParams(m=3, n=5))
    row = table.iloc[0]
    assert bool(row["detected"]) and int(row["detect_frame"]) == 3
    assert row["source"] == "diff"
    assert row["warning_s"] == pytest.approx(17.0)
    assert (row["hits_tbd"], row["hits_diff"], row["hits_both"]) == (2, 3, 0)


def test_an_undetected_target_has_no_source():
    truth, dets, frames = _tables([track_id(0, "both"), None, None, None])
    result = match(truth, dets, frames, MatchParams(), detectors=["fusion"])
    row = encounter_sources(result, EncounterMetricsParams(m=3, n=5)).iloc[0]
    assert not row["detected"] and row["source"] == "" and row["hits_both"] == 1


def test_detections_without_track_ids_are_refused():
    truth, dets, frames = _tables([None, None, None])
    dets = pd.concat(
        [
            dets,
            pd.DataFrame(
                [("fusion", "s", 0, 100.0, 100.0, 110.0, 110.0, 1.0, None)],
                columns=list(DETECTION_COLUMNS),
            ),
        ]
    ).astype(DETECTION_COLUMNS)
    result = match(truth, dets, frames, MatchParams(), detectors=["fusion"])
    with pytest.raises(ValueError, match="without a track id"):
        encounter_sources(result)


def test_the_command_reads_a_stored_run(tmp_path, capsys):
    from detectors.fusion.confirmations import main as confirmations
    from experiments.cli import main as experiments

    config = tmp_path / "tiny.toml"
    config.write_text(
        '[experiment]\nname = "tiny-fusion"\nseed = 1\n[dataset]\nname = "synthetic"\n'
        '[dataset.params]\nmotions = ["left-to-right"]\n'
        "[dataset.params.sequence]\nn_frames = 16\nwidth = 160\nheight = 120\n"
        "blob_size = [24.0, 16.0]\nblob_speed = 3.0\n"
        '[detectors]\nnames = ["fusion"]\n'
    )
    out = tmp_path / "out"
    args = ["run", "all", "--config", str(config), "--out", str(out), "--jobs", "1"]
    assert experiments([*args, "--no-report"]) == 0
    capsys.readouterr()
    assert confirmations([str(out)]) == 0
    printed = capsys.readouterr().out
    # The 24 x 16 px blob crossing the expanding texture is the difference's:
    # detected stably at frame 9 (lag 4 + 4 hits + the m-of-n window).
    row = next(line for line in printed.splitlines() if "synthetic-left-to-right" in line)
    assert row.split()[2:4] == ["True", "9"] and "diff" in row.split()
    # A threshold above every score leaves nothing detected.
    assert confirmations([str(out), "--threshold", "1e9"]) == 0
    assert "False" in capsys.readouterr().out
