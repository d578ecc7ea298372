"""Worker processes that contain a job: whatever a detector plugin does, only its
own job is lost.

A job runs in a child interpreter (``python -c`` with the parent's ``sys.path``)
that reads pickled jobs from its stdin and writes pickled results to a private
copy of its stdout. Inside, `experiments.jobs.run_job` enforces each detector's
``job_timeout_s`` with an interrupt (`DetectorTimeout`, which ``except Exception``
does not catch). The parent enforces the rest, which no code in the child can
swallow:

- a **hard deadline** per job, `hard_deadline_s`: a detector that ignores even
  the interrupt (``except BaseException``, a native call that never returns) has
  its worker process killed;
- a **crash** (``os._exit``, a segfault, the OOM killer) ends the child's pipe.

Either way the job is *lost*. A lost job with several detectors is split into
one job per detector and run again, so the detector at fault is found and named
and the others finish; a lost single-detector job is recorded as that detector's
failure on that sequence (`lost_result`).

Why not `concurrent.futures.ProcessPoolExecutor`: on Python 3.11 it cannot kill
one worker (a hung task holds its process until the pool shuts down) and a crash
breaks the whole pool, failing every pending job without saying whose it was.
Dask workers are daemonic processes, which `multiprocessing` forbids to have
children, so the child is a `subprocess.Popen` there as here.
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import signal
import struct
import subprocess
import sys
import time
from dataclasses import replace
from multiprocessing.connection import wait
from typing import BinaryIO

from experiments.jobs import FAILED, TIMEOUT, DetectorOutcome, Job, JobResult, run_job
from plumbing.schema import DETECTION_COLUMNS, FRAME_COLUMNS, TIMING_COLUMNS, empty

#: Seconds a job's worker gets on top of its detectors' time limits: slack for a
#: loaded machine.
GRACE_S = 60.0
#: Seconds a child has to start a job (import airprox and the job's plugins)
#: before the job's deadline starts.
STARTUP_S = 120.0

_HEADER = struct.Struct("<Q")  # length of the pickle that follows, bytes


class WorkerLost(Exception):
    """The worker process died, or was killed, before returning its job's result."""


def hard_deadline_s(job: Job, grace_s: float = GRACE_S) -> float:
    """Seconds after which the parent kills the worker of ``job``.

    Each detector has ``job.timeout_s`` for its reset and every frame; decoding the
    sequence gets one more such budget; ``grace_s`` covers start-up. Only a detector
    that ignores its own interrupt ever gets near this.
    """
    return job.timeout_s * (len(job.detectors) + 1) + grace_s


def serve(stdin: BinaryIO, stdout: BinaryIO) -> None:
    """The child's loop: read a job, say it started, run it, write its result;
    until stdin closes."""
    while True:
        job = _read(stdin)
        if job is None:
            return
        _import_detectors(job)
        # An empty message: the job starts now, so the parent's deadline does not
        # count this interpreter's start-up or the plugins' imports.
        stdout.write(_HEADER.pack(0))
        stdout.flush()
        _write(stdout, run_job(job))


def _import_detectors(job: Job) -> None:
    """Import the job's detector classes (discovering plugins on the first job)."""
    from detectors.registry import registry

    for spec in job.detectors:
        with contextlib.suppress(Exception):  # run_job reports a plugin that fails to load
            registry.get(spec.base)


#: What `_read` returns for the child's "job started" message.
STARTED = object()


def _read(stream: BinaryIO) -> object | None:
    """The next message on ``stream``: an object, `STARTED`, or None at EOF."""
    header = _read_exactly(stream, _HEADER.size)
    if header is None:
        return None
    (size,) = _HEADER.unpack(header)
    if size == 0:
        return STARTED
    payload = _read_exactly(stream, size)
    return None if payload is None else pickle.loads(payload)


def _read_exactly(stream: BinaryIO, size: int) -> bytes | None:
    # The parent's end is unbuffered (a buffer could hold a whole message that
    # `wait` on the descriptor would then never see), so a read may be short.
    chunks, missing = [], size
    while missing:
        chunk = stream.read(missing)
        if not chunk:
            return None
        chunks.append(chunk)
        missing -= len(chunk)
    return b"".join(chunks)


def _write(stream: BinaryIO, obj: object) -> None:
    payload = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    data = memoryview(_HEADER.pack(len(payload)) + payload)
    while data:  # an unbuffered stream may take part of it
        written = stream.write(data)
        data = data[written if written is not None else len(data) :]
    stream.flush()


_CHILD = """
import os, sys, json
if sys.platform == "linux":  # die with the parent, even if it is killed with -9
    import ctypes, signal
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    # A new session is a new scheduler autogroup, whose own nice (0) would
    # override the nice this worker inherited (`nice -n 19 python -m experiments
    # run` would then compete at full weight): give the group the inherited nice.
    try:
        with open("/proc/self/autogroup", "w") as group:
            group.write(str(os.nice(0)))
    except OSError:  # no autogroup scheduling (kernel option), or not allowed
        pass
sys.path[:] = json.loads(sys.argv[1])
# Results go to a private copy of stdout; a plugin's print() goes to stderr.
results = os.fdopen(os.dup(1), "wb")
os.dup2(2, 1)
from experiments.worker import serve
serve(sys.stdin.buffer, results)
"""


class WorkerProcess:
    """A child interpreter that runs jobs one at a time (the parent's side)."""

    def __init__(self) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-c", _CHILD, json.dumps([p or os.getcwd() for p in sys.path])],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            bufsize=0,
            # Its own process group: a Ctrl-C in the terminal reaches the parent,
            # which stops the run; the child must not die first and look lost.
            # (Its own session, too: the child keeps the parent's nice, `_CHILD`.)
            start_new_session=True,
        )
        self.job: Job | None = None
        self.deadline = 0.0

    @property
    def stdout(self) -> BinaryIO:
        return self.process.stdout  # type: ignore[return-value]

    def send(self, job: Job, grace_s: float = GRACE_S) -> None:
        """Start ``job``. Its hard deadline runs from the child's "started" message
        (`read`); until then the child has `STARTUP_S` more to start up."""
        self.job = job
        self.hard_s = hard_deadline_s(job, grace_s)
        self.deadline = time.monotonic() + STARTUP_S + self.hard_s
        with contextlib.suppress(OSError):  # the child is dead: `read` says so
            _write(self.process.stdin, job)  # type: ignore[arg-type]

    def read(self) -> JobResult | None:
        """The next message of the child (blocks until it comes): None when it says
        the job started (the hard deadline is then set), else the job's result.

        Raises
        ------
        WorkerLost
            The child died first; the message has its exit code or signal.
        """
        try:
            message = _read(self.stdout)
        except (OSError, EOFError, pickle.UnpicklingError) as exc:
            message = None
            reason = f"its result could not be read ({type(exc).__name__}: {exc})"
        else:
            reason = ""
        if message is STARTED:
            self.deadline = time.monotonic() + self.hard_s
            return None
        if not isinstance(message, JobResult):
            self.kill()
            raise WorkerLost(reason or _death(self.process.returncode))
        self.job = None
        return message

    def kill(self) -> None:
        """Kill the child (if alive) and reap it."""
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        for stream in (self.process.stdin, self.process.stdout):
            with contextlib.suppress(OSError):
                stream.close()  # type: ignore[union-attr]

    def close(self) -> None:
        """Let the child finish (stdin closed) and reap it; kill it if it lingers."""
        with contextlib.suppress(OSError):
            self.process.stdin.close()  # type: ignore[union-attr]
        with contextlib.suppress(subprocess.TimeoutExpired):
            self.process.wait(timeout=10)
        self.kill()


def _death(returncode: int | None) -> str:
    if returncode is None:
        return "its worker process stopped answering"
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"its worker process was killed by {name}"
    return f"its worker process exited with code {returncode}"


def split(job: Job) -> list[Job]:
    """One job per detector of ``job`` (to find which one loses its worker)."""
    return [replace(job, detectors=(d,)) for d in job.detectors]


def lost_result(job: Job, status: str, reason: str) -> JobResult:
    """The result of a job with at most one detector whose worker was lost.

    Nothing of the sequence is stored from it (``decoded`` is False): its truth
    and frames come from the other detectors' jobs, or from a later run.
    """
    from datasets.truth import empty_truth

    sequence = job.sequence.id
    result = JobResult(sequence, empty_truth(), empty(FRAME_COLUMNS), None, decoded=False)
    if not job.detectors:
        result.error = f"dataset error in sequence {sequence!r}: {reason} while decoding it"
        return result
    (spec,) = job.detectors
    error = f"detector {spec.name!r} on sequence {sequence!r}: {reason}"
    result.outcomes = [
        DetectorOutcome(
            spec.name, spec.key, status, empty(DETECTION_COLUMNS), empty(TIMING_COLUMNS), error
        )
    ]
    return result


def timeout_reason(job: Job, grace_s: float = GRACE_S) -> str:
    return (
        f"ran past its time limit of {job.timeout_s:g} s and ignored the interrupt; its "
        f"worker process was killed after {hard_deadline_s(job, grace_s):g} s"
    )


def run_contained(job: Job, grace_s: float = GRACE_S) -> JobResult:
    """Run ``job`` in child processes of this one; what the Dask executor submits.

    A lost job is split and its parts run again (see the module docstring); their
    results are merged into one.
    """
    results: list[JobResult] = []
    queue = [job]
    while queue:
        part = queue.pop(0)
        worker = WorkerProcess()
        try:
            worker.send(part, grace_s)
            result = None
            while result is None and wait(
                [worker.stdout], timeout=max(0.0, worker.deadline - time.monotonic())
            ):
                result = worker.read()
            if result is not None:
                results.append(result)
                continue
            status, reason = TIMEOUT, timeout_reason(part, grace_s)
        except WorkerLost as exc:
            status, reason = FAILED, str(exc)
        finally:
            if worker.job is None:
                worker.close()
            else:
                worker.kill()
        if len(part.detectors) > 1:
            queue[:0] = split(part)
        else:
            results.append(lost_result(part, status, reason))
    return merge(results)


def merge(results: list[JobResult]) -> JobResult:
    """One result of several of the same sequence: the first decoded one's truth,
    frames and example, every detector's outcome."""
    decoded = [r for r in results if r.decoded and not r.error]
    base = replace(decoded[0] if decoded else results[0])
    base.outcomes = [o for r in results for o in r.outcomes]
    base.warnings = list(dict.fromkeys(w for r in results for w in r.warnings))
    base.seconds = sum(r.seconds for r in results)
    if not decoded:
        base.error = next((r.error for r in results if r.error), base.error)
    return base
