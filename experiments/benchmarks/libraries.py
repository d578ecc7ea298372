"""Library routines against the project's own: speed and agreement (a library is
used where it is the right tool and not slower; requirements.txt says which).

``bench pfsaa-hysteresis``: `detectors.silhouette.hysteresis_components` (one
8-connected labelling with OpenCV, the strong components marked) against
``skimage.filters.apply_hysteresis_threshold`` followed by the labelling the
silhouette needs anyway for its boxes. Inputs: a deterministic synthetic contrast
image (half-normal noise of scale 4 gray levels, blurred blobs of 10-60 levels,
thin diagonal lines of 18 levels) at 640x480 and at the silhouette windows' usual
sizes; thresholds 12 and 24 (the extent stage's ``min_contrast`` and twice it).
``differ_px`` counts the pixels whose hysteresis mask differs (skimage is
4-connected); ``differ_4conn_px`` the same against the project's routine run
4-connected (0: the same definition).

``bench foe-ransac``: the FOE estimates of `detectors.ofdbscan.foe` — the paper's
``quadrants``, ``lstsq`` and the ``ransac`` ablation (``skimage.measure.ransac``;
the hand-written RANSAC it replaced is measured in its docstring)
— on 640x480 synthetic radial fields with a known FOE, 2.5 degrees of direction
noise and 20 % or 40 % of outlier vectors: median, 95th-percentile and largest
FOE error (px) and ms per estimate.

``bench fast-flow``: opencv-contrib's dense flows (``cv2.optflow``) as the flow of
``of-foe-dbscan-fast``, at 640x480 on `bench detectors`' windows (the crossing
encounter, four environments): ms per frame of the whole detector for the flows
`FlowParams` offers (the faithful detector, the fast variant's half-size
Farnebäck with its 8 px window, with the 15 px window it had before and with
its ``refine`` option, ``sparse_to_dense`` with its defaults and a cheaper setting) with the
F-score on those frames, and of the bare call for the contrib flows too slow to
offer (PCAFlow, dense RLOF, DeepFlow, on the half-size CMO pair). ``ratio_to_flow``
is the time over one full-resolution Farnebäck call (the faithful detector's
parameters) in the same run, ``speedup_vs_faithful`` the faithful detector's time
over it.
"""

from __future__ import annotations

import itertools
import time
from typing import get_args

import cv2
import numpy as np

from experiments.bench import BenchOptions, Row, benchmark, best_ms

#: Hysteresis thresholds of the benchmark (gray levels).
_LOW, _HIGH = 12.0, 24.0


def contrast_image(height: int, width: int, seed: int = 0) -> np.ndarray:
    """A synthetic (H, W) float32 contrast image: noise and blurred blobs."""
    rng = np.random.default_rng(seed)
    image = np.abs(rng.normal(0.0, 4.0, (height, width))).astype(np.float32)
    for _ in range(max(1, height * width // 4000)):
        centre = (int(rng.integers(0, width)), int(rng.integers(0, height)))
        cv2.circle(image, centre, int(rng.integers(2, 8)), float(rng.uniform(10, 60)), -1)
    image = cv2.GaussianBlur(image, (0, 0), 1.0)
    # Thin diagonal rims of weak contrast (1 px, 8-connected) leaving some blobs.
    for _ in range(max(1, height * width // 16000)):
        x, y = int(rng.integers(0, width)), int(rng.integers(0, height))
        cv2.line(image, (x, y), (x + 12, y + 12), 18.0, 1, cv2.LINE_8)
    return image


@benchmark("pfsaa-hysteresis", "ms of pf-saa's hysteresis against skimage's, and their agreement")
def bench_pfsaa_hysteresis(options: BenchOptions) -> list[Row]:
    from skimage.filters import apply_hysteresis_threshold

    from detectors.silhouette import hysteresis_components

    def library(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mask = apply_hysteresis_threshold(image, _LOW, _HIGH)
        _, _, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
        return mask, stats

    def four_connected(image: np.ndarray) -> np.ndarray:
        weak = (image > _LOW).view(np.uint8)
        n, labels = cv2.connectedComponents(weak, connectivity=4)
        strong = np.zeros(n, bool)
        strong[labels[image > _HIGH]] = True
        strong[0] = False
        return strong[labels]

    sizes = ((640, 480), (40, 40)) if options.quick else ((640, 480), (150, 150), (40, 40))
    repeat = 1 if options.quick else options.repeat
    rows: list[Row] = []
    for width, height in sizes:
        image = contrast_image(height, width)
        calls = 2 if options.quick else max(5, 2_000_000 // (width * height))
        labels, _, strong = hysteresis_components(image > _LOW, image > _HIGH)
        own = strong[labels]
        skimage_mask = library(image)[0]
        own_ms = best_ms(
            lambda im=image: hysteresis_components(im > _LOW, im > _HIGH), calls, repeat
        )
        lib_ms = best_ms(lambda im=image: library(im), calls, repeat)
        rows.append(
            {
                "size": f"{width}x{height}",
                "pfsaa_ms": own_ms,
                "skimage_ms": lib_ms,
                "skimage_over_pfsaa": lib_ms / own_ms,
                "mask_px": int(own.sum()),
                "differ_px": int((own != skimage_mask).sum()),
                "differ_4conn_px": int((four_connected(image) != skimage_mask).sum()),
            }
        )
    return rows


def radial_field(
    foe: tuple[float, float],
    width: int,
    height: int,
    rng: np.random.Generator,
    angle_sigma_deg: float,
    outliers: float,
    step: int = 8,
) -> np.ndarray:
    """(N, 4) grid vectors ``0.01 (p - foe)`` of a pure expansion, each turned by
    Gaussian angular noise, a fraction ``outliers`` replaced by random directions;
    vectors shorter than 0.1 px/frame (the detector's ``min_magnitude``) left out."""
    xs, ys = np.meshgrid(np.arange(step / 2, width, step), np.arange(step / 2, height, step))
    points = np.column_stack([xs.ravel(), ys.ravel()])
    flow = 0.01 * (points - np.asarray(foe))
    angle = np.radians(rng.normal(0.0, angle_sigma_deg, len(flow)))
    bad = rng.random(len(flow)) < outliers
    angle[bad] = rng.uniform(0.0, 2 * np.pi, int(bad.sum()))
    c, s = np.cos(angle), np.sin(angle)
    flow = np.column_stack([c * flow[:, 0] - s * flow[:, 1], s * flow[:, 0] + c * flow[:, 1]])
    vectors = np.column_stack([points, flow])
    return vectors[np.hypot(flow[:, 0], flow[:, 1]) >= 0.1]


@benchmark("foe-ransac", "FOE error and ms of the paper's estimate and the RANSAC ablations")
def bench_foe_ransac(options: BenchOptions) -> list[Row]:
    from detectors.ofdbscan.foe import FOEMethod, FOEParams, estimate_foe

    width, height = 640, 480
    n_fields = 4 if options.quick else 40
    rows: list[Row] = []
    for outliers in (0.2, 0.4):
        fields = []
        for k in range(n_fields):
            rng = np.random.default_rng(k)
            foe = (float(rng.uniform(100, 540)), float(rng.uniform(80, 400)))
            fields.append((foe, radial_field(foe, width, height, rng, 2.5, outliers)))
        for method in get_args(FOEMethod):
            params = FOEParams(method=method)
            errors, seconds = [], []
            for k, (truth, vectors) in enumerate(fields):
                best = float("inf")
                for _ in range(1 if options.quick else options.repeat):
                    start = time.perf_counter()
                    found, _ = estimate_foe(
                        vectors, width, height, params, np.random.default_rng(100 + k)
                    )
                    best = min(best, time.perf_counter() - start)
                seconds.append(best)
                point = None if found is None else found.point
                errors.append(
                    float("inf")
                    if point is None
                    else float(np.hypot(point[0] - truth[0], point[1] - truth[1]))
                )
            errors_a = np.array(errors)
            rows.append(
                {
                    "outliers": outliers,
                    "method": method,
                    "fields": n_fields,
                    "median_error_px": float(np.median(errors_a)),
                    "p95_error_px": float(np.percentile(errors_a, 95)),
                    "max_error_px": float(errors_a.max()),
                    "ms": 1e3 * float(np.median(seconds)),
                }
            )
    return rows


@benchmark("fast-flow", "of-foe-dbscan-fast with opencv-contrib flows: ms, ratio to Farneback, F")
def bench_fast_flow(options: BenchOptions) -> list[Row]:
    from detectors.ofdbscan.cmo import CMOParams, cmo_image
    from detectors.registry import create
    from experiments.benchmarks.detectors import (
        ENVIRONMENTS,
        benchmark_windows,
        f_score,
        time_detector,
        time_flow,
    )

    n_frames = 3 if options.quick else 12
    environments = ENVIRONMENTS[:1] if options.quick else ENVIRONMENTS
    repeat = 1 if options.quick else options.repeat
    windows = benchmark_windows(640, 480, n_frames, environments)
    s2d_cheap = {"k": 32, "use_post_proc": False}
    variants = {
        "of-foe-dbscan (faithful)": ("of-foe-dbscan", {}),
        "fast: farneback (default)": ("of-foe-dbscan-fast", {}),
        # The fast default before issue 14's analysis: the 15 px window at half size.
        "fast: farneback winsize 15": (
            "of-foe-dbscan-fast",
            {"flow": {"farneback": {"winsize": 15}}},
        ),
        # The option: the faithful flow on crops around the candidates.
        "fast: farneback + refine": ("of-foe-dbscan-fast", {"refine": {"enabled": True}}),
        "fast: sparse_to_dense": ("of-foe-dbscan-fast", {"flow": {"method": "sparse_to_dense"}}),
        "fast: sparse_to_dense k32 raw": (
            "of-foe-dbscan-fast",
            {"flow": {"method": "sparse_to_dense", "sparse_to_dense": s2d_cheap}},
        ),
    }
    half = [
        [
            cv2.resize(cmo_image(f.image, CMOParams()), (320, 240), interpolation=cv2.INTER_AREA)
            for f in w.frames
        ]
        for w in windows
    ]
    pca, deep = cv2.optflow.createOptFlow_PCAFlow(), cv2.optflow.createOptFlow_DeepFlow()
    bare = {
        "bare: PCAFlow (half size)": lambda a, b: pca.calc(a, b, None),
        "bare: dense RLOF (half size)": lambda a, b: cv2.optflow.calcOpticalFlowDenseRLOF(
            cv2.cvtColor(a, cv2.COLOR_GRAY2BGR), cv2.cvtColor(b, cv2.COLOR_GRAY2BGR), None
        ),
        "bare: DeepFlow (half size)": lambda a, b: deep.calc(a, b, None),
    }
    # Two frame pairs per window: these calls take up to a second each.
    pairs = [(a, b) for grays in half for a, b in itertools.pairwise(grays[:3])]
    best: dict[str, float] = {}
    found: dict[str, list] = {}
    for _ in range(repeat):
        # The reference next to the candidates, round after round (a shared machine).
        flow_s = float(np.mean([time_flow(w.frames) for w in windows]))
        best["reference"] = min(best.get("reference", np.inf), flow_s)
        for label, (name, overrides) in variants.items():
            timed = [time_detector(create(name, **overrides), w.camera, w.frames) for w in windows]
            best[label] = min(best.get(label, np.inf), float(np.mean([s for s, _ in timed])))
            found.setdefault(label, [d for _, d in timed])
        for label, call in bare.items():
            start = time.perf_counter()
            for a, b in pairs:
                call(a, b)
            best[label] = min(best.get(label, np.inf), (time.perf_counter() - start) / len(pairs))
    reference, faithful = best["reference"], best["of-foe-dbscan (faithful)"]
    rows: list[Row] = [
        {"flow": "farneback full size (reference)", "ms": 1e3 * reference, "ratio_to_flow": 1.0}
    ]
    for label in [*variants, *bare]:
        row: Row = {
            "flow": label,
            "ms": 1e3 * best[label],
            "ratio_to_flow": best[label] / reference,
            "speedup_vs_faithful": faithful / best[label],
        }
        if label in found:
            row["f_score"] = f_score(variants[label][0], windows, found[label])
        rows.append(row)
    return rows
