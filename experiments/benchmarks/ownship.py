"""``bench ownship-foe`` and ``bench horizon-error``: the accuracy studies of
`of-foe-ownship` and the horizon stage (their READMEs).

``bench ownship-foe``: the FOE error (pixels) against the simulator's exact FOE
(`SimSequence.frame_truth`) of the paper's estimate (`of-foe-dbscan`'s analysis)
and of `of-foe-ownship`'s prediction, on the same flow, per environment and
attitude-jitter level (0, 0.5 and 2 px RMS, the ``jitter`` study's spectrum),
paper profile (640x480), seed 0, the same-altitude head-on and crossing
encounters (and close-in without jitter), every 10th frame pair.

``bench horizon-error``: the tilt and offset errors of the horizon estimates
(attitude, image ``otsu``, image ``ridge``) against `horizon_from_rotation` of the
real camera's pose, per environment, the ``none`` flight and the same-altitude
crossing, paper profile, seed 0, every 10th frame. ``--quick``: two frames of one
sequence per environment (checks that it runs; the figures mean nothing).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pandas as pd

from datasets.sim import SimParams, SimSequence
from datasets.sim.scene import sim_camera
from detectors.horizon import (
    HorizonParams,
    horizon_from_attitude,
    horizon_from_image,
    horizon_from_rotation,
    line_errors,
)
from detectors.ofdbscan.cmo import cmo_image, cmo_kernel
from detectors.ofdbscan.detector import analyse_flow
from detectors.ofdbscan.flow import DenseFlow
from detectors.ofdbscan.vectors import make_grid
from detectors.ofownship import OFOwnshipDetector
from experiments.bench import BenchOptions, Row, benchmark
from experiments.benchmarks.detectors import ENVIRONMENTS
from plumbing.params import make_params

#: The seed the studies are reported on (the tests and the design used seed 1).
SEED = 0
JITTER_LEVELS_PX: tuple[float, ...] = (0.0, 0.5, 2.0)


def jitter_params(level_px: float, profile: str = "paper") -> SimParams:
    """Simulator parameters with the ``jitter`` study's attitude jitter of ``level_px``
    px RMS (half airframe motion, half 5 Hz vibration, by power)."""
    overrides: dict = {"profile": profile}
    if level_px > 0:
        fx = sim_camera(make_params(SimParams, overrides, "bench")).fx
        deg = math.degrees(level_px / fx)
        overrides["attitude_jitter"] = {
            "airframe_deg_rms": deg * math.sqrt(0.5),
            "vibration_deg_rms": deg * math.sqrt(0.5),
        }
    return make_params(SimParams, overrides, "bench")


def foe_errors(seq: SimSequence, pairs: list[int]) -> pd.DataFrame:
    """Per frame pair ``(k - 1, k)``: the estimate's and the prediction's FOE error."""
    truth = seq.frame_truth()
    detector = OFOwnshipDetector()
    detector.reset(seq.camera)
    p = detector.params.ofdbscan
    kernel, flow = cmo_kernel(p.cmo), DenseFlow(p.flow)
    grid = make_grid(seq.camera.width, seq.camera.height, p.vectors.grid_step)
    rng = np.random.default_rng(0)
    rows = []
    for k in pairs:
        f0, f1 = seq.render(k - 1), seq.render(k)
        c0, c1 = (cmo_image(f.image, p.cmo, kernel) for f in (f0, f1))
        estimate = analyse_flow(flow(flow.prepare(c0), flow.prepare(c1)), c1, grid, p, rng).foe
        predicted = detector.ego_motion(f1, seq.camera).foe
        exact = (truth.foe_x[k], truth.foe_y[k])
        rows.append((k, _error(estimate, exact), _error(predicted, exact)))
    return pd.DataFrame(rows, columns=["frame", "estimate_px", "predicted_px"])


def _error(foe, exact: tuple[float, float]) -> float:
    """Distance in pixels of an FOE's point to the exact one (NaN: none, or at infinity)."""
    point = None if foe is None else foe.point
    return math.nan if point is None else math.hypot(point[0] - exact[0], point[1] - exact[1])


@benchmark("ownship-foe", "FOE error of the paper's estimate and of the ownship prediction")
def bench_ownship_foe(options: BenchOptions) -> list[Row]:
    levels = JITTER_LEVELS_PX[::2] if options.quick else JITTER_LEVELS_PX
    rows: list[Row] = []
    for level in levels:
        params = jitter_params(level, "quick" if options.quick else "paper")
        scenarios = ("head-on", "crossing") + (("close-in",) if level == 0 else ())
        for environment, clouds in ENVIRONMENTS[:1] if options.quick else ENVIRONMENTS:
            found = []
            for scenario in scenarios[:1] if options.quick else scenarios:
                seq = SimSequence(params, environment, clouds, scenario, "same", seed=SEED)
                pairs = [1, 2] if options.quick else list(range(1, seq.n_frames, 10))
                found.append(foe_errors(seq, pairs))
            df = pd.concat(found)
            rows.append(
                {
                    "jitter_px": level,
                    "environment": f"{environment}-{'clouds' if clouds == 'yes' else 'clear'}",
                    "pairs": len(df),
                    "estimate_median_px": float(df.estimate_px.median()),
                    "estimate_p95_px": float(df.estimate_px.quantile(0.95)),
                    "predicted_max_px": float(df.predicted_px.max()),
                }
            )
    return rows


@benchmark("horizon-error", "horizon estimates against the simulator's exact horizon")
def bench_horizon_error(options: BenchOptions) -> list[Row]:
    params = make_params(SimParams, {"profile": "quick" if options.quick else "paper"}, "bench")
    methods = {"otsu": HorizonParams(), "ridge": HorizonParams(image_method="ridge")}
    rows: list[Row] = []
    for environment, clouds in ENVIRONMENTS:
        found: dict[str, list[tuple[float, float]]] = {"attitude": [], **{m: [] for m in methods}}
        n = 0
        for scenario in ("none",) if options.quick else ("none", "crossing"):
            seq = SimSequence(params, environment, clouds, scenario, "same", seed=SEED)
            cam = seq.camera
            frames = [0, 1] if options.quick else range(0, seq.n_frames, 10)
            for k in frames:
                n += 1
                frame = seq.render(k)
                truth = horizon_from_rotation(cam, seq.pose(k).r_wc)
                gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
                att = horizon_from_attitude(cam, frame.ownship)
                found["attitude"].append(line_errors(att, truth, cam.width, cam.height))
                for name, hp in methods.items():
                    est = horizon_from_image(gray, hp)
                    if est is not None:
                        found[name].append(line_errors(est, truth, cam.width, cam.height))
        for name, errors in found.items():
            angle = np.array([a for a, _ in errors])
            offset = np.array([o for _, o in errors])
            rows.append(
                {
                    "environment": f"{environment}-{'clouds' if clouds == 'yes' else 'clear'}",
                    "estimate": name,
                    "found": f"{len(errors)}/{n}",
                    "angle_median_deg": float(np.median(angle)) if len(angle) else math.nan,
                    "angle_max_deg": float(angle.max()) if len(angle) else math.nan,
                    "offset_median_px": float(np.median(offset)) if len(offset) else math.nan,
                    "abs_offset_median_px": float(np.median(np.abs(offset)))
                    if len(offset)
                    else math.nan,
                    "abs_offset_p95_px": float(np.quantile(np.abs(offset), 0.95))
                    if len(offset)
                    else math.nan,
                }
            )
    return rows
