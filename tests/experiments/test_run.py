"""End to end: `python -m experiments run` on a tiny experiment."""

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from pypdf import PdfReader

from experiments.cli import main
from experiments.scoring import load_results
from metrics import count_frames
from metrics.paper_tables import comparison

REPO = Path(__file__).resolve().parents[2]

DARK_BLOB = '''
from dataclasses import dataclass

import cv2
import numpy as np

from detectors.base import Detection


@dataclass(frozen=True)
class DarkParams:
    level: int = 25


class DarkBlob:
    """The box around every pixel darker than `level` (the synthetic blob is 20)."""

    Params = DarkParams

    def __init__(self, params=None, *, seed=0):
        self.params = params if params is not None else DarkParams()
        self.seed = seed

    def reset(self, camera):
        pass

    def process(self, frame):
        gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        ys, xs = np.nonzero(gray < self.params.level)
        if len(xs) == 0:
            return []
        return [Detection(xs.min(), ys.min(), xs.max() + 1, ys.max() + 1, score=len(xs) / 1e3)]
'''

CONFIG = """
[experiment]
name = "tiny"
seed = 1
[dataset]
name = "synthetic"
[dataset.params]
motions = {motions}
[dataset.params.sequence]
n_frames = {n_frames}
width = 160
height = 120
blob_size = [24.0, 16.0]
blob_speed = 3.0
[detectors]
names = {names}
"""


@pytest.fixture
def dark_blob(plugin_dist):
    return plugin_dist(
        "airprox-darkblob",
        {"dark_blob": DARK_BLOB},
        {"airprox.detectors": {"dark-blob": "dark_blob:DarkBlob"}},
    )


def _config(
    tmp_path,
    names=("frame-diff", "dark-blob"),
    motions=("left-to-right", "diagonal"),
    n_frames=10,
    extra="",
):
    path = tmp_path / "tiny.toml"
    path.write_text(
        CONFIG.format(
            names=json.dumps(list(names)), motions=json.dumps(list(motions)), n_frames=n_frames
        )
        + extra
    )
    return path


def _run(*args, plugin_root=None, check=True):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in [str(plugin_root or ""), str(REPO)] if p)
    result = subprocess.run(
        [sys.executable, "-m", "experiments", *map(str, args)],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    if check:
        assert result.returncode == 0, result.stderr
    return result


def _tables(out: Path) -> dict[str, bytes]:
    """Every table file except timing (wall-clock measurements differ run to run)."""
    return {
        str(p.relative_to(out)): p.read_bytes()
        for p in sorted((out / "tables").rglob("*"))
        if p.is_file() and p.stem != "timing"
    }


def test_run_writes_tables_that_match_the_metrics_and_a_rerun_does_nothing(tmp_path, dark_blob):
    out = tmp_path / "out"
    first = _run(
        "run",
        "all",
        "--config",
        _config(tmp_path),
        "--out",
        out,
        "--jobs",
        "2",
        plugin_root=dark_blob,
    )
    assert "2 jobs to run" in first.stderr and "4 detector runs computed" in first.stderr
    # stderr is not a terminal here: a progress line per finished job, not a tqdm bar.
    assert re.search(
        r"^run: 1/2 jobs \(50%\), elapsed \d+s, ETA \d+s, frames 10/20, ", first.stderr, re.M
    )
    assert re.search(r"^run: 2/2 jobs \(100%\), elapsed \d+s, frames 20/20, ", first.stderr, re.M)
    assert "\r" not in first.stderr
    for name in (
        "comparison",
        "frame-diff/by_motion",
        "dark-blob/by_motion",
        "encounters",
        "timing",
    ):
        for suffix in (".csv", ".md", ".tex"):
            assert (out / "tables" / f"{name}{suffix}").is_file(), name + suffix
    manifest = json.loads((out / "manifest.json").read_text())
    assert {j["status"] for j in manifest["jobs"].values()} == {"ok"}
    assert manifest["detectors"]["dark-blob"]["source"] == "airprox-darkblob 0.1.0"

    # The comparison table holds exactly what the metrics engine computes from the
    # stored detections.
    results = load_results(out)
    counts = count_frames(
        results.truth, results.detections, results.frames, detectors=["dark-blob", "frame-diff"]
    )
    expected = comparison(counts)
    table = pd.read_csv(out / "tables" / "comparison.csv", index_col="detector")
    for column in ("precision", "recall", "accuracy", "f_score", "tp", "fp", "fn", "tn"):
        assert table.loc["dark-blob", column] == pytest.approx(
            expected.loc["dark-blob", column], abs=1e-6
        )
        assert table.loc["frame-diff", column] == pytest.approx(
            expected.loc["frame-diff", column], abs=1e-6, nan_ok=True
        )
    # The dark-blob detector finds the synthetic blob in every frame.
    assert table.loc["dark-blob", "recall"] == 1.0

    pdf = PdfReader(out / "report.pdf")
    text = "".join(page.extract_text() for page in pdf.pages)
    assert len(pdf.pages) >= 8
    assert "airprox report: tiny" in text and "dark-blob" in text and "comparison" in text

    before = {p: p.stat().st_mtime_ns for p in out.rglob("*.parquet")}
    built = {p: p.stat().st_mtime_ns for p in [*out.rglob("tables/**/*"), out / "report.pdf"]}
    again = _run("run", "all", "--config", _config(tmp_path), "--out", out, plugin_root=dark_blob)
    assert "0 jobs to run" in again.stderr and "4 taken from the cache" in again.stderr
    assert before == {p: p.stat().st_mtime_ns for p in out.rglob("*.parquet")}
    # Nothing changed, so tables and report are not rebuilt either.
    assert "tables and report unchanged" in again.stderr
    assert built == {p: p.stat().st_mtime_ns for p in built}

    # report regenerates from stored results alone, to the same bytes.
    tables = _tables(out)
    _run("report", out, plugin_root=dark_blob)
    assert _tables(out) == tables


def test_an_edited_plugin_recomputes_its_jobs_only_and_then_the_tables(tmp_path, dark_blob):
    out = tmp_path / "out"
    args = ("run", "all", "--config", _config(tmp_path), "--out", out, "--no-report")
    _run(*args, "--jobs", "1", plugin_root=dark_blob)
    frame_diff = {p: p.stat().st_mtime_ns for p in (out / "detections" / "frame-diff").iterdir()}
    with (dark_blob / "dark_blob.py").open("a") as handle:  # an edit, as in an editable install
        handle.write("# one more line\n")
    edited = _run(*args, "--jobs", "1", plugin_root=dark_blob)
    assert "2 detector runs computed, 2 taken from the cache" in edited.stderr
    assert "tables and report in" in edited.stderr  # its inputs changed: rebuilt
    assert frame_diff == {p: p.stat().st_mtime_ns for p in frame_diff}
    again = _run(*args, "--jobs", "1", plugin_root=dark_blob)
    assert "0 jobs to run" in again.stderr and "tables and report unchanged" in again.stderr


#: ``python -m experiments`` that kills itself (SIGKILL, no clean-up) once the first
#: job's results are stored.
KILL_AFTER_FIRST_JOB = """
import os, signal, sys
from experiments import runner
from experiments.cli import main

store = runner.store_result


def store_then_die(experiment, result, record):
    store(experiment, result, record)
    os.kill(os.getpid(), signal.SIGKILL)


runner.store_result = store_then_die
sys.exit(main(sys.argv[1:]))
"""


def test_killed_run_resumes_with_only_the_missing_jobs_and_the_same_tables(tmp_path, dark_blob):
    motions = ("left-to-right", "diagonal", "top-to-bottom", "right-to-left")
    config = _config(
        tmp_path, motions=motions, n_frames=40, extra="[detectors.params.dark-blob]\nlevel = 25\n"
    )
    reference = tmp_path / "reference"
    _run("run", "all", "--config", config, "--out", reference, "--jobs", "1", plugin_root=dark_blob)

    out = tmp_path / "killed"
    # Killed at a chosen point: right after the first job's results are stored.
    process = subprocess.run(
        [
            sys.executable,
            "-c",
            KILL_AFTER_FIRST_JOB,
            "run",
            "all",
            "--config",
            str(config),
            "--out",
            str(out),
            "--jobs",
            "1",
        ],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([str(dark_blob), str(REPO)])),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert process.returncode == -signal.SIGKILL, process.stderr
    finished = len(list((out / "detections").rglob("*.parquet")))
    assert finished == 2  # both detectors of the first sequence, nothing more

    resumed = _run(
        "run", "all", "--config", config, "--out", out, "--jobs", "1", plugin_root=dark_blob
    )
    assert f"{finished} taken from the cache" in resumed.stderr
    assert _tables(out) == _tables(reference)


def test_a_broken_plugin_is_isolated_and_partial_results_stay_usable(tmp_path, plugin_dist):
    from tests.experiments.plugins import install_broken

    root = install_broken(plugin_dist)
    out = tmp_path / "out"
    result = _run(
        "run",
        "all",
        "--config",
        _config(tmp_path, names=("frame-diff", "raises")),
        "--out",
        out,
        plugin_root=root,
        check=False,
    )
    assert result.returncode == 1
    assert "FAILED raises/synthetic-diagonal" in result.stderr
    assert "deliberate failure" in result.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    failed = manifest["jobs"]["raises/synthetic-diagonal"]
    assert failed["status"] == "failed" and "RuntimeError" in failed["traceback"]
    assert manifest["jobs"]["frame-diff/synthetic-diagonal"]["status"] == "ok"
    comparison_csv = pd.read_csv(out / "tables" / "comparison.csv", index_col="detector")
    assert "frame-diff" in comparison_csv.index and "raises" not in comparison_csv.index
    assert (out / "report.pdf").is_file()
    again = _run("report", out, plugin_root=root)
    assert again.returncode == 0


def test_a_plugin_that_fails_to_load_is_recorded_and_the_others_run(tmp_path, plugin_dist):
    root = plugin_dist(
        "airprox-noimport",
        {"noimport": "raise ImportError('no cuda')\n"},
        {"airprox.detectors": {"noimport": "noimport:X"}},
    )
    out = tmp_path / "out"
    result = _run(
        "run",
        "all",
        "--config",
        _config(tmp_path, names=("frame-diff", "noimport")),
        "--out",
        out,
        plugin_root=root,
        check=False,
    )
    assert result.returncode == 1
    assert "noimport (failed to load)" in result.stderr and "airprox-noimport" in result.stderr
    assert (out / "tables" / "comparison.csv").is_file()


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (
            "[detectors.params.frame-diff]\ntreshold = 3\n",
            "unknown parameter 'treshold'; valid names: blur_sigma",
        ),
        ("[detectors.params.frame-diff]\nthreshold = 'high'\n", "expected a number"),
        ("[metrics.match]\nrule = 'iou'\n", "'iou' is not one of 'paper', 'aot'"),
        ("[metrics]\nwhatever = 1\n", "unknown parameter 'whatever'"),
        ("[run]\nretries = 2\n", "[run]: unknown parameter 'retries'; valid names: job_timeout_s"),
    ],
)
def test_bad_config_fails_before_any_work(tmp_path, capsys, extra, fragment):
    out = tmp_path / "out"
    code = main(
        [
            "run",
            "all",
            "--config",
            str(_config(tmp_path, names=["frame-diff"], extra=extra)),
            "--out",
            str(out),
        ]
    )
    assert code == 2
    assert fragment in capsys.readouterr().err
    assert not (out / "manifest.json").exists()


def test_unknown_names_list_the_valid_choices(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "no-such-detector",
                "--config",
                str(_config(tmp_path)),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "unknown detector 'no-such-detector'; available: " in capsys.readouterr().err
    path = tmp_path / "bad.toml"
    path.write_text('[dataset]\nname = "nowhere"\n')
    assert main(["run", "all", "--config", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "unknown dataset 'nowhere'; available: " in capsys.readouterr().err
    assert (
        main(
            [
                "run",
                "all",
                "--quick",
                "--config",
                str(_config(tmp_path)),
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "--quick: dataset 'synthetic' has no quick version" in capsys.readouterr().err


def test_unwritable_out_fails_before_any_work(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert (
        main(
            [
                "run",
                "all",
                "--config",
                str(_config(tmp_path, names=["frame-diff"])),
                "--out",
                str(blocker / "out"),
            ]
        )
        == 2
    )
    assert "is not writable" in capsys.readouterr().err


def test_report_of_a_directory_without_results_is_a_usage_error(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err


def test_config_variants_run_as_detectors_of_their_own(tmp_path, capsys):
    extra = '[detectors.variants.fd-strict]\nbase = "frame-diff"\nparams = { threshold = 200.0 }\n'
    config = _config(tmp_path, names=("frame-diff", "fd-strict"), extra=extra)
    out = tmp_path / "out"
    assert main(["run", "all", "--config", str(config), "--out", str(out), "--jobs", "1"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    strict = manifest["detectors"]["fd-strict"]
    assert strict["base"] == "frame-diff" and strict["params"]["threshold"] == 200.0
    assert strict["source"] == "in-tree, variant of frame-diff"
    table = pd.read_csv(out / "tables" / "comparison.csv", index_col="detector")
    # A threshold of 200 gray levels leaves the synthetic blob (contrast < 200) unseen.
    assert table.loc["fd-strict", "tp"] == 0 and table.loc["frame-diff", "tp"] > 0


def test_detectors_of_earlier_runs_into_the_same_directory_are_kept(tmp_path, capsys):
    # `run frame-diff`, then `run fd-strict` into the same directory: one report
    # of both; on another dataset (another seed) the earlier results are dropped.
    extra = '[detectors.variants.fd-strict]\nbase = "frame-diff"\nparams = { threshold = 200.0 }\n'
    config = _config(tmp_path, names=("frame-diff", "fd-strict"), extra=extra)
    out = tmp_path / "out"
    base = ["--config", str(config), "--out", str(out), "--jobs", "1", "--no-report"]
    assert main(["run", "frame-diff", *base]) == 0
    capsys.readouterr()
    assert main(["run", "fd-strict", *base]) == 0
    err = capsys.readouterr().err
    assert "kept the stored results of 1 detector of earlier runs" in err and "frame-diff" in err
    assert "2 detector runs computed, 0 taken from the cache" in err
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["detectors"]) == {"frame-diff", "fd-strict"}
    assert {j["status"] for j in manifest["jobs"].values()} == {"ok"} and len(manifest["jobs"]) == 4
    table = pd.read_csv(out / "tables" / "comparison.csv", index_col="detector")
    assert set(table.index) == {"frame-diff", "fd-strict"}

    config.write_text(config.read_text().replace("seed = 1", "seed = 2"))
    assert main(["run", "fd-strict", *base]) == 0
    assert "kept the stored results" not in capsys.readouterr().err
    manifest = json.loads((out / "manifest.json").read_text())
    assert set(manifest["detectors"]) == {"fd-strict"}


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        ('[detectors.variants.frame-diff]\nbase = "frame-diff"\n', "has the name of a registered"),
        ('[detectors.variants.x]\nbase = "nope"\n', "unknown base detector 'nope'"),
        (
            "[detectors.variants.x]\nparams = {}\n",
            '[detectors.variants.x]: VariantTable.base: must be given: base = "<detector>"',
        ),
        (
            '[detectors.variants.x]\nbase = "frame-diff"\nparams = { tresh = 1 }\n',
            "detector 'x': unknown parameter 'tresh'",
        ),
    ],
)
def test_bad_variants_are_refused_before_any_work(tmp_path, capsys, extra, fragment):
    names = ("frame-diff",) if "tresh" not in extra else ("frame-diff", "x")
    config = _config(tmp_path, names=names, extra=extra)
    assert main(["run", "all", "--config", str(config), "--out", str(tmp_path / "o")]) == 2
    assert fragment in capsys.readouterr().err


def test_files_written_before_a_kill_count_even_if_the_manifest_missed_them(tmp_path, dark_blob):
    config = _config(tmp_path)
    out = tmp_path / "out"
    _run("run", "all", "--config", config, "--out", out, plugin_root=dark_blob)
    tables = _tables(out)
    # A kill between storing a job's files and updating the manifest: the manifest
    # still says pending, the files are complete.
    manifest_path = out / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    for entry in manifest["jobs"].values():
        entry.clear()
        entry["status"] = "pending"
    manifest_path.write_text(json.dumps(manifest))
    again = _run("run", "all", "--config", config, "--out", out, plugin_root=dark_blob)
    assert "0 jobs to run" in again.stderr and "4 taken from the cache" in again.stderr
    assert _tables(out) == tables
    recovered = json.loads(manifest_path.read_text())["jobs"]["dark-blob/synthetic-diagonal"]
    assert recovered["status"] == "ok" and recovered["frames"] == 10
