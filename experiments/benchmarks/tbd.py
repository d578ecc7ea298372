"""Benchmarks of the track-before-detect detectors (`detectors.tbd`).

``bench tbd``: milliseconds of the stages of one frame at 640x480 and 1280x720,
including the three implementations of the Viterbi filter's non-flat dilation
(grouped flat dilations, shifted copies, ``scipy.ndimage.grey_dilation``).

``bench tbd-calib``: the test statistics of ``cmo-hmm`` and ``cmo-viterbi``
on target-free noise frames (featureless sky), the figures behind
`calibration.NOISE_THRESHOLDS`: per size and noise level, the mean, the 0.999
quantile and the maximum of the statistic on the frames after the warm-up (on
which a detection could be declared) and the false alarm rate of the
featureless-sky threshold; pooled, the threshold for a false alarm rate of
1e-3 per frame and the false alarm rates of the featureless-sky and of the
default threshold.

``bench tbd-calib-sim``: the same on the flight simulator's intruder-free
``none`` sequences (one per environment and sky, 640x480, 202 frames) of the
seeds `SIM_CALIBRATION_SEEDS` (seed 1; never seed 0, the grid the paper tables are
scored on): per environment, the statistic's mean, quantiles and maximum after
the warm-up, and pooled, the thresholds for false alarm rates of 1e-2 and 1e-3
per frame and the false alarm rate of the default threshold. These are the
figures behind the detectors' default thresholds.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from skimage.feature import peak_local_max

from datasets.model import Camera, Sequence
from datasets.sim.dataset import SimDataset
from datasets.sim.params import SimParams
from detectors.tbd.calibration import (
    NOISE_THRESHOLDS,
    false_alarm_rate,
    false_alarm_threshold,
    noise_frames,
    statistic_trace,
)
from detectors.tbd.detectors import CmoHmmDetector, CmoViterbiDetector
from detectors.tbd.extraction import find_peaks
from detectors.tbd.hmm import hmm_step, prediction_kernel
from detectors.tbd.measurement import cmo_response, likelihood
from detectors.tbd.params import DecisionParams
from detectors.tbd.transitions import filter_bank_patches
from detectors.tbd.viterbi import METHODS, grouped_masks, log_patch, max_product_predict
from experiments.bench import BenchOptions, Row, benchmark, best_ms

SIZES: tuple[tuple[int, int], ...] = ((640, 480), (1280, 720))

#: Simulator seeds of ``tbd-calib-sim`` (seed 0 renders the scored grid: not used).
#: Seed 1, the tuning seed, gave the default thresholds (748 frames after the
#: warm-up); more seeds would refine the tail, at some 20 s of rendering each sequence.
SIM_CALIBRATION_SEEDS: tuple[int, ...] = (1,)
#: False alarm rates per frame reported by ``tbd-calib-sim``.
SIM_CALIBRATION_RATES: tuple[float, ...] = (1e-2, 1e-3)

#: Noise levels (gray levels RMS) of the calibration.
CALIBRATION_SIGMAS: tuple[float, ...] = (2.0, 4.0, 8.0)
CALIBRATION_RATE = 1e-3
#: Sequences per size and noise level, and frames per sequence: many short
#: sequences, since the statistic's tail comes mostly from the frames soon after
#: the warm-up.
CALIBRATION_RUNS: tuple[int, int] = (12, 60)


@benchmark("tbd", "ms of the stages of the CMO + HMM / Viterbi filters, and 3 max-product methods")
def bench_tbd(options: BenchOptions) -> list[Row]:
    calls = 2 if options.quick else 20
    repeat = 1 if options.quick else options.repeat
    rng = np.random.default_rng(0)
    defaults = CmoHmmDetector.Params()
    patch = filter_bank_patches(
        defaults.bank.n_filters,
        defaults.bank.patch_radius,
        defaults.bank.patch_floor,
        defaults.bank.patch_spread,
    )[0]
    kernel = prediction_kernel(patch)
    log_t = log_patch(patch, defaults.bank.jump)
    masks = grouped_masks(log_t)
    rows: list[Row] = []
    for width, height in SIZES:
        size = f"{width}x{height}"
        gray = np.clip(rng.normal(128, 4, (height, width)), 0, 255).astype(np.uint8)
        response = cmo_response(gray)
        b = likelihood(response)
        prob = np.full((height, width), 1.0 / (width * height), np.float32)
        log_delta = rng.normal(size=(height, width)).astype(np.float32)
        stages: dict[str, Callable[[], object]] = {
            "cmo (1-D lines)": lambda g=gray: cmo_response(g),
            "likelihood (gaussian)": lambda r=response: likelihood(r),
            "hmm step, one filter": lambda p=prob, b=b: hmm_step(p, b, kernel, defaults.bank.jump),
            # The stationary stage's 8 CMO peaks 10 px apart: the hand-written
            # find_peaks (cv2.dilate) against skimage.feature.peak_local_max.
            "8 peaks, find_peaks (cv2.dilate)": lambda r=response: find_peaks(r, 8, 10.0, 0.0),
            "8 peaks, skimage peak_local_max": lambda r=response: peak_local_max(
                r, min_distance=10, threshold_abs=0.0, num_peaks=8, exclude_border=False, p_norm=2
            ),
        }
        for method in METHODS:
            label = f"grouped, {len(masks)} dilations" if method == "grouped" else method
            stages[f"max-product predict, {label}"] = lambda m=method, ld=log_delta: (
                max_product_predict(ld, log_t, m, masks)
            )
        for name, func in stages.items():
            rows.append({"stage": name, "size": size, "ms": best_ms(func, calls, repeat)})
    return rows


@benchmark("tbd-calib", "test statistics of cmo-hmm / cmo-viterbi on noise: thresholds")
def bench_tbd_calibration(options: BenchOptions) -> list[Row]:
    n_sequences, n_frames = CALIBRATION_RUNS
    sizes = ((160, 120),) if options.quick else SIZES
    rows: list[Row] = []
    for cls, name in ((CmoHmmDetector, "cmo-hmm"), (CmoViterbiDetector, "cmo-viterbi")):
        defaults = cls.Params()
        sky = NOISE_THRESHOLDS[name]
        burn_in = defaults.decision.warmup
        if options.quick:  # two short sequences per noise level: checks that it runs
            n_sequences, n_frames = 2, burn_in + 10
        params = cls.Params(
            decision=DecisionParams(threshold=1e9)
        )  # never declare: only the statistic is wanted
        traces = []
        for width, height in sizes:
            camera = Camera.from_fov(width, height, 50.0, 15.0)
            for i, sigma in enumerate(CALIBRATION_SIGMAS):
                group = [
                    statistic_trace(
                        cls(params),
                        camera,
                        noise_frames(width, height, n_frames, sigma, seed=1000 * i + j),
                    )
                    for j in range(n_sequences)
                ]
                traces += group
                tail = np.concatenate([t[burn_in:] for t in group])
                rows.append(
                    {
                        "detector": cls.__name__,
                        "size": f"{width}x{height}",
                        "sigma": sigma,
                        "frames": int(tail.size),
                        "mean": float(tail.mean()),
                        "q0.999": float(np.quantile(tail, 0.999)),
                        "max": float(tail.max()),
                        "fa_rate_sky": false_alarm_rate(group, sky, burn_in),
                    }
                )
        pooled = sum(t[burn_in:].size for t in traces)
        rate = max(CALIBRATION_RATE, 1.0 / pooled)
        rows.append(
            {
                "detector": cls.__name__,
                "size": "pooled",
                "frames": int(pooled),
                "threshold_at_rate": false_alarm_threshold(traces, rate, burn_in),
                "rate": rate,
                "max": float(max(t[burn_in:].max() for t in traces)),
                "sky_threshold": sky,
                "fa_rate_sky": false_alarm_rate(traces, sky, burn_in),
                "default_threshold": defaults.decision.threshold,
                "fa_rate_default": false_alarm_rate(traces, defaults.decision.threshold, burn_in),
            }
        )
    return rows


def _none_sequences(seeds: tuple[int, ...], quick: bool) -> list[Sequence]:
    """The simulator's intruder-free sequences of ``seeds`` (one per environment and sky)."""
    params = SimParams(profile="quick" if quick else "paper", include_none=True)
    out = []
    for seed in seeds:
        out += [
            s for s in SimDataset(params, seed=seed).sequences() if s.meta["scenario"] == "none"
        ]
    return out


@benchmark("tbd-calib-sim", "statistics of cmo-hmm / cmo-viterbi on intruder-free sim footage")
def bench_tbd_calibration_sim(options: BenchOptions) -> list[Row]:
    seeds = SIM_CALIBRATION_SEEDS[:1] if options.quick else SIM_CALIBRATION_SEEDS
    sequences = _none_sequences(seeds, options.quick)
    classes = (CmoHmmDetector, CmoViterbiDetector)
    traces: dict[type, dict[str, list[np.ndarray]]] = {cls: {} for cls in classes}
    for sequence in sequences:  # render each sequence once, for both detectors
        detectors = [cls(cls.Params(decision=DecisionParams(threshold=1e9))) for cls in classes]
        for detector in detectors:
            detector.reset(sequence.camera)
        values: list[list[float]] = [[] for _ in classes]
        for frame in sequence.frames():
            for detector, out in zip(detectors, values):
                detector.process(frame)
                out.append(detector.statistic)
        place = f"{sequence.meta['environment']}-{sequence.meta['clouds']}"
        for cls, out in zip(classes, values):
            traces[cls].setdefault(place, []).append(np.asarray(out))
    rows: list[Row] = []
    for cls in classes:
        defaults = cls.Params()
        burn_in = defaults.decision.warmup
        pooled: list[np.ndarray] = []
        for place, group in traces[cls].items():
            pooled += group
            tail = np.concatenate([t[burn_in:] for t in group])
            rows.append(
                {
                    "detector": cls.__name__,
                    "footage": place,
                    "frames": int(tail.size),
                    "mean": float(tail.mean()),
                    "q0.99": float(np.quantile(tail, 0.99)),
                    "max": float(tail.max()),
                    "fa_rate_default": false_alarm_rate(
                        group, defaults.decision.threshold, burn_in
                    ),
                }
            )
        n = sum(t[burn_in:].size for t in pooled)
        row: Row = {"detector": cls.__name__, "footage": "pooled", "frames": int(n)}
        for rate in SIM_CALIBRATION_RATES:
            usable = max(rate, 1.0 / n)
            row[f"threshold@{rate:g}"] = false_alarm_threshold(pooled, usable, burn_in)
        row["max"] = float(max(t[burn_in:].max() for t in pooled))
        row["default_threshold"] = defaults.decision.threshold
        row["fa_rate_default"] = false_alarm_rate(pooled, defaults.decision.threshold, burn_in)
        rows.append(row)
    return rows
