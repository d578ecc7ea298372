"""``bench detectors``: milliseconds per frame of every registered detector.

Each detector runs over the same simulator frames at 640x480 and 1280x720 on one
core — a window of the crossing encounter in each of the four environments, where
the intruder is in view — next to a bare ``cv2.calcOpticalFlowFarneback`` call on
the same consecutive frames (the dominant primitive of the flow-based detectors),
so ``ratio_to_flow`` compares detectors across machines: 1.0 costs as much as one
dense flow field.

The detections of the first round are scored with the metrics engine (paper
rule) against the simulator's truth: ``f_score`` on these frames, and
``f_score_vs_faithful``, its difference to ``of-foe-dbscan``'s — what the fast
variant gives up for its speed. These few frames are a sanity check, not a
substitute for the full experiment.

The reference call uses exactly the flow parameters of the paper's detector
(``of-foe-dbscan``'s default `OFDBSCANParams().flow`), so the ratio of that
detector is what all its other stages add to its own flow call.
"""

from __future__ import annotations

import itertools
import time
import traceback
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd

from datasets.model import Camera, Frame
from datasets.sim import SimParams, SimSequence
from detectors.base import Detection
from detectors.ofdbscan import OFDBSCANParams
from detectors.ofdbscan.flow import FlowParams
from detectors.registry import registry
from experiments.bench import BenchOptions, Row, benchmark
from metrics import count_frames, scores
from plumbing.params import make_params
from plumbing.schema import DETECTION_COLUMNS

SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1280, 720))

_REFERENCE = "farneback (reference)"
FAITHFUL = "of-foe-dbscan"
ENVIRONMENTS: tuple[tuple[str, str], ...] = (
    ("ocean", "no"),
    ("ocean", "yes"),
    ("mountains", "no"),
    ("mountains", "yes"),
)


def reference_flow() -> FlowParams:
    """Flow parameters of the reference call: the faithful paper detector's own."""
    return OFDBSCANParams().flow


@dataclass(frozen=True)
class Window:
    """Consecutive frames of one simulator sequence, with their truth."""

    sequence: str
    camera: Camera
    frames: list[Frame]
    truth: pd.DataFrame


def benchmark_windows(
    width: int, height: int, n_frames: int, environments: tuple[tuple[str, str], ...]
) -> list[Window]:
    """``n_frames`` frames of the crossing encounter (same altitude) per environment,
    centred on the middle of the span where the intruder is visible."""
    params = make_params(SimParams, {"camera": {"width": width, "height": height}}, "bench")
    windows = []
    for environment, clouds in environments:
        seq = SimSequence(params, environment, clouds, "crossing", "same")
        truth = seq.truth()
        middle = int(np.median(truth["frame"])) if len(truth) else seq.n_frames // 2
        start = max(0, min(middle - n_frames // 2, seq.n_frames - n_frames))
        frames = [seq.render(k) for k in range(start, start + n_frames)]
        truth = truth[truth["frame"].between(start, start + n_frames - 1)]
        windows.append(Window(seq.id, seq.camera, frames, truth))
    return windows


def time_flow(frames: list[Frame], params: FlowParams | None = None) -> float:
    """Seconds per frame of a bare Farnebäck call on consecutive frames.

    ``params`` (default `reference_flow`) gives the Farnebäck parameters and the
    image scale; the frames are converted to gray (and resized) before timing.
    """
    params = params if params is not None else reference_flow()
    grays = [cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY) for f in frames]
    if params.scale != 1.0:
        grays = [
            cv2.resize(g, None, fx=params.scale, fy=params.scale, interpolation=cv2.INTER_AREA)
            for g in grays
        ]
    args = params.farneback.args()
    # As in the detector, the first pair has no initial flow to start from.
    first = (*args[:-1], args[-1] & ~cv2.OPTFLOW_USE_INITIAL_FLOW)
    flow = None
    start = time.perf_counter()
    for previous, current in itertools.pairwise(grays):
        flow = cv2.calcOpticalFlowFarneback(
            previous, current, flow, *(first if flow is None else args)
        )
    return (time.perf_counter() - start) / (len(grays) - 1)


def time_detector(
    detector: object, camera: Camera, frames: list[Frame]
) -> tuple[float, list[list[Detection]]]:
    """Seconds per frame of ``detector.process`` over ``frames[1:]``, and the
    detections of every frame.

    The first frame is processed untimed: most detectors only store it.
    """
    detector.reset(camera)
    detections = [detector.process(frames[0])]
    seconds = 0.0
    for frame in frames[1:]:
        start = time.perf_counter()
        detections.append(detector.process(frame))
        seconds += time.perf_counter() - start
    return seconds / (len(frames) - 1), detections


def f_score(name: str, windows: list[Window], detections: list[list[list[Detection]]]) -> float:
    """F-score (paper protocol and rule) of one detector's detections on ``windows``."""
    frames = pd.DataFrame(
        [(w.sequence, f.index, f.t) for w in windows for f in w.frames],
        columns=["sequence", "frame", "t"],
    )
    rows = [
        (name, w.sequence, f.index, d.x0, d.y0, d.x1, d.y1, d.score, d.track)
        for w, per_window in zip(windows, detections)
        for f, per_frame in zip(w.frames, per_window)
        for d in per_frame
    ]
    dets = pd.DataFrame(rows, columns=list(DETECTION_COLUMNS)).astype(DETECTION_COLUMNS)
    truth = pd.concat([w.truth for w in windows], ignore_index=True)
    return float(scores(count_frames(truth, dets, frames, detectors=[name]))["f_score"])


@benchmark(
    "detectors",
    "ms per frame of every registered detector and of a bare Farneback call, with F-scores",
)
def bench_detectors(options: BenchOptions) -> list[Row]:
    n_frames = 3 if options.quick else 16
    environments = ENVIRONMENTS[:1] if options.quick else ENVIRONMENTS
    repeat = 1 if options.quick else options.repeat
    classes, errors = registry.load_all()
    rows: list[Row] = []
    for width, height in SIZES:
        size = f"{width}x{height}"
        windows = benchmark_windows(width, height, n_frames, environments)
        # Rounds of (reference, every detector), the best of each kept: on a shared
        # machine the load drifts, and timing the reference next to the detectors
        # keeps their ratio meaningful.
        best: dict[str, float] = {}
        found: dict[str, list] = {}
        failed: dict[str, str] = {}
        for _ in range(repeat):
            flow_s = np.mean([time_flow(w.frames) for w in windows])
            best[_REFERENCE] = min(best.get(_REFERENCE, np.inf), flow_s)
            for name, cls in classes.items():
                if name in failed:
                    continue
                try:
                    timed = [time_detector(cls(), w.camera, w.frames) for w in windows]
                except Exception as exc:  # one broken detector must not hide the others
                    failed[name] = _one_line(exc)
                    traceback.print_exc()
                    continue
                seconds = float(np.mean([t for t, _ in timed]))
                best[name] = min(best.get(name, np.inf), seconds)
                found.setdefault(name, [d for _, d in timed])
        flow_s = best[_REFERENCE]
        rows.append(_row(_REFERENCE, size, flow_s, flow_s))
        f_scores = {name: f_score(name, windows, found[name]) for name in found}
        faithful = f_scores.get(FAITHFUL, np.nan)
        for name in classes:
            if name in failed:
                rows.append({"detector": name, "size": size, "error": failed[name]})
            else:
                row = _row(name, size, best[name], flow_s)
                row["f_score"] = f_scores[name]
                row["f_score_vs_faithful"] = f_scores[name] - faithful
                rows.append(row)
    rows += [{"detector": "(failed to load)", "size": "", "error": str(e)} for e in errors]
    return rows


def _row(name: str, size: str, seconds: float, flow_s: float) -> Row:
    return {
        "detector": name,
        "size": size,
        "ms_per_frame": 1e3 * seconds,
        "frames_per_s": 1.0 / seconds if seconds > 0 else float(np.inf),
        "ratio_to_flow": seconds / flow_s,
        "f_score": np.nan,
        "f_score_vs_faithful": np.nan,
    }


def _one_line(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0]
