"""``bench horizon``: milliseconds of the shared horizon stage (`detectors.horizon`).

Per image size (640x480, 1280x720) and estimate — the attitude's line, the image's
Otsu line (``pf-saa``'s), the image's ridge line (``image_method="ridge"``) — the
fastest mean time per frame over the frames of `bench detectors`' windows (the
crossing encounter in the four environments), with the estimate's mean absolute
offset from the simulator's exact horizon (`horizon_from_rotation` of the frame's
pose) on those frames: a sanity check, the error study is in
``detectors/horizon/README.md``.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from datasets.sim import SimParams, SimSequence
from detectors.horizon import (
    HorizonParams,
    horizon_from_attitude,
    horizon_from_image,
    horizon_from_rotation,
    line_errors,
)
from experiments.bench import BenchOptions, Row, benchmark
from experiments.benchmarks.detectors import ENVIRONMENTS, SIZES
from plumbing.params import make_params


def _frames(width: int, height: int, n_frames: int, environments):
    """``(camera, frame, true horizon)`` of ``n_frames`` frames per environment."""
    params = make_params(SimParams, {"camera": {"width": width, "height": height}}, "bench")
    out = []
    for environment, clouds in environments:
        seq = SimSequence(params, environment, clouds, "crossing", "same")
        for k in np.linspace(0, seq.n_frames - 1, n_frames).round().astype(int):
            truth = horizon_from_rotation(seq.camera, seq.pose(int(k)).r_wc)
            out.append((seq.camera, seq.render(int(k)), truth))
    return out


@benchmark("horizon", "ms per frame of the horizon estimates (attitude, Otsu, ridge), with errors")
def bench_horizon(options: BenchOptions) -> list[Row]:
    n_frames = 2 if options.quick else 8
    environments = ENVIRONMENTS[:1] if options.quick else ENVIRONMENTS
    repeat = 1 if options.quick else options.repeat
    methods = {
        "attitude": lambda cam, frame, gray: horizon_from_attitude(cam, frame.ownship),
        "image (otsu)": lambda cam, frame, gray: horizon_from_image(gray),
        "image (ridge)": lambda cam, frame, gray: horizon_from_image(
            gray, HorizonParams(image_method="ridge")
        ),
    }
    rows: list[Row] = []
    for width, height in SIZES:
        frames = _frames(width, height, n_frames, environments)
        grays = [cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY) for _, f, _ in frames]
        for name, method in methods.items():
            best = np.inf
            for _ in range(repeat):
                start = time.perf_counter()
                found = [method(c, f, g) for (c, f, _), g in zip(frames, grays)]
                best = min(best, (time.perf_counter() - start) / len(frames))
            offsets = [
                abs(line_errors(h, t, c.width, c.height)[1])
                for h, (c, _, t) in zip(found, frames)
                if h is not None
            ]
            rows.append(
                {
                    "estimate": name,
                    "size": f"{width}x{height}",
                    "ms_per_frame": 1e3 * best,
                    "found": f"{len(offsets)}/{len(frames)}",
                    "mean_abs_offset_px": float(np.mean(offsets)) if offsets else float("nan"),
                }
            )
    return rows
