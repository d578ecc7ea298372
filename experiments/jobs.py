"""One job: one sequence, decoded or rendered once, handed to every detector still
missing for it.

`run_job` is what a worker process (local pool or Dask) executes. It returns the
results to the caller, who writes them to the store: workers need no access to
the results directory, and the only writer is the client.

Failure isolation: a detector that raises, returns malformed detections or runs
over its time limit (its reset and every frame) is stopped for the rest of the
sequence and reported with its error and traceback; the other detectors of the
job go on. A dataset that fails to decode the sequence fails the whole job.
What this process cannot stop itself — a detector that ignores the interrupt or
kills its process — the executor contains (`experiments.worker`).
"""

from __future__ import annotations

import hashlib
import signal
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import pandas as pd

from datasets.model import DataWarning, Frame, Sequence
from datasets.truth import empty_truth
from detectors.base import detections_problem
from experiments.crops import FalseAlarmCrops, crops_frame, target_crop_frames, target_crops
from plumbing.plugins import construct
from plumbing.schema import DETECTION_COLUMNS, FRAME_COLUMNS, TIMING_COLUMNS, empty

OK, FAILED, TIMEOUT = "ok", "failed", "timeout"


@dataclass(frozen=True)
class DetectorJob:
    """A detector to run in a job.

    Attributes
    ----------
    name : str
        Name of its results: the registered name, or a config variant's.
    base : str
        The registered detector it instantiates.
    params : dataclass instance
        Its parameters.
    key : str
        Cache key of its results.
    """

    name: str
    base: str
    params: Any
    key: str


@dataclass(frozen=True)
class Job:
    """One sequence and the detectors still to run on it.

    Attributes
    ----------
    sequence : Sequence
        Picklable; frames are decoded in the worker.
    detectors : tuple of DetectorJob
        May be empty when only the sequence's truth and frame list are missing.
    seed : int
        Experiment seed; each detector gets a seed derived from it, the sequence
        and its name (so results do not depend on the order of jobs).
    timeout_s : float
        Time limit of one detector on this sequence.
    """

    sequence: Sequence
    detectors: tuple[DetectorJob, ...]
    seed: int
    timeout_s: float


@dataclass
class DetectorOutcome:
    """How one detector did on one sequence."""

    name: str
    key: str
    status: str
    detections: pd.DataFrame
    timings: pd.DataFrame
    error: str = ""
    traceback: str = ""
    #: Its best false-alarm crops (`experiments.crops`), for the report's gallery.
    crops: pd.DataFrame | None = None


@dataclass
class JobResult:
    """Everything a job produced."""

    sequence: str
    truth: pd.DataFrame
    frames: pd.DataFrame
    example_jpg: bytes | None
    example_frame: int = 0
    outcomes: list[DetectorOutcome] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    error: str = ""
    traceback: str = ""
    seconds: float = 0.0
    #: False when the job's worker was lost before the sequence was decoded: its
    #: (empty) truth and frames must not be stored.
    decoded: bool = True
    #: One crop per target (`experiments.crops`), for the report's gallery of misses.
    crops: pd.DataFrame | None = None


class DetectorTimeout(BaseException):
    """A detector ran over its time limit.

    A `BaseException`, like `KeyboardInterrupt`, so that a plugin's ``except
    Exception`` around its work does not swallow it. A plugin that swallows even
    this is stopped by the executor, which kills the worker process at the job's
    hard deadline (`hard_deadline_s`).
    """


def derived_seed(seed: int, *parts: str) -> int:
    """A seed in [0, 2**32) derived from ``seed`` and names, stable across runs."""
    text = "\x1f".join([str(seed), *parts]).encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:4], "little")


def limit_threads() -> None:
    """One OpenCV / BLAS thread per worker: the pool provides the parallelism."""
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    threadpool_limits(1)


def run_job(job: Job) -> JobResult:
    """Run ``job``: decode each frame once and give it to every detector.

    Never raises for a detector's or the dataset's failure: both are reported in
    the result.
    """
    limit_threads()
    start = time.perf_counter()
    sequence = job.sequence
    result = JobResult(sequence.id, empty_truth(), empty(FRAME_COLUMNS), None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        try:
            result.truth = sequence.truth()
            runners = [_DetectorRunner(d, job, sequence) for d in job.detectors]
            example_frame = _example_frame_index(result.truth, sequence.n_frames)
            truth = result.truth
            truth_boxes = {
                int(f): g[["x0", "y0", "x1", "y1"]].to_numpy(float)
                for f, g in truth.groupby("frame", sort=False)
            }
            no_boxes = np.zeros((0, 4))
            crop_at = target_crop_frames(truth)
            crop_rows: list[dict] = []
            frame_rows = []
            for frame in sequence.frames():
                frame_rows.append((sequence.id, frame.index, frame.t))
                if frame.index == example_frame or result.example_jpg is None:
                    result.example_jpg = _jpeg(frame.image)
                    result.example_frame = frame.index
                if frame.index in crop_at:
                    crop_rows += target_crops(
                        truth, sequence.id, frame.index, frame.image, crop_at[frame.index]
                    )
                for runner in runners:
                    runner.process(frame, truth_boxes.get(frame.index, no_boxes))
            result.crops = crops_frame(crop_rows)
            result.frames = pd.DataFrame(frame_rows, columns=list(FRAME_COLUMNS)).astype(
                FRAME_COLUMNS
            )
            result.truth = _truth_of_decoded(result.truth, result.frames, sequence.id)
            result.outcomes = [runner.outcome() for runner in runners]
        except Exception as exc:
            result.error = f"dataset error in sequence {sequence.id!r}: {type(exc).__name__}: {exc}"
            result.traceback = traceback.format_exc()
            result.outcomes = [
                DetectorOutcome(
                    d.name,
                    d.key,
                    FAILED,
                    empty(DETECTION_COLUMNS),
                    empty(TIMING_COLUMNS),
                    result.error,
                    result.traceback,
                )
                for d in job.detectors
            ]
    result.warnings = [str(w.message) for w in caught if issubclass(w.category, DataWarning)]
    result.seconds = time.perf_counter() - start
    return result


class _DetectorRunner:
    """Runs one detector over the frames of a job, isolating its failures."""

    def __init__(self, spec: DetectorJob, job: Job, sequence: Sequence) -> None:
        from detectors.registry import registry

        self.spec = spec
        self.sequence = sequence
        self.timeout_s = job.timeout_s
        self.status = OK
        self.error = self.trace = ""
        self.rows: list[tuple] = []
        self.timings: list[tuple] = []
        self.crops = FalseAlarmCrops(spec.name, sequence.id)
        start = time.perf_counter()
        try:
            cls = registry.get(spec.base)
            # Creating and resetting count against the time limit like the frames
            # (importing the plugin does not: that is the worker's start-up).
            start = time.perf_counter()
            with _alarm(self.timeout_s):
                self.detector = construct(
                    cls, spec.params, derived_seed(job.seed, sequence.id, spec.name)
                )
                self.detector.reset(sequence.camera)
        except DetectorTimeout:
            self._fail(TIMEOUT, f"exceeded the time limit of {self.timeout_s:g} s in reset()")
        except Exception as exc:
            self._fail(FAILED, f"could not create or reset: {type(exc).__name__}: {exc}")
        self.elapsed = time.perf_counter() - start
        if self.status == OK and self.elapsed > self.timeout_s:
            self._fail(TIMEOUT, f"exceeded the time limit of {self.timeout_s:g} s in reset()")

    def _fail(self, status: str, message: str) -> None:
        self.status = status
        self.error = f"detector {self.spec.name!r} on sequence {self.sequence.id!r}: {message}"
        self.trace = traceback.format_exc() if status == FAILED else ""

    def process(self, frame: Frame, truth_boxes: np.ndarray) -> None:
        """Run the detector on ``frame``; ``truth_boxes`` (T, 4) of the frame are
        only used to pick false-alarm crops (the detector never sees them)."""
        if self.status != OK:
            return
        remaining = self.timeout_s - self.elapsed
        start = time.perf_counter()
        try:
            with _alarm(remaining):
                detections = self.detector.process(frame)
        except DetectorTimeout:
            self._fail(TIMEOUT, f"exceeded the time limit of {self.timeout_s:g} s")
            return
        except Exception as exc:
            self._fail(FAILED, f"raised at frame {frame.index}: {type(exc).__name__}: {exc}")
            return
        seconds = time.perf_counter() - start
        self.elapsed += seconds
        problem = _malformed(detections, frame)
        if problem:
            self._fail(FAILED, f"returned malformed detections at frame {frame.index}: {problem}")
            return
        self.timings.append((self.spec.name, self.sequence.id, frame.index, seconds))
        if detections:
            boxes = np.array([(d.x0, d.y0, d.x1, d.y1) for d in detections], dtype=float)
            scores = np.array([d.score for d in detections], dtype=float)
            self.crops.add(frame.index, frame.image, boxes, scores, truth_boxes)
        for d in detections:
            self.rows.append(
                (
                    self.spec.name,
                    self.sequence.id,
                    frame.index,
                    d.x0,
                    d.y0,
                    d.x1,
                    d.y1,
                    d.score,
                    d.track,
                )
            )
        if self.elapsed > self.timeout_s:
            self._fail(TIMEOUT, f"exceeded the time limit of {self.timeout_s:g} s")

    def outcome(self) -> DetectorOutcome:
        if self.status != OK:
            return DetectorOutcome(
                self.spec.name,
                self.spec.key,
                self.status,
                empty(DETECTION_COLUMNS),
                empty(TIMING_COLUMNS),
                self.error,
                self.trace,
            )
        detections = pd.DataFrame(self.rows, columns=list(DETECTION_COLUMNS))
        detections["track"] = pd.array(
            [None if t is None else int(t) for t in detections["track"]], dtype="Int64"
        )
        return DetectorOutcome(
            self.spec.name,
            self.spec.key,
            OK,
            detections.astype(DETECTION_COLUMNS),
            pd.DataFrame(self.timings, columns=list(TIMING_COLUMNS)).astype(TIMING_COLUMNS),
            crops=self.crops.table(),
        )


def _malformed(detections: Any, frame: Frame) -> str:
    height, width = frame.image.shape[:2]
    return detections_problem(detections, width, height)


class _alarm:
    """Interrupt a call that runs past ``seconds`` with `DetectorTimeout`.

    Signals reach the main thread only. Jobs run in the main thread of a worker
    process (`experiments.worker`), locally and on Dask; elsewhere (a thread of a
    caller's own) the cumulative time is still checked between frames.
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = max(seconds, 1e-3)
        self.armed = threading.current_thread() is threading.main_thread() and hasattr(
            signal, "setitimer"
        )

    def __enter__(self) -> None:
        if self.armed:
            self.previous = signal.signal(signal.SIGALRM, self._raise)
            signal.setitimer(signal.ITIMER_REAL, self.seconds)

    def __exit__(self, *exc: object) -> None:
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self.previous)

    @staticmethod
    def _raise(signum: int, frame: object) -> None:
        raise DetectorTimeout


def _truth_of_decoded(truth: pd.DataFrame, frames: pd.DataFrame, sequence: str) -> pd.DataFrame:
    """``truth`` without the rows of frames that were never decoded (a video that
    stops early, a missing or damaged image), with a `DataWarning` saying so.

    Truth of a frame no detector saw would count as misses it could not avoid; the
    metrics refuse truth without its frame.
    """
    lost = ~truth["frame"].isin(frames["frame"])
    if not lost.any():
        return truth
    frames_lost = np.unique(truth.loc[lost, "frame"].to_numpy())
    warnings.warn(
        f"sequence {sequence!r}: {int(lost.sum())} truth rows are for {len(frames_lost)} frames "
        f"that were not decoded (first {int(frames_lost[0])}, last {int(frames_lost[-1])}); "
        "they are dropped",
        DataWarning,
        stacklevel=2,
    )
    return truth.loc[~lost].reset_index(drop=True)


def _example_frame_index(truth: pd.DataFrame, n_frames: int | None) -> int:
    """The frame shown as this sequence's example: three quarters into the span
    where a target is visible (it has grown but not yet left), or the middle."""
    if len(truth):
        frames = np.sort(truth["frame"].unique())
        return int(frames[(3 * (len(frames) - 1)) // 4])
    return (n_frames or 1) // 2


def _jpeg(image: np.ndarray) -> bytes:
    ok, buffer = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 90])
    if not ok:
        raise ValueError("could not encode the example frame as JPEG")
    return buffer.tobytes()
