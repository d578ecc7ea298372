"""Library routines against the project's own (issue 18 point 6): speed and agreement.

``bench pfsaa-hysteresis``: `detectors.pfsaa.extent.hysteresis_components` (one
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
``quadrants``, the hand-written ``ransac`` ablation and ``skransac`` (the same
problem through ``skimage.measure.ransac``) — on synthetic radial fields with a
known FOE, 2-3 degrees of direction noise and 20 % or 40 % of outlier vectors:
median and 95th-percentile FOE error (px) and ms per estimate.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import cv2
import numpy as np

from experiments.bench import BenchOptions, Row, benchmark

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


def _best_ms(func: Callable[[], object], calls: int, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            func()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e3


@benchmark("pfsaa-hysteresis", "ms of pf-saa's hysteresis against skimage's, and their agreement")
def bench_pfsaa_hysteresis(options: BenchOptions) -> list[Row]:
    from skimage.filters import apply_hysteresis_threshold

    from detectors.pfsaa.extent import hysteresis_components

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
        labels, _, strong = hysteresis_components(image, _LOW, _HIGH)
        own = strong[labels]
        skimage_mask = library(image)[0]
        own_ms = _best_ms(lambda im=image: hysteresis_components(im, _LOW, _HIGH), calls, repeat)
        lib_ms = _best_ms(lambda im=image: library(im), calls, repeat)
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
