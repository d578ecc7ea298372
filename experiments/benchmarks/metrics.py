"""``bench metrics``: seconds to score a full experiment's tables on one core.

The workload is the issue's: 36 sequences x 500 frames, one intruder per frame and 5
detections per frame (90 000 detections): a box on the target in 80 % of the frames, a
second (duplicate) box on it in 20 % (so the Hungarian step has conflicts to resolve),
the rest scattered over a 1280x720 image. Tables are generated from a seeded
``numpy.random.Generator``; the validation of the tables is part of every timing.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from experiments.bench import BenchOptions, Row, benchmark
from metrics import MatchParams, count_frames, first_detections, match, pr_curve
from metrics import aot as aot_metrics
from metrics.false_tracks import false_tracks
from metrics.operating_point import false_track_curve, threshold_for_rate

WIDTH, HEIGHT, FPS = 1280, 720, 30.0


def workload(
    n_sequences: int, n_frames: int, per_frame: int = 5, seed: int = 0
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Synthetic truth, detections and frames tables of the given size."""
    rng = np.random.default_rng(seed)
    seqs = np.repeat([f"seq{i:02d}" for i in range(n_sequences)], n_frames)
    frame = np.tile(np.arange(n_frames), n_sequences)
    t = frame / FPS
    n = len(frame)
    # The intruder grows from 2 to 40 px while its range falls from 1500 m to 100 m.
    progress = frame / max(n_frames - 1, 1)
    size = 2 + 38 * progress
    cx = rng.uniform(200, WIDTH - 200, n_sequences).repeat(n_frames) + 100 * progress
    cy = rng.uniform(150, HEIGHT - 150, n_sequences).repeat(n_frames)
    range_m = 1500 - 1400 * progress
    truth = pd.DataFrame(
        {
            "sequence": seqs,
            "frame": frame,
            "t": t,
            "target": 1,
            "x0": cx - size / 2,
            "y0": cy - size / 2,
            "x1": cx + size / 2,
            "y1": cy + size / 2,
            "range_m": range_m,
            "visible": 1.0,
            "ttc_s": range_m / 100.0,
            "collision": False,
        }
    )
    rows = np.repeat(np.arange(n), per_frame)
    k = np.tile(np.arange(per_frame), n)
    on_target = ((k == 0) & (rng.random(len(rows)) < 0.8)) | (
        (k == 1) & (rng.random(len(rows)) < 0.2)
    )
    w = np.where(
        on_target, size[rows] * rng.uniform(1.0, 2.0, len(rows)), rng.uniform(4, 40, len(rows))
    )
    x = np.where(
        on_target, cx[rows] + rng.normal(0, 1, len(rows)), rng.uniform(0, WIDTH - 40, len(rows))
    )
    y = np.where(
        on_target, cy[rows] + rng.normal(0, 1, len(rows)), rng.uniform(0, HEIGHT - 40, len(rows))
    )
    detections = pd.DataFrame(
        {
            "detector": "bench",
            "sequence": seqs[rows],
            "frame": frame[rows],
            "x0": x - w / 2,
            "y0": y - w / 2,
            "x1": x + w / 2,
            "y1": y + w / 2,
            "score": rng.random(len(rows)),
            "track": pd.array(np.where(on_target, 1, 1000 + np.arange(len(rows))), dtype="Int64"),
        }
    )
    frames = pd.DataFrame({"sequence": seqs, "frame": frame, "t": t})
    return truth, detections, frames


def _best(repeat: int, func: Callable[[], object]) -> float:
    best = np.inf
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


@benchmark(
    "metrics",
    "seconds to score 36 sequences x 500 frames x 5 detections per frame; the DAA threshold "
    "search over 1,000,000 stored intruder-free detections",
)
def bench_metrics(options: BenchOptions) -> list[Row]:
    n_seq, n_frames = (2, 50) if options.quick else (36, 500)
    repeat = 1 if options.quick else options.repeat
    truth, dets, frames = workload(n_seq, n_frames)
    cases: list[tuple[str, Callable[[], object]]] = [
        ("count_frames paper", lambda: count_frames(truth, dets, frames)),
        ("count_frames aot", lambda: count_frames(truth, dets, frames, MatchParams(rule="aot"))),
        ("match + first_detections", lambda: first_detections(match(truth, dets, frames))),
        ("aot.scores", lambda: aot_metrics.scores(truth, dets, frames)),
        (
            "pr_curve 21 thresholds",
            lambda: pr_curve(truth, dets, frames, thresholds=np.linspace(0, 1, 21)),
        ),
    ]
    rows: list[Row] = []
    for name, func in cases:
        rows.append(
            {
                "stage": name,
                "sequences": n_seq,
                "frames": len(frames),
                "detections": len(dets),
                "seconds": _best(repeat, func),
            }
        )
    return rows + threshold_rows(options)


def false_alarm_workload(n_detections: int, with_ids: bool, seed: int = 0) -> pd.DataFrame:
    """Intruder-free detections: 5 per frame at 1280x720, blobs that persist.

    Each frame's 5 detections continue the previous frame's with probability 0.8
    (moved by up to 2 px, same track id), else start afresh, so tracks are
    several frames long, as a detector's false blobs are.
    """
    rng = np.random.default_rng(seed)
    per_frame, frames_per_seq = 5, 1000
    n_frames = n_detections // per_frame
    frame = np.arange(n_frames) % frames_per_seq
    seq = np.arange(n_frames) // frames_per_seq
    new = (rng.random((n_frames, per_frame)) > 0.8) | (frame == 0)[:, None]
    track = np.cumsum(new.ravel()).reshape(n_frames, per_frame)
    x = rng.uniform(0, WIDTH - 20, (n_frames, per_frame))
    y = rng.uniform(0, HEIGHT - 20, (n_frames, per_frame))
    # A continuing blob sits where its track started, plus a small walk.
    start = np.maximum.accumulate(np.where(new, np.arange(n_frames)[:, None], 0), axis=0)
    x = x[start, np.arange(per_frame)] + rng.uniform(-2, 2, x.shape)
    y = y[start, np.arange(per_frame)] + rng.uniform(-2, 2, y.shape)
    w = 4 + 8 * rng.random((n_frames, per_frame))
    return pd.DataFrame(
        {
            "detector": "bench",
            "sequence": np.repeat([f"none{i:03d}" for i in seq], per_frame),
            "frame": np.repeat(frame, per_frame),
            "x0": x.ravel(),
            "y0": y.ravel(),
            "x1": (x + w).ravel(),
            "y1": (y + w).ravel(),
            "score": rng.random(n_frames * per_frame),
            "track": pd.array(track.ravel() if with_ids else [pd.NA] * len(x.ravel()), "Int64"),
        }
    )


def threshold_rows(options: BenchOptions) -> list[Row]:
    """Seconds to link 1,000,000 intruder-free detections into false tracks and
    choose the threshold at 0.5 false tracks per hour (the DAA operating point),
    with track ids and with overlap links (10,000 with ``quick``)."""
    n = 10_000 if options.quick else 1_000_000
    repeat = 1 if options.quick else options.repeat
    rows: list[Row] = []
    for with_ids in (True, False):
        dets = false_alarm_workload(n, with_ids)
        hours = dets["sequence"].nunique() * 1000 / FPS / 3600

        def search(dets=dets, hours=hours):
            peaks = false_tracks(dets)["peak_score"].to_numpy()
            false_track_curve(peaks, hours)
            return threshold_for_rate(peaks, hours, 0.5)

        rows.append(
            {
                "stage": "false tracks + threshold, "
                + ("track ids" if with_ids else "overlap links"),
                "sequences": int(dets["sequence"].nunique()),
                "frames": int(len(dets) // 5),
                "detections": len(dets),
                "seconds": _best(repeat, search),
            }
        )
    return rows
