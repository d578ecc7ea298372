"""Plugin faults that only a worker process can contain (README, "Reliability"):
boxes corrupted after construction, hangs in ``reset()``, plugins that swallow the
interrupt, and a process that dies in ``process()``."""

import os
import signal
import subprocess
import sys
import time

import pytest

from datasets.synthetic import SyntheticSequence, SyntheticSequenceParams
from experiments.executors import run_local
from experiments.jobs import FAILED, OK, TIMEOUT, run_job
from experiments.worker import hard_deadline_s, merge
from tests.experiments.plugins import install_broken
from tests.experiments.test_jobs import _job, _sequence
from tests.experiments.test_run import REPO


@pytest.mark.parametrize(
    ("name", "fragment"),
    [("nan-box", "not a finite number"), ("inverted-box", "empty or inverted")],
)
def test_boxes_corrupted_after_construction_fail_the_detector(plugin_dist, name, fragment):
    install_broken(plugin_dist)
    result = run_job(_job(name, "frame-diff"))
    broken, good = result.outcomes
    assert broken.status == FAILED and fragment in broken.error
    assert "malformed detections at frame 0" in broken.error and broken.detections.empty
    assert good.status == OK


def test_a_hang_in_reset_and_a_plugin_catching_exception_are_timed_out(plugin_dist):
    install_broken(plugin_dist)
    result = run_job(_job("hangs-in-reset", "swallows-exception", "frame-diff", timeout_s=0.5))
    reset, swallows, good = result.outcomes
    assert reset.status == TIMEOUT and "time limit of 0.5 s in reset()" in reset.error
    assert swallows.status == TIMEOUT and "time limit of 0.5 s" in swallows.error
    assert good.status == OK and len(good.timings) == 5


def _by_name(results):
    return {(o.name, r.sequence): (o, r) for r in results for o in r.outcomes}


def test_a_crashing_and_an_unstoppable_detector_lose_only_their_own_job(plugin_dist):
    install_broken(plugin_dist)
    crash = _job("exits", "frame-diff", timeout_s=0.5, sequence=_sequence())
    other = SyntheticSequence("other", SyntheticSequenceParams(n_frames=5), seed=1)
    stuck = _job("swallows-everything", "frame-diff", timeout_s=0.5, sequence=other)
    after = _job("frame-diff", sequence=_sequence())
    results = list(run_local([crash, stuck, after], n_workers=1, grace_s=3.0))
    outcomes = _by_name(results)

    exits, _ = outcomes[("exits", "seq")]
    assert exits.status == FAILED
    assert exits.error == (
        "detector 'exits' on sequence 'seq': its worker process exited with code 3"
    )
    swallowed, lost = outcomes[("swallows-everything", "other")]
    assert swallowed.status == TIMEOUT
    assert "detector 'swallows-everything' on sequence 'other'" in swallowed.error
    assert "ignored the interrupt; its worker process was killed" in swallowed.error
    assert not lost.decoded  # nothing of the sequence is stored from a lost job
    # The other detector of each lost job was run again on its own and finished,
    # and so did the job after them, on a restarted worker.
    for sequence in ("seq", "other"):
        good, result = outcomes[("frame-diff", sequence)]
        assert good.status == OK and len(good.timings) == 5
        assert result.decoded and len(result.frames) == 5 and len(result.truth) == 5
    assert sum(1 for r in results if r.sequence == "seq") == 3  # the lost job, split in 2


class DiesWhileDecoding(SyntheticSequence):
    def frames(self):
        os._exit(4)
        yield


def test_a_crash_while_decoding_is_the_sequences_failure():
    job = _job(sequence=DiesWhileDecoding("dies", SyntheticSequenceParams(n_frames=5), seed=0))
    (result,) = run_local([job], n_workers=1, grace_s=3.0)
    assert result.error == (
        "dataset error in sequence 'dies': its worker process exited with code 4 while decoding it"
    )


def test_hard_deadline_covers_every_detector_and_the_decoding():
    job = _job("frame-diff", "frame-diff", timeout_s=10.0)
    assert hard_deadline_s(job, grace_s=5.0) == 10.0 * 3 + 5.0


def test_merge_keeps_the_decoded_sequence_and_every_outcome():
    a, b = run_job(_job("frame-diff")), run_job(_job("frame-diff"))
    b.outcomes[0].name = "second"
    merged = merge([a, b])
    assert [o.name for o in merged.outcomes] == ["frame-diff", "second"]
    assert merged.frames.equals(a.frames) and merged.seconds == a.seconds + b.seconds


class HangsWhileDecoding(SyntheticSequence):
    def frames(self):
        time.sleep(600)
        yield


def test_a_busy_worker_dies_with_its_parent_even_on_kill_9():
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import time; from experiments.worker import WorkerProcess; "
            "from tests.experiments.test_containment import HangsWhileDecoding, _job; "
            "from datasets.synthetic import SyntheticSequenceParams as P; "
            "w = WorkerProcess(); w.send(_job(sequence=HangsWhileDecoding('h', P(), seed=0))); "
            "assert w.read() is None; print(w.process.pid, flush=True); time.sleep(600)",
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
    )
    child = int(parent.stdout.readline())
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 120  # a bound for the loop, not a timing assert
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(child), "the orphaned worker should have been killed (PR_SET_PDEATHSIG)"


def _alive(pid: int) -> bool:
    """The process exists and is not a zombie waiting for its new parent to reap it."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def test_a_worker_keeps_the_nice_of_the_run_in_its_own_session():
    # The worker starts a new session, hence (with sched_autogroup) a new scheduler
    # group whose nice would otherwise be 0: `nice python -m experiments run`
    # must lower the workers' priority too.
    report = subprocess.run(
        [
            sys.executable,
            "-c",
            "import os; from experiments.worker import WorkerProcess; "
            "from tests.experiments.test_jobs import _job; "
            "w = WorkerProcess(); w.send(_job()); assert w.read() is None; "
            "pid = w.process.pid; stat = open(f'/proc/{pid}/stat').read(); "
            "group = (open(f'/proc/{pid}/autogroup').read().split()[-1] "
            "if os.path.exists(f'/proc/{pid}/autogroup') else 'none'); "
            "print(stat.split(') ')[1].split()[16], group); w.kill()",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        preexec_fn=lambda: os.nice(7),
        check=True,
    )
    nice, group = report.stdout.split()
    assert nice == "7"
    assert group in ("7", "none"), f"the worker's autogroup nice is {group}, not the run's 7"
