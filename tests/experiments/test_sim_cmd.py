import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets.sim import SimParams, SimSequence
from experiments.cli import main
from experiments.sim_cmd import contact_sheet, draw_truth, frames_with_truth

REPO = Path(__file__).resolve().parents[2]
QUICK = SimParams(profile="quick")


def test_sim_has_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["sim", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert "--truth-boxes" in out and "--contact-sheet" in out


def test_writes_a_clip_with_the_selected_frames(tmp_path, capsys):
    out = tmp_path / "clip.mp4"
    args = ["sim", "--quick", "--scenario", "crossing", "--altitude", "lower", "--frames", "0:5"]
    code = main([*args, "--truth-boxes", "--out", str(out)])
    assert code == 0
    assert "ocean-clear-crossing-lower: wrote 5 frames" in capsys.readouterr().out
    cap = cv2.VideoCapture(str(out))
    assert cap.get(cv2.CAP_PROP_FRAME_COUNT) == 5
    ok, frame = cap.read()
    assert ok and frame.shape == (240, 320, 3)


def test_writes_a_folder_of_pngs(tmp_path):
    folder = tmp_path / "frames"
    assert (
        main(
            ["sim", "--quick", "--environment", "mountains", "--frames", ":3", "--out", str(folder)]
        )
        == 0
    )
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["frame_00000.png", "frame_00001.png", "frame_00002.png"]
    seq = SimSequence(QUICK, "mountains", "no", "head-on", "same")
    assert np.array_equal(cv2.imread(str(folder / names[1])), seq.render(1).image)


def test_contact_sheet_has_a_row_per_scenario(tmp_path):
    sheet = tmp_path / "sheet.png"
    args = ["sim", "--quick", "--scenario", "all", "--columns", "3", "--tile-width", "100"]
    code = main([*args, "--truth-boxes", "--contact-sheet", str(sheet), "--sheet-colours", "64"])
    assert code == 0
    image = cv2.imread(str(sheet))
    # head-on, crossing, close-in and the overtaking reading of close-in
    assert image.shape == (4 * (14 + 75), 300, 3)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "nothing to do"),
        (["--out", "clip.gif"], "use a video file"),
        (["--scenario", "all", "--out", "clip.mp4"], "renders one sequence"),
        (["--frames", "x", "--out", "clip.mp4"], "--frames must look like A:B"),
        (["--sheet-colours", "1", "--contact-sheet", "s.png"], "--sheet-colours"),
    ],
)
def test_usage_errors(args, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sim", "--quick", *args]) == 2
    assert message in capsys.readouterr().err


def test_bad_config_names_the_parameter(tmp_path, capsys):
    config = tmp_path / "sim.toml"
    config.write_text("[params.camera]\nhfov_deg = 200.0\n")
    assert main(["sim", "--config", str(config), "--out", str(tmp_path / "c.mp4")]) == 2
    assert "hfov_deg" in capsys.readouterr().err


def test_config_file_sets_parameters(tmp_path):
    config = tmp_path / "sim.toml"
    config.write_text("profile = 'quick'\n[quick]\nwidth = 160\nheight = 120\nframes = 4\n")
    out = tmp_path / "f"
    assert main(["sim", "--config", str(config), "--out", str(out)]) == 0
    images = sorted(out.iterdir())
    assert len(images) == 4 and cv2.imread(str(images[0])).shape == (120, 160, 3)


def test_frames_with_truth_pairs_each_frame_with_its_rows():
    seq = SimSequence(QUICK, "ocean", "no", "close-in", "same")
    truth = seq.truth()
    for frame, rows in frames_with_truth(seq, [0, 10]):
        assert rows.equals(truth[truth.frame == frame.index])
        drawn = draw_truth(frame.image, rows)
        assert drawn.shape == frame.image.shape and not np.array_equal(drawn, frame.image)
    sheet = contact_sheet([seq], columns=2, tile_width=80)
    assert sheet.shape == (14 + 60, 160, 3)


def test_bench_sim_prints_frames_per_second_per_environment():
    result = subprocess.run(
        [sys.executable, "-m", "experiments", "bench", "sim", "--quick", "--json"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert {(r["environment"], r["size"]) for r in rows} == {
        (e, s)
        for e in ("ocean-clear", "ocean-clouds", "mountains-clear", "mountains-clouds")
        for s in ("640x480", "1280x720")
    }
    assert all(r["frames_per_s"] > 0 for r in rows)


def test_overlay_of_an_explaining_detector_has_the_figure_3_panels(tmp_path, capsys):
    folder = tmp_path / "overlay"
    args = ["sim", "--quick", "--scenario", "crossing", "--frames", "2:5"]
    assert main([*args, "--detector", "of-foe-dbscan", "--overlay", str(folder)]) == 0
    assert "wrote 3 of-foe-dbscan overlay frames" in capsys.readouterr().out
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["frame_00002.png", "frame_00003.png", "frame_00004.png"]
    image = cv2.imread(str(folder / names[0]))
    assert image.shape[0] == 240 and image.shape[1] >= 2 * 320  # frame, CMO, vectors side by side


def test_overlay_of_another_detector_draws_its_boxes_on_the_frame(tmp_path):
    folder = tmp_path / "overlay"
    args = ["sim", "--quick", "--scenario", "head-on", "--frames", "0:2"]
    assert main([*args, "--detector", "frame-diff", "--overlay", str(folder)]) == 0
    image = cv2.imread(str(folder / "frame_00001.png"))
    assert image.shape == (240, 320, 3)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--detector", "frame-diff"], "--detector and --overlay go together"),
        (["--detector", "nope", "--overlay", "x.mp4"], "unknown detector 'nope'; available:"),
        (["--detector", "frame-diff", "--overlay", "x.gif"], "--overlay 'x.gif': use a video"),
    ],
)
def test_overlay_usage_errors(args, fragment, capsys):
    assert main(["sim", "--quick", *args]) == 2
    assert fragment in capsys.readouterr().err
