"""`of-foe-dbscan` and `of-foe-dbscan-fast`: the paper's detector.

CMO -> dense optical flow -> focus of expansion -> non-conforming vectors -> DBSCAN
(Vera-Yanez et al. 2024, section 3 and Figure 2). Each stage is a module of this
package; ``README.md`` beside it documents every parameter and every
interpretation of the paper. Per frame:

1. `cmo.cmo_image`: gray, close-minus-open;
2. `flow.DenseFlow`: flow from the previous CMO frame to this one (the first frame
   of a sequence, or one whose size changed, only primes the detector and yields
   no detections);
3. `vectors.cell_flow`, `vectors.textured_cells`, `vectors.select_vectors`: mean
   flow per grid cell, textured and moving cells;
4. `foe.estimate_foe`: the FOE of those vectors (None without ego-motion); the
   ablation ``foe.smoothing_s > 0`` estimates it from the cells' flow averaged
   over the last ``smoothing_s`` seconds instead (`temporal.FlowAverage`);
5. `vectors.deviation_angles`: vectors at least ``min_candidate_magnitude`` long
   that deviate from the direction away from the FOE by more than
   ``max_deviation_deg`` are candidates — all of them when there is no FOE (a
   still camera: whatever moves is not background);
6. `clustering`: DBSCAN on the candidates, one detection per cluster at least
   ``min_width_px`` wide.

The two registered detectors differ only in their default flow: the faithful one
runs Farnebäck at full resolution, the fast one at half resolution with one
iteration per pyramid level and an 8 px window (the faithful 15 px window's
footprint in full-size pixels).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.explain import Explanation
from detectors.ofdbscan.clustering import ClusterParams, cluster_detections, cluster_labels
from detectors.ofdbscan.cmo import CMOParams, cmo_image, cmo_kernel
from detectors.ofdbscan.flow import DenseFlow, FarnebackParams, FlowParams
from detectors.ofdbscan.foe import FocusOfExpansion, FOEParams, estimate_foe, no_foe_reason
from detectors.ofdbscan.refine import RefineParams, refine_cells
from detectors.ofdbscan.temporal import FlowAverage, smoothing_weight
from detectors.ofdbscan.vectors import (
    Grid,
    VectorParams,
    cell_flow,
    deviation_angles,
    make_grid,
    residual_flow,
    select_vectors,
    textured_cells,
)
from detectors.registry import register
from plumbing.params import validate


@dataclass(frozen=True)
class OFDBSCANParams:
    """Parameters of `OFDBSCANDetector`, one group per stage (see each class).

    Attributes
    ----------
    cmo : CMOParams
        Close-minus-open filter (default: 11 px square element).
    flow : FlowParams
        Dense flow (default: Farnebäck at full resolution, OpenCV's example
        parameters).
    vectors : VectorParams
        Vector grid (8 px) and conformance test (30 degrees).
    foe : FOEParams
        FOE estimate (default: the paper's quadrant intersections).
    cluster : ClusterParams
        DBSCAN (eps 12 px, min_samples 3), 32 px minimum width, score rule.
    """

    cmo: CMOParams = field(default_factory=CMOParams)
    flow: FlowParams = field(default_factory=FlowParams)
    vectors: VectorParams = field(default_factory=VectorParams)
    foe: FOEParams = field(default_factory=FOEParams)
    cluster: ClusterParams = field(default_factory=ClusterParams)

    def __post_init__(self) -> None:
        validate(self)


#: The fast variant's Farnebäck averaging window, pixels of the half-size image:
#: the faithful 15 px window's footprint in full-resolution pixels (15 x 0.5,
#: rounded up). The window is counted in pixels of the image the flow runs on, so
#: keeping 15 at half size would average over 30 full-size pixels (README, "The
#: fast variant").
FAST_WINSIZE = 8


def _fast_flow() -> FlowParams:
    return FlowParams(scale=0.5, farneback=FarnebackParams(winsize=FAST_WINSIZE, iterations=1))


@dataclass(frozen=True)
class OFDBSCANFastParams(OFDBSCANParams):
    """Parameters of `OFDBSCANFastDetector`: `OFDBSCANParams` with a cheaper flow.

    Attributes
    ----------
    flow : FlowParams
        Farnebäck on the CMO pair downscaled by 2, one iteration per pyramid level
        and the faithful window's full-resolution footprint (``FlowParams(scale=0.5,
        farneback=FarnebackParams(winsize=8, iterations=1))``): about a sixth of the
        cost of the faithful flow at 640x480 on one core. Measured (README, "The
        fast variant"): one iteration costs no F-score; the half size does, through
        the window alone (15 px of the half-size image = 30 full-size pixels
        spreads a small intruder's motion into the flat sky around it and mixes it
        with the background's). OpenCV's DIS flow (``flow.method="dis"``) is
        cheaper still but returns large spurious vectors on the low-texture sky and
        sea of the simulator, so it is not the default.
    refine : RefineParams
        Off by default: with ``refine.enabled`` the faithful full-resolution flow
        is computed on crops around the half-size flow's candidates and the
        candidate test and DBSCAN redone there (`detectors.ofdbscan.refine`;
        README "The fast variant": precision as the faithful detector's, at
        about 4x instead of 5x its speed).
    """

    flow: FlowParams = field(default_factory=_fast_flow)
    refine: RefineParams = field(default_factory=RefineParams)


@register("of-foe-dbscan")
class OFDBSCANDetector:
    """The paper's detector, faithful where the paper is specific.

    Parameters
    ----------
    params : OFDBSCANParams, optional
        Defaults to ``OFDBSCANParams()``.
    seed : int
        Seeds the generator of the FOE's random vector pairs (created in `reset`).

    Notes
    -----
    Implements `detectors.explain.Explainable`: `explain` returns the CMO image,
    the flow, the FOE, all moving vectors, the candidates and their clusters.
    """

    Params = OFDBSCANParams

    def __init__(self, params: OFDBSCANParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else self.Params()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        """Start a sequence: forget the previous frame and the flow average, reseed
        the generator."""
        self._rng = np.random.default_rng(self.seed)
        self._pairs = FramePairs(self.params, camera.fps)

    def process(self, frame: Frame) -> list[Detection]:
        """Detections in ``frame`` (none on the first frame of a sequence)."""
        return self._step(frame, explain=False)[0]

    def explain(self, frame: Frame) -> Explanation:
        """Exactly `process`, plus the intermediate products (Figure 3's panels)."""
        detections, products = self._step(frame, explain=True)
        return _explanation(detections, products, frame.image.shape[:2])

    def _step(self, frame: Frame, explain: bool) -> tuple[list[Detection], dict | None]:
        if not hasattr(self, "_rng"):
            raise RuntimeError(f"{type(self).__name__}: call reset(camera) before process()")
        cmo, previous, current = self._pairs.advance(frame.image)
        if previous is None:
            return [], ({"cmo": cmo} if explain else None)
        flow = self._pairs.flow(previous, current)
        result = analyse_flow(
            flow, cmo, self._pairs.grid, self.params, self._rng, self._pairs.average
        )
        if not explain:
            return result.detections, None
        return result.detections, {"cmo": cmo, "flow": flow, "result": result}


class FramePairs:
    """Stages 1-2's per-sequence state, shared by `of-foe-dbscan` and `of-foe-ownship`:
    the CMO of each frame, the flow's prepared previous frame, the vector grid and
    the temporal flow average (``foe.smoothing_s > 0``).

    Parameters
    ----------
    params : OFDBSCANParams
        ``cmo``, ``flow``, ``vectors.grid_step`` and ``foe.smoothing_s`` are used.
    fps : float
        The sequence's frame rate (the average's weight).
    """

    def __init__(self, params: OFDBSCANParams, fps: float) -> None:
        self.flow = DenseFlow(params.flow)
        self.grid: Grid | None = None
        self.average = (
            FlowAverage(smoothing_weight(params.foe.smoothing_s, fps))
            if params.foe.smoothing_s > 0
            else None
        )
        self._params = params
        self._kernel = cmo_kernel(params.cmo)
        self._previous: np.ndarray | None = None

    def advance(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Stage 1 on ``image`` (H, W, 3 uint8) and the pair for stage 2.

        Returns ``(cmo, previous, current)``: the CMO frame and the flow's prepared
        previous and current frames; ``previous`` is None on the first frame of a
        sequence or one whose size changed (which only primes the detector and
        starts a new average). ``grid`` is then that of this frame's size.
        """
        height, width = image.shape[:2]
        cmo = cmo_image(image, self._params.cmo, self._kernel)
        current = self.flow.prepare(cmo)
        previous, self._previous = self._previous, current
        if self.grid is None or (self.grid.width, self.grid.height) != (width, height):
            self.grid = make_grid(width, height, self._params.vectors.grid_step)
        if previous is None or previous.shape != current.shape:
            if self.average is not None:  # a new sequence or view: a new average
                self.average.reset()
            return cmo, None, current
        return cmo, previous, current


@dataclass(frozen=True)
class FlowAnalysis:
    """Stages 3-6 of one frame (what `analyse_flow` found).

    Attributes
    ----------
    detections : list of Detection
        Best score first.
    vectors : (M, 4) ndarray
        The moving, textured grid vectors ``x, y, dx, dy``.
    n_textured : int
        Textured grid cells (moving or not).
    foe : FocusOfExpansion or None
        None when no FOE could be estimated (``reason`` says why).
    reason : str
        Why there is no FOE (empty when there is one).
    kept : (N, 4) ndarray
        The candidates: non-conforming vectors (all of ``vectors`` without an FOE).
    labels : (N,) ndarray of int
        DBSCAN label of each candidate, -1 for noise.
    """

    detections: list[Detection]
    vectors: np.ndarray
    n_textured: int
    foe: FocusOfExpansion | None
    reason: str
    kept: np.ndarray
    labels: np.ndarray


@dataclass(frozen=True)
class MeasuredVectors:
    """Stage 3 of one frame: the grid's cell flow and the moving, textured vectors.

    Attributes
    ----------
    cells : (rows, cols, 2) ndarray
        Mean flow of each grid cell, full-resolution pixels per frame.
    textured : (rows, cols) ndarray of bool
        Cells with enough CMO texture for their flow to count.
    n_textured : int
        ``textured``'s count.
    vectors : (M, 4) ndarray
        The moving, textured grid vectors ``x, y, dx, dy``.
    """

    cells: np.ndarray
    textured: np.ndarray
    n_textured: int
    vectors: np.ndarray


def measure_vectors(
    flow: np.ndarray,
    cmo: np.ndarray,
    grid: Grid,
    params: VectorParams,
    subtract: np.ndarray | None = None,
) -> MeasuredVectors:
    """Stage 3: cell flow, texture test and vector selection.

    Parameters
    ----------
    flow, cmo, grid
        As in `analyse_flow`.
    params : VectorParams
    subtract : (rows, cols, 2) ndarray, optional
        A known flow subtracted from every cell's before the selection
        (`of-foe-ownship`'s gyro de-rotation). None: nothing subtracted.

    Returns
    -------
    MeasuredVectors
    """
    textured = textured_cells(cmo, grid, params)
    cells = cell_flow(flow, grid)
    if subtract is not None:
        cells = cells - subtract
    vectors = select_vectors(cells, textured, grid, params.min_magnitude)
    return MeasuredVectors(cells, textured, int(np.count_nonzero(textured)), vectors)


def foe_voters(
    measured: MeasuredVectors,
    grid: Grid,
    params: VectorParams,
    average: FlowAverage | None,
) -> np.ndarray:
    """The vectors the FOE is estimated from: this frame's, or (``average`` given,
    which is updated with this frame's cells) the averaged cells' vectors."""
    if average is None:
        return measured.vectors
    background = average.update(measured.cells)
    return select_vectors(background, measured.textured, grid, params.min_magnitude)


def estimate_frame_foe(
    measured: MeasuredVectors,
    voters: np.ndarray,
    grid: Grid,
    params: FOEParams,
    rng: np.random.Generator,
) -> tuple[FocusOfExpansion | None, str]:
    """Stage 4: the FOE of ``voters``, unless this frame's vectors say there is none
    (a still camera, too little texture): ``(foe, reason)``, ``reason`` empty with
    an FOE. Draws from ``rng`` only when it estimates."""
    vectors = measured.vectors
    n_moving = int(np.count_nonzero((vectors[:, 2] != 0) | (vectors[:, 3] != 0)))
    reason = no_foe_reason(n_moving, measured.n_textured, params)
    if reason is not None:
        return None, reason
    return estimate_foe(voters, grid.width, grid.height, params, rng)


def cluster_candidates(
    measured: MeasuredVectors,
    foe: FocusOfExpansion | None,
    reason: str,
    grid: Grid,
    params: OFDBSCANParams,
    allowed: np.ndarray | None = None,
) -> FlowAnalysis:
    """Stages 5-6: the non-conforming vectors of ``foe`` (all moving ones without an
    FOE) and their DBSCAN clusters.

    Parameters
    ----------
    measured : MeasuredVectors
    foe : FocusOfExpansion or None
    reason : str
        Why there is no FOE (empty with one), passed on to the result.
    grid : Grid
    params : OFDBSCANParams
        ``vectors`` (the conformance test) and ``cluster``.
    allowed : (M,) ndarray of bool, optional
        Which of ``measured.vectors`` may be candidates at all (`of-foe-ownship`'s
        horizon mask). None: all.

    Returns
    -------
    FlowAnalysis
    """
    vectors = measured.vectors
    width, height = grid.width, grid.height
    foe_h = foe.array if foe is not None else None
    deviation = deviation_angles(vectors, foe_h)
    long_enough = np.hypot(vectors[:, 2], vectors[:, 3]) >= params.vectors.min_candidate_magnitude
    candidate = long_enough & (deviation > math.radians(params.vectors.max_deviation_deg))
    if allowed is not None:
        candidate &= allowed
    kept = vectors[candidate]
    labels = cluster_labels(kept, params.cluster)
    residual = residual_flow(kept, foe_h)
    detections = cluster_detections(
        kept, labels, deviation[candidate], residual, grid.cell, (width, height), params.cluster
    )
    return FlowAnalysis(detections, vectors, measured.n_textured, foe, reason, kept, labels)


def analyse_flow(
    flow: np.ndarray,
    cmo: np.ndarray,
    grid: Grid,
    params: OFDBSCANParams,
    rng: np.random.Generator,
    average: FlowAverage | None = None,
) -> FlowAnalysis:
    """From a dense flow field to detections: vectors, FOE, candidates, clusters
    (`measure_vectors`, `foe_voters`, `estimate_frame_foe`, `cluster_candidates`).

    Parameters
    ----------
    flow : (h, w, 2) ndarray of float32
        Flow between the previous and the current CMO frame (possibly of the
        downscaled pair: ``w / grid.width`` is the scale).
    cmo : (H, W) ndarray of uint8
        The current CMO frame (the texture test).
    grid : Grid
        The vector grid of the full-resolution frame.
    params : OFDBSCANParams
        The detector's parameters (``vectors``, ``foe``, ``cluster``).
    rng : numpy.random.Generator
        The detector's generator (the FOE's random pairs).
    average : FlowAverage, optional
        The temporal average of the cell flow (`detectors.ofdbscan.temporal`),
        updated here with this frame's: the FOE is estimated from the averaged
        vectors of the textured cells. None: from this frame's vectors alone.
        Either way the still-camera test and the candidates use this frame's.

    Returns
    -------
    FlowAnalysis
    """
    measured = measure_vectors(flow, cmo, grid, params.vectors)
    voters = foe_voters(measured, grid, params.vectors, average)
    foe, reason = estimate_frame_foe(measured, voters, grid, params.foe, rng)
    return cluster_candidates(measured, foe, reason, grid, params)


@register("of-foe-dbscan-fast")
class OFDBSCANFastDetector(OFDBSCANDetector):
    """The paper's pipeline with a cheaper flow (half resolution); see `OFDBSCANFastParams`."""

    Params = OFDBSCANFastParams

    def reset(self, camera: Camera) -> None:
        super().reset(camera)
        self._previous_cmo: np.ndarray | None = None

    def _step(self, frame: Frame, explain: bool) -> tuple[list[Detection], dict | None]:
        if not self.params.refine.enabled:
            return super()._step(frame, explain)
        if not hasattr(self, "_rng"):
            raise RuntimeError(f"{type(self).__name__}: call reset(camera) before process()")
        cmo, previous, current = self._pairs.advance(frame.image)
        previous_cmo, self._previous_cmo = self._previous_cmo, cmo
        if previous is None or previous_cmo is None:
            return [], ({"cmo": cmo} if explain else None)
        flow = self._pairs.flow(previous, current)
        grid, params = self._pairs.grid, self.params
        measured = measure_vectors(flow, cmo, grid, params.vectors)
        voters = foe_voters(measured, grid, params.vectors, self._pairs.average)
        foe, reason = estimate_frame_foe(measured, voters, grid, params.foe, self._rng)
        result = cluster_candidates(measured, foe, reason, grid, params)
        # Without an FOE every moving vector is a candidate: nothing to narrow down.
        if foe is not None and len(result.kept):
            cells, _ = refine_cells(
                measured.cells, result.kept, previous_cmo, cmo, grid, params.refine
            )
            vectors = select_vectors(cells, measured.textured, grid, params.vectors.min_magnitude)
            refined = MeasuredVectors(cells, measured.textured, measured.n_textured, vectors)
            result = cluster_candidates(refined, foe, reason, grid, params)
        if not explain:
            return result.detections, None
        # The flow shown is the half-size one; the vectors are the refined ones.
        return result.detections, {"cmo": cmo, "flow": flow, "result": result}


def _explanation(
    detections: list[Detection], products: dict, shape: tuple[int, int]
) -> Explanation:
    """Pack the products of `OFDBSCANDetector._step` (only `explain` pays for this)."""
    height, width = shape
    flow = products.get("flow")
    if flow is not None and flow.shape[:2] != (height, width):
        # Downscaled flow: shown at full resolution, displacements in full-size pixels.
        sx, sy = width / flow.shape[1], height / flow.shape[0]
        flow = cv2.resize(flow, (width, height), interpolation=cv2.INTER_LINEAR) * np.float32(
            [sx, sy]
        )
    result: FlowAnalysis | None = products.get("result")
    if result is None:  # first frame
        empty = np.zeros((0, 4))
        return Explanation(
            detections=tuple(detections),
            images={"cmo": _read_only(products["cmo"])},
            vectors=empty,
            labels=np.zeros(0, dtype=np.int64),
            field_vectors=empty,
            info={"foe_reason": "first frame: no flow yet", "n_moving": 0, "n_candidates": 0},
        )
    foe = result.foe
    point = foe.point if foe is not None else None
    info: dict[str, float | int | str] = {
        "foe_reason": result.reason,
        "n_textured": result.n_textured,
        "n_moving": len(result.vectors),
        "n_candidates": len(result.kept),
    }
    if foe is not None:
        info["foe_method"] = foe.method
        info["foe_inlier_fraction"] = foe.inlier_fraction
        # +1: the flow diverges from the point (an FOE), -1: it converges to it.
        info["foe_sign"] = 1 if foe.h[2] >= 0 else -1
    return Explanation(
        detections=tuple(detections),
        images={"cmo": _read_only(products["cmo"])},
        flow=_read_only(flow),
        foe=point,
        foe_direction=foe.direction if foe is not None and point is None else None,
        vectors=_read_only(result.kept),
        labels=_read_only(result.labels),
        field_vectors=_read_only(result.vectors),
        info=info,
    )


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view
