"""Stage 2: dense optical flow between the previous and the current CMO frame.

"Subsequently, motion vectors are obtained by comparing the current image frame
with its predecessor using the Gunnar–Farnebäck (GF) dense optical flow method
[39]" (Vera-Yanez et al. 2024, section 3). The faithful detector calls OpenCV's
``calcOpticalFlowFarneback`` at full resolution with every parameter exposed; the
fast variant runs it on a downscaled image pair. OpenCV's DIS flow (Kroeger et al.
2016) is offered as a cheaper alternative. Flow fields follow OpenCV:
``prev(y, x) ~ next(y + v, x + u)`` with ``flow[..., 0] = u`` (px/frame along x)
and ``flow[..., 1] = v`` (along y).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import cv2
import numpy as np

from plumbing.params import param, validate

#: The dense flow methods of `FlowParams.method`.
FlowMethod = Literal["farneback", "dis", "sparse_to_dense"]


@dataclass(frozen=True)
class FarnebackParams:
    """Every parameter of ``cv2.calcOpticalFlowFarneback``.

    The paper states none; the defaults are OpenCV's documented example values
    (``samples/python/opt_flow.py``: 0.5, 3, 15, 3, 5, 1.2, 0), the values most
    implementations of the paper's pipeline start from.

    Attributes
    ----------
    pyr_scale : float
        Scale between pyramid levels, in (0, 1); 0.5 is the classical pyramid.
    levels : int
        Pyramid levels including the full image (1 = no pyramid). 3 levels reach
        displacements of about ``winsize * 2**(levels-1) / 2`` = 30 px.
    winsize : int
        Averaging window, pixels. 15: robust to noise at some blur of the field.
    iterations : int
        Iterations per pyramid level. 3.
    poly_n : {5, 7}
        Neighbourhood of the polynomial expansion, pixels (OpenCV accepts 5 or 7).
    poly_sigma : float
        Gaussian sigma of the polynomial expansion; OpenCV recommends 1.1 for
        ``poly_n=5`` and 1.5 for 7; its sample uses 1.2.
    gaussian_window : bool
        ``OPTFLOW_FARNEBACK_GAUSSIAN``: a Gaussian instead of a box window (more
        accurate, slower). Off, as in OpenCV's sample.
    use_initial_flow : bool
        ``OPTFLOW_USE_INITIAL_FLOW``: start from the previous frame's flow. Off: the
        paper compares each frame with its predecessor only.
    """

    pyr_scale: float = param(0.5, gt=0, lt=1)
    levels: int = param(3, integer=True, ge=1)
    winsize: int = param(15, integer=True, ge=1)
    iterations: int = param(3, integer=True, ge=1)
    poly_n: int = param(5, choices=(5, 7))
    poly_sigma: float = param(1.2, gt=0)
    gaussian_window: bool = False
    use_initial_flow: bool = False

    def __post_init__(self) -> None:
        validate(self)

    @property
    def flags(self) -> int:
        """The OpenCV ``flags`` integer."""
        flags = cv2.OPTFLOW_FARNEBACK_GAUSSIAN if self.gaussian_window else 0
        return flags | (cv2.OPTFLOW_USE_INITIAL_FLOW if self.use_initial_flow else 0)

    def args(self) -> tuple[float, int, int, int, int, float, int]:
        """Positional arguments after ``flow`` of ``cv2.calcOpticalFlowFarneback``.

        ``(pyr_scale, levels, winsize, iterations, poly_n, poly_sigma, flags)``, so
        that a benchmark can time the bare call with exactly these parameters.
        """
        return (
            self.pyr_scale,
            self.levels,
            self.winsize,
            self.iterations,
            self.poly_n,
            self.poly_sigma,
            self.flags,
        )


@dataclass(frozen=True)
class DISParams:
    """Parameters of OpenCV's DIS flow (``cv2.DISOpticalFlow``).

    Defaults are the values of OpenCV's ``PRESET_FAST`` (which the instance is
    created from), so that each can be changed on its own.

    Attributes
    ----------
    finest_scale : int
        Finest pyramid level computed (0 = full resolution); 2 = a quarter of it,
        the flow then upsampled (that is what makes DIS fast).
    coarsest_scale : int
        Coarsest pyramid level; -1 lets OpenCV choose from the image size.
    patch_size : int
        Side of the matched patches, pixels.
    patch_stride : int
        Stride between patches, pixels.
    gradient_descent_iterations : int
        Inverse-search iterations per patch.
    variational_refinement_iterations : int
        Variational refinement iterations per level (0 disables it).
    variational_refinement_alpha, variational_refinement_delta,
    variational_refinement_gamma, variational_refinement_epsilon : float
        Smoothness, colour-constancy and gradient-constancy weights and the
        robust-penalty epsilon of the refinement.
    use_mean_normalization : bool
        Normalise patch means (robust to illumination change).
    use_spatial_propagation : bool
        Propagate good patch matches to their neighbours.
    """

    finest_scale: int = param(2, integer=True, ge=0)
    coarsest_scale: int = param(-1, integer=True, ge=-1)
    patch_size: int = param(8, integer=True, ge=2)
    patch_stride: int = param(4, integer=True, ge=1)
    gradient_descent_iterations: int = param(16, integer=True, ge=1)
    variational_refinement_iterations: int = param(5, integer=True, ge=0)
    variational_refinement_alpha: float = param(20.0, ge=0)
    variational_refinement_delta: float = param(5.0, ge=0)
    variational_refinement_gamma: float = param(10.0, ge=0)
    variational_refinement_epsilon: float = param(0.01, ge=0)
    use_mean_normalization: bool = True
    use_spatial_propagation: bool = True

    def __post_init__(self) -> None:
        validate(
            self,
            [("patch_stride", lambda: self.patch_stride <= self.patch_size, "<= patch_size")],
        )


@dataclass(frozen=True)
class SparseToDenseParams:
    """Parameters of ``cv2.optflow.calcOpticalFlowSparseToDense`` (opencv-contrib).

    Pyramidal Lucas-Kanade on a regular grid of points, interpolated to a dense
    field by edge-aware interpolation (EPIC, Revaud et al. 2015), optionally
    smoothed by the fast global smoother. Defaults are OpenCV's, except
    ``grid_step`` (16 instead of 8: a quarter of the sparse points, see the
    README's contrib measurements) and ``k`` (64 instead of 128).

    Attributes
    ----------
    grid_step : int
        Spacing of the sparse Lucas-Kanade points, pixels of the flow's image.
    k : int
        Sparse matches each dense pixel's interpolation uses.
    sigma : float
        Weighting of the matches by their distance (EPIC's sigma).
    use_post_proc : bool
        Smooth the interpolated field with the fast global smoother.
    fgs_lambda, fgs_sigma : float
        The smoother's regularisation and colour sigma.
    """

    grid_step: int = param(16, integer=True, ge=1)
    k: int = param(64, integer=True, ge=1)
    sigma: float = param(0.05, gt=0)
    use_post_proc: bool = True
    fgs_lambda: float = param(500.0, gt=0)
    fgs_sigma: float = param(1.5, gt=0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class FlowParams:
    """Which dense flow, at which resolution.

    Attributes
    ----------
    method : {"farneback", "dis", "sparse_to_dense"}
        ``"farneback"`` (the paper's) or OpenCV's DIS (cheaper; unreliable on
        low-texture regions, see the README).
    scale : float
        The CMO frames are resized by this factor (``INTER_AREA``) before the flow;
        vectors are mapped back to full-resolution pixels. 1.0 (the paper's).
    farneback : FarnebackParams
        Used when ``method == "farneback"``.
    dis : DISParams
        Used when ``method == "dis"``.
    sparse_to_dense : SparseToDenseParams
        Used when ``method == "sparse_to_dense"`` (opencv-contrib's
        ``cv2.optflow``; an option, not a default: see the README).
    """

    method: FlowMethod = param("farneback", choices=get_args(FlowMethod))
    scale: float = param(1.0, ge=0.05, le=1)
    farneback: FarnebackParams = field(default_factory=FarnebackParams)
    dis: DISParams = field(default_factory=DISParams)
    sparse_to_dense: SparseToDenseParams = field(default_factory=SparseToDenseParams)

    def __post_init__(self) -> None:
        validate(self)


class DenseFlow:
    """A dense flow estimator (state: the DIS instance and the previous flow).

    Parameters
    ----------
    params : FlowParams
        Method, scale and the method's parameters.
    """

    def __init__(self, params: FlowParams) -> None:
        self.params = params
        self._previous: np.ndarray | None = None
        self._dis = _make_dis(params.dis) if params.method == "dis" else None

    def prepare(self, cmo: np.ndarray) -> np.ndarray:
        """The image the flow is computed on: ``cmo`` resized by ``scale``."""
        scale = self.params.scale
        if scale == 1.0:
            return cmo
        height, width = cmo.shape
        size = (max(8, round(width * scale)), max(8, round(height * scale)))
        return cv2.resize(cmo, size, interpolation=cv2.INTER_AREA)

    def __call__(self, previous: np.ndarray, current: np.ndarray) -> np.ndarray:
        """Flow from ``previous`` to ``current`` (two `prepare`\\ d images).

        Returns
        -------
        (h, w, 2) ndarray of float32
            Displacements in pixels of the prepared (possibly downscaled) images.
        """
        if self._dis is not None:
            return self._dis.calc(previous, current, None)
        if self.params.method == "sparse_to_dense":
            s = self.params.sparse_to_dense
            return cv2.optflow.calcOpticalFlowSparseToDense(
                previous,
                current,
                None,
                grid_step=s.grid_step,
                k=s.k,
                sigma=s.sigma,
                use_post_proc=s.use_post_proc,
                fgs_lambda=s.fgs_lambda,
                fgs_sigma=s.fgs_sigma,
            )
        fb = self.params.farneback
        initial = self._previous
        if fb.use_initial_flow and initial is not None and initial.shape[:2] == previous.shape:
            flow = cv2.calcOpticalFlowFarneback(previous, current, initial.copy(), *fb.args())
        else:
            args = (*fb.args()[:-1], fb.flags & ~cv2.OPTFLOW_USE_INITIAL_FLOW)
            flow = cv2.calcOpticalFlowFarneback(previous, current, None, *args)
        if fb.use_initial_flow:
            self._previous = flow
        return flow


def _make_dis(p: DISParams) -> cv2.DISOpticalFlow:
    dis = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_FAST)
    dis.setFinestScale(p.finest_scale)
    dis.setCoarsestScale(p.coarsest_scale)
    dis.setPatchSize(p.patch_size)
    dis.setPatchStride(p.patch_stride)
    dis.setGradientDescentIterations(p.gradient_descent_iterations)
    dis.setVariationalRefinementIterations(p.variational_refinement_iterations)
    dis.setVariationalRefinementAlpha(p.variational_refinement_alpha)
    dis.setVariationalRefinementDelta(p.variational_refinement_delta)
    dis.setVariationalRefinementGamma(p.variational_refinement_gamma)
    dis.setVariationalRefinementEpsilon(p.variational_refinement_epsilon)
    dis.setUseMeanNormalization(p.use_mean_normalization)
    dis.setUseSpatialPropagation(p.use_spatial_propagation)
    return dis
