"""``bench fusion``: ms per frame of the `fusion` detector against the sum of its parts.

The parts, each timed alone on the frames ``bench detectors`` uses (the crossing
encounter in each environment, 640x480 and 1280x720, one core):

- ``tbd``: the `cmo-hmm` detector with `fusion`'s TBD parameters (the TBD source
  is that detector, called as a component);
- ``difference``: gray conversion, the gyro's rotation homography (the
  registration's fallback) and the registered difference
  (`detectors.fusion.evidence.DifferenceEvidence.step`);
- ``tracking``: the measurements (silhouettes, merging) and the tracker (Kalman
  filters carried through the registration's homography, association)
  replayed on the TBD reports, blobs and homographies recorded from the other
  two parts.

``fusion`` is the whole detector; ``overhead`` is ``fusion / sum of parts - 1``
(the issue's goal: at most 0.10). The best of ``--repeat`` rounds is kept for
each, as in ``bench detectors``.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from detectors.fusion import DifferenceEvidence, FusionDetector, FusionParams
from detectors.tbd import CmoHmmDetector
from experiments.bench import BenchOptions, Row, benchmark
from experiments.benchmarks.detectors import ENVIRONMENTS, SIZES, Window, benchmark_windows


def _time_parts(window: Window, params: FusionParams) -> dict[str, float]:
    """Seconds per frame (over frames 1..n-1) of each part and of the whole."""
    frames = window.frames
    n = len(frames) - 1
    tbd = CmoHmmDetector(params.tbd)
    tbd.reset(window.camera)
    reports = [tbd.process(frames[0])]
    start = time.perf_counter()
    reports += [tbd.process(f) for f in frames[1:]]
    t_tbd = (time.perf_counter() - start) / n

    difference = DifferenceEvidence(params.difference)
    gyro = FusionDetector(params)
    gyro.reset(window.camera)
    grays, blobs, homographies = [], [], []
    t_diff = 0.0
    for k, f in enumerate(frames):
        start = time.perf_counter()
        gray = cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY)
        fallback = gyro.gyro_homography(f) if params.gyro_fallback else None
        blobs.append(difference.step(gray, (), fallback))
        homographies.append(gyro.track_homography(fallback, difference.registration))
        if k >= 1:  # the first frame only stores the image
            t_diff += time.perf_counter() - start
        grays.append(gray)
    t_diff /= n

    replay = FusionDetector(params)
    replay.reset(window.camera)
    for k, f in enumerate(frames):
        if k == 1:
            start = time.perf_counter()
        found = replay.measurements(grays[k], reports[k], blobs[k])
        replay.tracker.step(f.t, found, homographies[k] if params.register_tracks else None)
    t_track = (time.perf_counter() - start) / n

    whole = FusionDetector(params)
    whole.reset(window.camera)
    whole.process(frames[0])
    start = time.perf_counter()
    for f in frames[1:]:
        whole.process(f)
    t_whole = (time.perf_counter() - start) / n
    return {"tbd": t_tbd, "difference": t_diff, "tracking": t_track, "fusion": t_whole}


@benchmark(
    "fusion", "ms per frame of fusion against the sum of its parts (tbd, difference, tracking)"
)
def bench_fusion(options: BenchOptions) -> list[Row]:
    n_frames = 4 if options.quick else 16
    environments = ENVIRONMENTS[:1] if options.quick else ENVIRONMENTS
    repeat = 1 if options.quick else options.repeat
    params = FusionParams()
    rows: list[Row] = []
    for width, height in SIZES:
        size = f"{width}x{height}"
        windows = benchmark_windows(width, height, n_frames, environments)
        best: dict[str, float] = {}
        for _ in range(repeat):
            timed = [_time_parts(w, params) for w in windows]
            for name in timed[0]:
                seconds = float(np.mean([t[name] for t in timed]))
                best[name] = min(best.get(name, np.inf), seconds)
        parts = best["tbd"] + best["difference"] + best["tracking"]
        for name in ("tbd", "difference", "tracking"):
            rows.append({"part": name, "size": size, "ms_per_frame": 1e3 * best[name]})
        rows.append({"part": "sum of parts", "size": size, "ms_per_frame": 1e3 * parts})
        rows.append(
            {
                "part": "fusion",
                "size": size,
                "ms_per_frame": 1e3 * best["fusion"],
                "overhead": best["fusion"] / parts - 1.0,
            }
        )
    return rows
