"""`of-foe-ownship`: the paper's pipeline with the ownship's ego-motion from navigation data.

The stages of `detectors.ofdbscan` (CMO, Farnebäck flow, grid vectors, direction
test, DBSCAN), with two changes where the frame carries `datasets.model.Ownship`
data — the paper's suggested improvement, "using the motion vectors to estimate
the speed of the aircraft" turned around: the aircraft's own navigation gives the
motion the vectors should have (README in this folder):

1. the FOE is predicted from the ownship's velocity and attitude and the camera
   intrinsics (`egomotion.predicted_foe`) instead of estimated from the flow;
2. the flow is de-rotated by the gyro rate (`egomotion.rotation_homography`: the
   image motion of a camera rotating at ``omega``) before the direction test:
   by default the previous CMO frame is warped by it before the flow
   (``ownship.derotation="warp"``, for rotations of at least ``warp_min_px``),
   otherwise the rotational flow is subtracted from every grid vector of the
   measured flow (``"flow"``; README, "De-rotation").

Without navigation data (real footage: ``frame.ownship`` None) the FOE is the
paper's estimate, and without a gyro (``angular_rate`` None) there is no
de-rotation: on such frames the detector gives exactly `of-foe-dbscan`'s
detections (same seed, same parameters).

Opt-in (``horizon.suppress_below``): candidates farther than ``margin_px`` below
the horizon of the shared stage (`detectors.horizon`, the attitude's line where
known, the image's otherwise) are dropped before clustering: ground clutter.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import get_args

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.explain import Explanation
from detectors.horizon import (
    Horizon,
    HorizonParams,
    HorizonSource,
    estimate_horizon,
    signed_distance,
)
from detectors.ofdbscan.detector import (
    FlowAnalysis,
    FramePairs,
    OFDBSCANParams,
    _explanation,
    cluster_candidates,
    estimate_frame_foe,
    foe_voters,
    measure_vectors,
)
from detectors.ofdbscan.foe import FocusOfExpansion
from detectors.ofdbscan.temporal import FlowAverage
from detectors.ofdbscan.vectors import Grid
from detectors.ofownship.egomotion import (
    OwnshipParams,
    predicted_foe,
    rotation_extent,
    rotation_homography,
    rotational_flow,
    warp_previous,
)
from detectors.registry import register
from plumbing.params import param, validate


@dataclass(frozen=True)
class HorizonMaskParams:
    """The opt-in ground-clutter mask of the shared horizon stage.

    Attributes
    ----------
    suppress_below : bool
        Drop the candidates (non-conforming vectors) that lie more than
        ``margin_px`` below the horizon. Default False (the ablation's "without").
    margin_px : float
        Distance below the horizon, pixels, down to which candidates are kept.
        A collision-course intruder at the ownship's altitude is on the horizon;
        one 65 ft lower (the simulator's ``lower``) is ``atan(20 m / range)``
        below it: 2.3 degrees, 27 px at fx 686 px, at 500 m. Default 48 px
        (4 degrees at 640 px and 50 degrees of field of view).
    source : {"attitude-first", "auto", "image", "attitude"}
        Where the horizon comes from (`detectors.horizon.HorizonParams.source`).
        Default ``"attitude-first"``: the attitude's line where the frame has
        one, the image's otherwise; no horizon (nothing masked) when neither.
    """

    suppress_below: bool = False
    margin_px: float = param(48.0, ge=0, lt=1e4)
    # "none" is not a mask source: suppress_below=False is the way to have no mask.
    source: HorizonSource = param(
        "attitude-first", choices=tuple(s for s in get_args(HorizonSource) if s != "none")
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class OFOwnshipParams:
    """Parameters of `OFOwnshipDetector`.

    Attributes
    ----------
    ofdbscan : OFDBSCANParams
        Every stage of the paper's pipeline, as in ``of-foe-dbscan`` (same
        defaults); ``ofdbscan.foe`` is the fallback estimate without navigation
        data.
    ownship : OwnshipParams
        Use of the navigation data: predicted FOE, gyro de-rotation, camera mount.
    horizon : HorizonMaskParams
        The opt-in ground-clutter mask (off by default).
    """

    ofdbscan: OFDBSCANParams = field(default_factory=OFDBSCANParams)
    ownship: OwnshipParams = field(default_factory=OwnshipParams)
    horizon: HorizonMaskParams = field(default_factory=HorizonMaskParams)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class EgoMotion:
    """What the navigation data of one frame gives the analysis.

    Attributes
    ----------
    foe : FocusOfExpansion or None
        The predicted FOE (None: estimate it from the flow, unless ``still``).
    still : bool
        The ownship is not moving (predicted, so no FOE and no estimate).
    rotation : (3, 3) ndarray or None
        `egomotion.rotation_homography` of the frame interval; None: no
        de-rotation.
    horizon : Horizon or None
        The horizon for the ground-clutter mask; None: no mask.
    """

    foe: FocusOfExpansion | None = None
    still: bool = False
    rotation: np.ndarray | None = None
    horizon: Horizon | None = None


def analyse_ownship_flow(
    flow: np.ndarray,
    cmo: np.ndarray,
    grid: Grid,
    params: OFOwnshipParams,
    ego: EgoMotion,
    rng: np.random.Generator,
    average: FlowAverage | None = None,
) -> FlowAnalysis:
    """`detectors.ofdbscan.detector.analyse_flow` with the ownship's ego-motion.

    The same stages, in the same order and drawing the same random numbers, with
    three insertions: the rotational flow of ``ego.rotation`` is subtracted from
    every cell's flow first; ``ego.foe`` replaces the estimate (and with it the
    still-camera test, which the ownship's speed answers); candidates below the
    horizon margin are dropped before DBSCAN. With ``EgoMotion()`` it is
    `analyse_flow` exactly.

    Parameters
    ----------
    flow : (h, w, 2) ndarray of float32
        Flow between the previous and the current CMO frame.
    cmo : (H, W) ndarray of uint8
        The current CMO frame.
    grid : Grid
        The vector grid of the full-resolution frame.
    params : OFOwnshipParams
    ego : EgoMotion
    rng : numpy.random.Generator
        The FOE estimate's random pairs (only drawn without a predicted FOE).
    average : FlowAverage, optional
        ``ofdbscan.foe.smoothing_s``'s average (of the de-rotated cell flow).

    Returns
    -------
    FlowAnalysis
        ``vectors`` are the de-rotated ones.
    """
    p = params.ofdbscan
    rotational = None
    if ego.rotation is not None:
        rotational = rotational_flow(ego.rotation, grid.x, grid.y)
    measured = measure_vectors(flow, cmo, grid, p.vectors, subtract=rotational)
    # Updated even with a predicted FOE: the average stays that of every frame.
    voters = foe_voters(measured, grid, p.vectors, average)
    if ego.still:
        foe, reason = None, "ownship still (navigation data)"
    elif ego.foe is not None:
        foe, reason = ego.foe, ""
    else:
        foe, reason = estimate_frame_foe(measured, voters, grid, p.foe, rng)
    allowed = None
    if ego.horizon is not None:
        vectors = measured.vectors
        distance = signed_distance(ego.horizon, vectors[:, 0], vectors[:, 1])
        allowed = distance >= -params.horizon.margin_px
    return cluster_candidates(measured, foe, reason, grid, p, allowed)


@register("of-foe-ownship")
class OFOwnshipDetector:
    """The paper's detector with the FOE from the ownship's navigation and gyro
    de-rotation; the paper's estimate without navigation data.

    Parameters
    ----------
    params : OFOwnshipParams, optional
        Defaults to ``OFOwnshipParams()``.
    seed : int
        Seeds the generator of the fallback FOE estimate (created in `reset`).

    Notes
    -----
    Implements `detectors.explain.Explainable` like ``of-foe-dbscan``; its
    ``info`` adds ``foe_source`` (``"ownship"``, ``"estimate"`` or ``"none"``),
    ``derotated`` (0/1) and, with the mask on, ``horizon_source``.
    """

    Params = OFOwnshipParams

    def __init__(self, params: OFOwnshipParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else self.Params()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        """Start a sequence: keep the intrinsics, forget the previous frame, reseed."""
        self._camera = camera
        self._mount = self.params.ownship.mount
        self._rng = np.random.default_rng(self.seed)
        self._pairs = FramePairs(self.params.ofdbscan, camera.fps)

    def process(self, frame: Frame) -> list[Detection]:
        """Detections in ``frame`` (none on the first frame of a sequence)."""
        return self._step(frame, explain=False)[0]

    def explain(self, frame: Frame) -> Explanation:
        """Exactly `process`, plus the intermediate products."""
        detections, products = self._step(frame, explain=True)
        found = _explanation(detections, products, frame.image.shape[:2])
        return replace(found, info={**found.info, **products.get("ego_info", {})})

    def ego_motion(self, frame: Frame, camera: Camera) -> EgoMotion:
        """The predicted FOE, rotation and horizon of ``frame`` (see `EgoMotion`).

        ``camera`` is the sequence's, rescaled to the frame when the frame's size
        differs from it (the intrinsics scale with the image).
        """
        own_p = self.params.ownship
        own = frame.ownship
        foe, still, rotation = None, False, None
        if own is not None and own_p.predict_foe:
            foe = predicted_foe(camera, own, self._mount, own_p.min_speed_mps)
            still = foe is None
        if own is not None and own_p.derotate and own.angular_rate is not None:
            rotation = rotation_homography(
                camera, np.asarray(own.angular_rate), 1.0 / camera.fps, self._mount
            )
        horizon = None
        mask = self.params.horizon
        if mask.suppress_below:
            gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
            horizon = estimate_horizon(
                gray, camera, own, HorizonParams(source=mask.source), self._mount
            )
        return EgoMotion(foe, still, rotation, horizon)

    def _step(self, frame: Frame, explain: bool) -> tuple[list[Detection], dict | None]:
        if not hasattr(self, "_rng"):
            raise RuntimeError(f"{type(self).__name__}: call reset(camera) before process()")
        height, width = frame.image.shape[:2]
        cmo, previous, current = self._pairs.advance(frame.image)
        if previous is None:
            return [], ({"cmo": cmo} if explain else None)
        camera = _camera_for(self._camera, width, height)
        ego = self.ego_motion(frame, camera)
        own_p = self.params.ownship
        if (
            ego.rotation is not None
            and own_p.derotation == "warp"
            and rotation_extent(ego.rotation, width, height) >= own_p.warp_min_px
        ):
            # De-rotated before the flow: the analysis then has nothing to subtract.
            previous = warp_previous(previous, ego.rotation, (width, height))
            ego = replace(ego, rotation=None)
            derotated = True
        else:
            derotated = ego.rotation is not None
        flow = self._pairs.flow(previous, current)
        result = analyse_ownship_flow(
            flow, cmo, self._pairs.grid, self.params, ego, self._rng, self._pairs.average
        )
        if not explain:
            return result.detections, None
        info: dict[str, float | int | str] = {
            "foe_source": "ownship"
            if ego.foe is not None
            else ("none" if result.foe is None else "estimate"),
            "derotated": int(derotated),
        }
        if self.params.horizon.suppress_below:
            info["horizon_source"] = "none" if ego.horizon is None else ego.horizon.source
        return result.detections, {"cmo": cmo, "flow": flow, "result": result, "ego_info": info}


def _camera_for(camera: Camera, width: int, height: int) -> Camera:
    """``camera`` scaled to a ``width`` x ``height`` frame (itself when it matches)."""
    if (camera.width, camera.height) == (width, height):
        return camera
    sx, sy = width / camera.width, height / camera.height
    return Camera(
        width, height, camera.fx * sx, camera.fy * sy, camera.cx * sx, camera.cy * sy, camera.fps
    )
