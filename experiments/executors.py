"""Executors: where jobs run. A local process pool by default, a Dask distributed
cluster when a scheduler address is given. Both yield results as jobs finish, so
the runner stores each one at once. Both run every job in a child process
(`experiments.worker`), so a plugin that hangs or crashes loses only its own job.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Iterable, Iterator
from multiprocessing.connection import wait

from experiments.jobs import FAILED, TIMEOUT, Job, JobResult
from experiments.worker import (
    GRACE_S,
    WorkerLost,
    WorkerProcess,
    lost_result,
    run_contained,
    split,
    timeout_reason,
)

#: Seconds to wait for a Dask worker to join before saying there is none.
WORKER_WAIT_S = 30.0


def default_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def run_local(
    jobs: Iterable[Job],
    n_workers: int,
    grace_s: float = GRACE_S,
    keep: list[WorkerProcess] | None = None,
) -> Iterator[JobResult]:
    """Run ``jobs`` on ``n_workers`` local worker processes; yield results as they
    finish.

    Each worker is a child interpreter (`experiments.worker.WorkerProcess`), also
    for one worker: a detector that crashes its process, or hangs past the job's
    hard deadline (`experiments.worker.hard_deadline_s`, with ``grace_s``), loses
    only its own job. The worker is replaced, a lost job with several detectors is
    run again one detector at a time, and a lost single-detector job is yielded as
    that detector's failure.

    With ``keep`` (a list, empty at first), idle workers are taken from it and
    left in it at the end instead of being closed, so that successive calls (the
    trial batches of `experiments.tune`) reuse the interpreters and their caches;
    the caller closes them (`close_workers`).
    """
    queue = deque(jobs)
    idle: list[WorkerProcess] = keep if keep is not None else []
    busy: list[WorkerProcess] = []
    try:
        while queue or busy:
            while queue and len(busy) < n_workers:
                worker = idle.pop() if idle else WorkerProcess()
                worker.send(queue.popleft(), grace_s)
                busy.append(worker)
            timeout = max(0.0, min(w.deadline for w in busy) - time.monotonic())
            ready = set(wait([w.stdout for w in busy], timeout=timeout))
            for worker in list(busy):
                job = worker.job
                assert job is not None
                if worker.stdout in ready:
                    try:
                        result = worker.read()
                    except WorkerLost as exc:
                        status, reason = FAILED, str(exc)
                    else:
                        if result is None:  # the job started: its deadline is set
                            continue
                        busy.remove(worker)
                        idle.append(worker)
                        yield result
                        continue
                elif time.monotonic() >= worker.deadline:
                    worker.kill()
                    status, reason = TIMEOUT, timeout_reason(job, grace_s)
                else:
                    continue
                busy.remove(worker)
                if len(job.detectors) > 1:
                    queue.extendleft(reversed(split(job)))
                else:
                    yield lost_result(job, status, reason)
    finally:
        for worker in busy:
            worker.kill()
        if keep is None:
            close_workers(idle)


def close_workers(workers: list[WorkerProcess]) -> None:
    """Close the idle workers kept by `run_local` (``keep``) and empty the list."""
    while workers:
        workers.pop().close()


def run_dask(
    jobs: Iterable[Job],
    address: str,
    worker_wait_s: float = WORKER_WAIT_S,
    grace_s: float = GRACE_S,
) -> Iterator[JobResult]:
    """Run ``jobs`` on the Dask distributed cluster at ``address``.

    The scheduler and the workers must be able to import airprox (start them from
    the checkout with ``--preload experiments/dask_preload.py``) and any detector
    plugins used. Each task runs its job in child processes of the Dask worker
    (`experiments.worker.run_contained`): the same time limits and crash
    containment as the local pool; Dask itself reschedules the tasks of a worker
    that is lost.

    Raises
    ------
    RuntimeError
        If ``dask.distributed`` is not installed (``pip install -r
        requirements-dask.txt``), the scheduler cannot be reached, or no worker
        joins it within ``worker_wait_s`` seconds.
    """
    try:
        from distributed import Client, as_completed
    except ImportError as exc:
        raise RuntimeError(
            "--scheduler needs dask.distributed: pip install -r requirements-dask.txt"
        ) from exc
    try:
        client = Client(address, timeout="10s")
    except OSError as exc:
        raise RuntimeError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
    with client:
        try:
            client.wait_for_workers(1, timeout=worker_wait_s)
        except TimeoutError:
            raise RuntimeError(
                f"the Dask scheduler at {address} has no workers (none joined within "
                f"{worker_wait_s:g} s); start one from the checkout: dask worker {address} "
                "--nthreads 1 --preload experiments/dask_preload.py"
            ) from None
        jobs = list(jobs)
        # pure=False: a job's result depends on files, not only on its arguments.
        futures = [client.submit(run_contained, job, grace_s, pure=False) for job in jobs]
        for future in as_completed(futures):
            yield future.result()
            future.release()
