"""The same experiment on a Dask cluster gives the same tables as the local pool."""

import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from experiments.cli import main
from experiments.jobs import OK, TIMEOUT
from tests.experiments.plugins import install_broken
from tests.experiments.test_jobs import _job
from tests.experiments.test_run import REPO, _config, _tables

# The Dask executor is an extra (requirements-dask.txt): without it these tests skip.
distributed = pytest.importorskip("distributed")
LocalCluster = distributed.LocalCluster


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster


def test_dask_run_equals_local_run(tmp_path, cluster, capsys):
    config = str(_config(tmp_path, names=("frame-diff", "pf-saa"), n_frames=12))
    local, remote = tmp_path / "local", tmp_path / "dask"
    assert main(["run", "all", "--config", config, "--out", str(local), "--jobs", "2"]) == 0
    assert (
        main(
            [
                "run",
                "all",
                "--config",
                config,
                "--out",
                str(remote),
                "--scheduler",
                cluster.scheduler_address,
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert f"on Dask scheduler {cluster.scheduler_address}" in err
    assert _tables(remote) == _tables(local)
    assert len(_tables(local)) > 10


def test_unreachable_scheduler_fails_with_a_clear_message(tmp_path, capsys):
    config = str(_config(tmp_path, names=("frame-diff",), n_frames=3))
    code = main(
        [
            "run",
            "all",
            "--config",
            config,
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            "tcp://127.0.0.1:1",
        ]
    )
    assert code == 1
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:1" in capsys.readouterr().err


def test_no_workers_is_reported_after_the_wait():
    from experiments.executors import run_dask

    with (
        LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as empty,
        pytest.raises(RuntimeError) as info,
    ):
        list(run_dask([_job("frame-diff")], empty.scheduler_address, worker_wait_s=0.5))
    message = str(info.value)
    assert f"the Dask scheduler at {empty.scheduler_address} has no workers" in message
    assert (
        "none joined within 0.5 s" in message and "--preload experiments/dask_preload.py" in message
    )


def test_a_hang_on_a_dask_worker_is_stopped_and_named(plugin_dist):
    from experiments.executors import run_dask

    install_broken(plugin_dist)  # before the cluster: its workers inherit sys.path
    job = _job("swallows-everything", "frame-diff", timeout_s=0.5)
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as one:
        (result,) = list(run_dask([job], one.scheduler_address, grace_s=3.0))
    stuck, good = sorted(result.outcomes, key=lambda o: o.name != "swallows-everything")
    assert stuck.status == TIMEOUT
    assert "detector 'swallows-everything' on sequence 'seq'" in stuck.error
    assert "its worker process was killed" in stuck.error
    assert good.status == OK and len(good.timings) == 5
    assert result.decoded and len(result.truth) == 5


def _without_pythonpath():
    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


def test_the_readme_dask_commands_run_from_the_checkout(tmp_path):
    """`dask scheduler` / `dask worker` started as the README says, with no
    PYTHONPATH: the scheduler deserializes airprox's tasks, the worker runs them."""
    dask = shutil.which("dask")
    assert dask is not None, "the dask command comes with requirements-dask.txt"
    preload = ["--preload", "experiments/dask_preload.py"]
    scheduler_file = tmp_path / "scheduler.json"
    logs = [open(tmp_path / f"{n}.log", "wb") for n in ("scheduler", "worker")]  # noqa: SIM115
    processes = [
        subprocess.Popen(
            [
                dask,
                "scheduler",
                "--port",
                "0",
                "--dashboard-address",
                ":0",
                *preload,
                "--scheduler-file",
                str(scheduler_file),
            ],
            cwd=REPO,
            env=_without_pythonpath(),
            stdout=logs[0],
            stderr=logs[0],
        )
    ]
    try:
        while not scheduler_file.exists():
            assert processes[0].poll() is None, (tmp_path / "scheduler.log").read_text()
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written in one go, but give it a moment
        address = json.loads(scheduler_file.read_text())["address"]
        processes.append(
            subprocess.Popen(
                [dask, "worker", address, "--nthreads", "1", "--no-dashboard", *preload],
                cwd=REPO,
                env=_without_pythonpath(),
                stdout=logs[1],
                stderr=logs[1],
            )
        )
        out = tmp_path / "out"
        config = _config(tmp_path, names=("frame-diff",), n_frames=4)
        run = subprocess.run(
            [
                sys.executable,
                "-m",
                "experiments",
                "run",
                "all",
                "--config",
                str(config),
                "--out",
                str(out),
                "--scheduler",
                address,
                "--no-report",
            ],
            cwd=REPO,
            env=_without_pythonpath(),
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert run.returncode == 0, run.stderr + (tmp_path / "worker.log").read_text()
        manifest = json.loads((out / "manifest.json").read_text())
        assert {j["status"] for j in manifest["jobs"].values()} == {"ok"}
        assert (out / "tables" / "comparison.csv").is_file()
    finally:
        for process in reversed(processes):
            process.terminate()
            process.wait(timeout=60)
        for log in logs:
            log.close()
