"""`cmo-hmm` and `cmo-viterbi`: the track-before-detect baselines of Lai, Mejias
and Ford (2011), the reference paper's ref. [55].

Per frame: gray conversion; the CMO pre-filter and the measurement likelihood
(`measurement`); optionally the registration of the filters' state maps into
the current frame (`bank.HmmFilterBank.warp`); one step of a bank of HMM
(`hmm`) or Viterbi (`viterbi`) filters with direction-sector transition patches
plus fast-motion filters (a shift by a velocity, then a flat patch;
`transitions`); the test statistic with forgetting factor (`bank.forget`); and,
when the largest statistic exceeds the threshold, boxes (the object's
silhouette in the gray frame, or the CMO blob) at the winning filter's arg-max
and further local maxima with track ids (`extraction`). The defaults were tuned
on the simulator's grid of seed 1 (``README.md``: commands and figures). See
``detectors/tbd/README.md`` for the equations, their source and what was
inferred.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.registration import RegistrationParams, estimate_homography
from detectors.registry import register
from detectors.stationary import StationaryFilter, StationaryParams
from detectors.tbd.bank import HmmFilterBank, ViterbiFilterBank
from detectors.tbd.extraction import TrackAssigner, blob_box, find_peaks, silhouette_box
from detectors.tbd.measurement import cmo_response, likelihood, log_likelihood
from detectors.tbd.transitions import filter_bank_patches, velocity_filters
from detectors.tbd.viterbi import Method
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class TbdParams:
    """Parameters shared by `CmoHmmDetector` and `CmoViterbiDetector`.

    Attributes
    ----------
    cmo : {"lines", "square"}
        CMO structuring elements: ``"lines"`` (default, QUT): the minimum of the
        ``cmo_length x 1`` and ``1 x cmo_length`` CMOs, which suppresses long
        edges; ``"square"``: one ``cmo_length`` square.
    cmo_length : int
        CMO element length in pixels; 5 passes targets up to about 4 px wide
        (the paper's dim targets are a few pixels).
    measurement : {"gaussian", "ratio"}
        Likelihood model (`measurement`): ``"gaussian"`` (default) a Gaussian
        likelihood ratio of the standardised CMO response; ``"ratio"`` the CMO
        response itself (as the paper), weaker on dim targets.
    epsilon : float
        ``"ratio"``: added to the response, one gray level (1/255) by default so
        that a pixel with zero response does not rule the target out.
    snr : float
        ``"gaussian"``: assumed target response in noise standard deviations
        (2: the dim targets track-before-detect is for, which a single-frame
        threshold misses).
    z_max : float
        ``"gaussian"``: clip of the standardised response (20). The paper's
        dim targets are a few sigma, but the grid's aircraft reach tens of
        sigma: clipped at 6 they score no higher than the sun glint, ridges and
        cloud edges of intruder-free footage (seed 1: no detection at all at a
        threshold with no false alarm there, see ``README.md``), clipped at 20
        they stand out (with ``z_norm``).
    z_norm : float
        ``"gaussian"``: clip of the standardised response in the frame mean
        that normalises the likelihood (`measurement`), at most ``z_max`` to
        matter; ``snr (z_max - z_norm) <= 60`` keeps ``b`` finite in float32.
        6 (the former ``z_max``): the normaliser is that of the noise and
        clutter, not of the bright target's own pixels, which would otherwise
        divide its likelihood down as ``z_max`` grows. Equal to ``z_max`` it
        is the plain mean-1 normalisation.
    n_filters : int
        Filters in the bank, one direction sector each; 4 as in the paper.
    patch_radius : int
        Largest target motion per frame in pixels along x and y: 2 gives the
        paper's 5x5 patches (slow image motion, as on a collision course).
    patch_floor : float
        Weight of the out-of-sector moves relative to in-sector ones (0.05), so
        that a filter can follow a target that turns.
    patch_spread : float
        Gaussian taper of the patch by ring ``max(|dx|, |dy|)``, pixels (1.2:
        ring weights 1, 0.71, 0.25): favours the slow image motion of a target
        on a collision course while keeping 2 px/frame possible; 0 gives flat
        sectors.
    fast_filters : int
        Fast-motion filters added to the bank (`transitions.velocity_filters`),
        one per velocity direction, in [0, 16]; 0 for none (the paper's bank).
        The sector patches reach 2 px/frame; a crossing aircraft moves 3 to
        20 px/frame in the simulator's grid.
    fast_speed : float
        Image speed of the fast filters' velocities, px/frame, in (0, 50] (6:
        with ``fast_radius`` 3 a filter covers 3 to 9 px/frame along its
        direction, and 8 directions 45 degrees apart leave no gap at 6 px/frame,
        6 * 2 sin(22.5 deg) = 4.6 px < 2 * 3 + 1).
    fast_radius : int
        Half-size of the fast filters' flat patch, px, in [0, 10] (3: the
        uncertainty about the velocity; the flat patch costs the same at any
        size, `hmm.hmm_predict`).
    jump : float
        Probability per frame that the target jumps to any pixel (1e-3): lets a
        target appear anywhere and a filter let go of noise.
    forgetting : float
        Forgetting factor ``beta`` of the test statistic (0.9: a memory of about
        ten frames, the few frames track-before-detect integrates).
    threshold : float
        A target is declared when the largest statistic exceeds it. The default
        is calibrated on the simulator's intruder-free footage (see the
        subclasses and ``README.md``); on featureless noisy sky far lower
        thresholds give the same false alarm rate
        (`calibration.NOISE_THRESHOLDS`).
    warmup : int
        No target is declared on the first ``warmup`` frames after `reset`
        (15, 1.5 times the statistic's memory ``1 / (1 - beta)``): the statistic
        starts at 0 and settles to its (negative) noise level only after
        about that many frames; on the way it crosses values that set the
        threshold far higher than it needs to be later.
    max_detections : int
        Targets per frame: 1 (default) reports the arg-max only, as the paper;
        more adds further local maxima of the winning filter's map. A filter
        models one target, so a second target's probability is relative to the
        first and usually tiny: lower ``min_relative`` to see it.
    min_separation : float
        Least distance in pixels between two reported targets (10).
    min_relative : float
        Further maxima need at least this fraction of the peak's probability
        (1e-3).
    box : {"silhouette", "cmo"}
        What the box covers: ``"silhouette"`` (default) the object in the gray
        frame (`extraction.silhouette_box`): the CMO responds to a part of an
        aircraft wider than its element only (a wing tip, the fin), and a box
        on that part fails the matching against the aircraft's box; ``"cmo"``
        the CMO blob (`extraction.blob_box`), the few-pixel target's box.
    min_box : float
        Least box side in pixels (8): a state is one pixel, a target a few.
    blob_fraction : float
        ``"cmo"``: the box covers the CMO blob where the response is at least
        this fraction of its peak, in (0, 1] (0.5, the half-maximum extent).
    blob_radius : int
        ``"cmo"``: largest blob half-size in pixels considered, >= 1 (7: the
        CMO passes nothing wider than its element, 5 px, anyway).
    silhouette_fraction : float
        ``"silhouette"``: the box covers the pixels departing from the
        background by at least this fraction of the seed's departure, in
        (0, 1] (0.3, below ``blob_fraction``: the lit and shaded parts of one
        aircraft differ in contrast and must stay one silhouette;
        ``silhouette_sigmas`` keeps the noise out).
    silhouette_gap : int
        ``"silhouette"``: pieces up to ``2 silhouette_gap`` px apart are one
        object, in [0, 10] (2: wheels and fin joined to the fuselage by
        structure too thin or faint to show).
    silhouette_radius : int
        ``"silhouette"``: half-size in pixels of the window searched, >= 1 (24:
        boxes up to 49 px, the close and crossing aircraft of the 640 x 480
        grid; the window's outer frame must still be background).
    silhouette_sigmas : float
        ``"silhouette"``: the silhouette's pixels also depart from the background
        by at least this many noise standard deviations, >= 0 (3: a dim
        target's silhouette must not run into the noise around it).
    track_gate : float
        Largest jump in pixels of a target between reports for it to keep its
        track id (10).
    track_memory : int
        Frames a track id is remembered without a report (5).
    register : bool
        Register the filters' state maps into the current frame by the
        background homography (`detectors.registration`) before each prediction;
        off by default (the paper relies on a slowly moving sky background).
    registration : RegistrationParams
        Feature tracking and RANSAC parameters of the registration.
    stationary : bool
        Suppress candidates fixed to the textured background they sit on
        (`detectors.stationary`): each frame the ``stationary_candidates``
        largest CMO blobs and the last reported peaks are tested, the CMO
        response of the attached ones is zeroed before the bank's update (so the
        filters do not accumulate a bush or a sign for the whole clip), and a
        peak inside an attached blob is not reported. Off by default (see
        ``README.md`` for the measurement).
    stationary_candidates : int
        CMO blobs tested per frame by the stationary stage (8).
    stationary_params : StationaryParams
        Parameters of the stationary-feature test.
    """

    cmo: Literal["lines", "square"] = param("lines", choices=("lines", "square"))
    cmo_length: int = param(5, integer=True, ge=2, search=search(3, 9))
    measurement: Literal["gaussian", "ratio"] = param("gaussian", choices=("gaussian", "ratio"))
    epsilon: float = param(1.0 / 255.0, gt=0, finite=True)
    snr: float = param(2.0, gt=0, finite=True, search=search(1.0, 4.0))
    z_max: float = param(20.0, gt=0, finite=True)
    z_norm: float = param(6.0, gt=0, finite=True)
    n_filters: int = param(4, integer=True, ge=1, le=16)
    patch_radius: int = param(2, integer=True, ge=1, le=5)
    patch_floor: float = param(0.05, ge=0, le=1)
    patch_spread: float = param(1.2, ge=0, finite=True)
    fast_filters: int = param(8, integer=True, ge=0, le=16)
    fast_speed: float = param(6.0, gt=0, le=50)
    fast_radius: int = param(3, integer=True, ge=0, le=10)
    jump: float = param(1e-3, gt=0, lt=1, search=search(1e-5, 1e-1, log=True))
    forgetting: float = param(0.9, ge=0, lt=1, search=search(0.5, 0.99))
    threshold: float = param(18.0, finite=True, search=search(10.0, 40.0))
    warmup: int = param(15, integer=True, ge=0)
    max_detections: int = param(1, integer=True, ge=1)
    min_separation: float = param(10.0, ge=1, finite=True)
    min_relative: float = param(1e-3, gt=0, le=1)
    box: Literal["silhouette", "cmo"] = param("silhouette", choices=("silhouette", "cmo"))
    min_box: float = param(8.0, ge=1, finite=True)
    blob_fraction: float = param(0.5, gt=0, le=1)
    blob_radius: int = param(7, integer=True, ge=1)
    silhouette_fraction: float = param(0.3, gt=0, le=1)
    silhouette_gap: int = param(2, integer=True, ge=0, le=10)
    silhouette_radius: int = param(24, integer=True, ge=1)
    silhouette_sigmas: float = param(3.0, ge=0, finite=True)
    track_gate: float = param(10.0, ge=0, finite=True)
    track_memory: int = param(5, integer=True, ge=0)
    register: bool = False
    registration: RegistrationParams = field(default_factory=RegistrationParams)
    stationary: bool = False
    stationary_candidates: int = param(8, integer=True, ge=1, le=64)
    stationary_params: StationaryParams = field(default_factory=StationaryParams)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                # b reaches exp(snr (z_max - z_norm)) times the normaliser's scale: keep
                # it, and its products with the state probabilities, finite in float32.
                ("z_max", lambda: self.snr * (self.z_max - self.z_norm) <= 60,
                 "such that snr * (z_max - z_norm) <= 60"),
                ("register", isinstance(self.register, bool), "true or false"),
                ("registration", isinstance(self.registration, RegistrationParams),
                 "a RegistrationParams"),
                ("stationary", isinstance(self.stationary, bool), "true or false"),
                ("stationary_params", isinstance(self.stationary_params, StationaryParams),
                 "a StationaryParams"),
            ],
        )  # fmt: skip


@dataclass(frozen=True)
class CmoHmmParams(TbdParams):
    """Parameters of `CmoHmmDetector` (all of `TbdParams`).

    The default ``threshold`` (18) is tuned on the simulator's grid of seed 1:
    the pooled F-score has a plateau from 16 to 20 and 18 is its top for both
    detectors. It trades false alarms for range: on seed 1's intruder-free
    sequences (748 frames after the warm-up) the statistic exceeds it on 23 %
    of the frames (the noise-calibrated 0.15 of the paper's bank: on all of
    them). For a stated false alarm rate calibrate on target-free footage
    (`calibration.false_alarm_threshold`; ``python -m experiments bench
    tbd-calib-sim``): 30.5 (HMM) and 30.1 (Viterbi) give none on those frames,
    at a lower recall. See ``README.md``.
    """

    threshold: float = param(18.0, finite=True, search=search(10.0, 40.0))


@dataclass(frozen=True)
class CmoViterbiParams(TbdParams):
    """Parameters of `CmoViterbiDetector`: those of `TbdParams`, plus ``method``.

    Attributes
    ----------
    method : {"grouped", "shifts", "scipy"}
        Implementation of the max-product prediction (same result): grouped
        flat dilations (default, the fastest), shifted copies, or
        ``scipy.ndimage.grey_dilation``.

    The default ``threshold`` (18) is tuned like `CmoHmmParams`'s, on the same
    plateau; the same 23 % of seed 1's intruder-free frames exceed it.
    """

    threshold: float = param(18.0, finite=True, search=search(10.0, 40.0))
    method: Literal["grouped", "shifts", "scipy"] = param(
        "grouped", choices=("grouped", "shifts", "scipy")
    )


class _TbdDetector:
    """The pipeline shared by the two detectors; subclasses make the bank."""

    Params: type = TbdParams

    def __init__(self, params: TbdParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else self.Params()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        """Start a sequence: uniform state maps, zero statistics, no tracks."""
        p = self.params
        self.camera = camera
        self.shape = (camera.height, camera.width)
        patches = filter_bank_patches(p.n_filters, p.patch_radius, p.patch_floor, p.patch_spread)
        shifts = ((0, 0),) * len(patches)
        if p.fast_filters:
            fast = velocity_filters(p.fast_filters, p.fast_speed, p.fast_radius)
            patches += tuple(patch for _, patch in fast)
            shifts += tuple(shift for shift, _ in fast)
        self.bank = self._make_bank(patches, shifts)
        self.tracks = TrackAssigner(p.track_gate, p.track_memory)
        self.previous_gray: np.ndarray | None = None
        #: Largest test statistic of the last frame (for threshold calibration).
        self.statistic = 0.0
        #: The last increment ``log(1 / N_k)`` of the filter with that statistic.
        self.increment = 0.0
        self.n_frames = 0
        self.n_registered = 0
        self.stage = StationaryFilter(p.stationary_params) if p.stationary else None
        #: Peaks reported in the last frame, (row, col): tested again by the stage.
        self.last_peaks: list[tuple[int, int]] = []
        #: Candidates the stationary stage suppressed, summed over the sequence.
        self.n_suppressed = 0

    def _make_bank(
        self, patches: tuple[np.ndarray, ...], shifts: tuple[tuple[int, int], ...]
    ) -> HmmFilterBank | ViterbiFilterBank:
        raise NotImplementedError

    def _measure(self, response: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _min_peak_value(self, winner: int) -> float:
        raise NotImplementedError

    def process(self, frame: Frame) -> list[Detection]:
        """Filter ``frame`` and report the targets whose statistic exceeds the threshold."""
        p = self.params
        if not hasattr(self, "bank"):
            raise RuntimeError(f"{type(self).__name__}: call reset(camera) before process()")
        image = frame.image
        if image.shape[:2] != self.shape:
            raise ValueError(
                f"{type(self).__name__}: frame {frame.index} is {image.shape[1]}x"
                f"{image.shape[0]}, but reset() was given a {self.shape[1]}x{self.shape[0]} camera"
            )
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        response = cmo_response(gray, p.cmo, p.cmo_length)
        if p.register:
            if self.previous_gray is not None:
                found = estimate_homography(self.previous_gray, gray, p.registration)
                if found.homography is not None:
                    self.bank.warp(found.homography)
                    self.n_registered += 1
            self.previous_gray = gray
        attached = np.zeros((0, 4))
        if self.stage is not None:
            response, attached = self._suppress_stationary(gray, response)
        statistics = self.bank.step(self._measure(response))
        winner = int(np.argmax(statistics))
        self.statistic = float(statistics[winner])
        self.increment = float(self.bank.increment[winner])
        self.n_frames += 1
        if self.n_frames <= p.warmup or not self.statistic > p.threshold:
            return []
        peaks = find_peaks(
            self.bank.maps[winner],
            p.max_detections + len(attached),
            p.min_separation,
            self._min_peak_value(winner),
        )
        if len(attached):
            # The filter's state still holds an attached blob for a few frames.
            peaks = [rc for rc in peaks if not _inside(rc, attached)][: p.max_detections]
        self.last_peaks = list(peaks)
        boxes, scores = [], []
        for row, col in peaks:
            if p.box == "silhouette":
                box = silhouette_box(
                    gray,
                    row,
                    col,
                    min_size=p.min_box,
                    fraction=p.silhouette_fraction,
                    search_radius=p.silhouette_radius,
                    gap=p.silhouette_gap,
                    sigmas=p.silhouette_sigmas,
                )
            else:
                box = blob_box(
                    response,
                    row,
                    col,
                    min_size=p.min_box,
                    fraction=p.blob_fraction,
                    search_radius=p.blob_radius,
                )
            boxes.append(box)
            scores.append(self.statistic + self.bank.log_relative(winner, row, col))
        ids = self.tracks.assign([(c + 0.5, r + 0.5) for r, c in peaks], frame.index)
        return [
            Detection(*box, score=score, track=track)
            for box, score, track in zip(boxes, scores, ids)
        ]

    def _suppress_stationary(
        self, gray: np.ndarray, response: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Zero the CMO response of blobs fixed to the background; their boxes (K, 4)."""
        p = self.params
        assert self.stage is not None
        self.stage.push(gray)
        if len(self.stage.history) <= p.stationary_params.baseline:
            return response, np.zeros((0, 4))
        peaks = find_peaks(response, p.stationary_candidates, p.min_separation, 0.0)
        peaks += [rc for rc in self.last_peaks if rc not in peaks]
        boxes = np.array(
            [
                blob_box(
                    response, r, c, min_size=p.min_box, fraction=p.blob_fraction,
                    search_radius=p.blob_radius,
                )
                for r, c in peaks
            ]
        ).reshape(-1, 4)  # fmt: skip
        attached = boxes[self.stage.test(boxes).attached]
        if len(attached):
            response = response.copy()
            height, width = response.shape
            for x0, y0, x1, y1 in attached:
                # Two pixels more: the blob's CMO skirt.
                r0, c0 = max(int(y0) - 2, 0), max(int(x0) - 2, 0)
                response[
                    r0 : min(int(np.ceil(y1)) + 2, height), c0 : min(int(np.ceil(x1)) + 2, width)
                ] = 0
            self.n_suppressed += len(attached)
        return response, attached


def _inside(rc: tuple[int, int], boxes: np.ndarray) -> bool:
    """Whether pixel (row, col) lies in one of ``boxes`` (x0, y0, x1, y1)."""
    row, col = rc[0] + 0.5, rc[1] + 0.5
    return bool(
        (
            (boxes[:, 0] <= col)
            & (col <= boxes[:, 2])
            & (boxes[:, 1] <= row)
            & (row <= boxes[:, 3])
        ).any()
    )


@register("cmo-hmm")
class CmoHmmDetector(_TbdDetector):
    """CMO pre-filter + HMM filter bank track-before-detect (Lai et al. 2011).

    Parameters
    ----------
    params : CmoHmmParams, optional
        Defaults to ``CmoHmmParams()``.
    seed : int
        Unused (the detector is deterministic); kept for the plugin contract.

    Attributes
    ----------
    statistic : float
        The largest test statistic of the last frame (set by `process`).
    bank : HmmFilterBank
        The filters' state (set by `reset`).
    """

    Params = CmoHmmParams

    def _make_bank(
        self, patches: tuple[np.ndarray, ...], shifts: tuple[tuple[int, int], ...]
    ) -> HmmFilterBank:
        p = self.params
        return HmmFilterBank(patches, p.jump, p.forgetting, self.shape, shifts)

    def _measure(self, response: np.ndarray) -> np.ndarray:
        p = self.params
        return likelihood(
            response, p.measurement, epsilon=p.epsilon, snr=p.snr, z_max=p.z_max, z_norm=p.z_norm
        )

    def _min_peak_value(self, winner: int) -> float:
        return self.params.min_relative * float(self.bank.maps[winner].max())


@register("cmo-viterbi")
class CmoViterbiDetector(_TbdDetector):
    """CMO pre-filter + Viterbi (max-product) filter bank track-before-detect.

    Parameters
    ----------
    params : CmoViterbiParams, optional
        Defaults to ``CmoViterbiParams()``.
    seed : int
        Unused (the detector is deterministic); kept for the plugin contract.

    Attributes
    ----------
    statistic : float
        The largest test statistic of the last frame (set by `process`).
    bank : ViterbiFilterBank
        The filters' state (set by `reset`).
    """

    Params = CmoViterbiParams

    def _make_bank(
        self, patches: tuple[np.ndarray, ...], shifts: tuple[tuple[int, int], ...]
    ) -> ViterbiFilterBank:
        p = self.params
        method: Method = p.method  # type: ignore[attr-defined]
        return ViterbiFilterBank(patches, p.jump, p.forgetting, self.shape, method, shifts)

    def _measure(self, response: np.ndarray) -> np.ndarray:
        p = self.params
        return log_likelihood(
            response, p.measurement, epsilon=p.epsilon, snr=p.snr, z_max=p.z_max, z_norm=p.z_norm
        )

    def _min_peak_value(self, winner: int) -> float:
        return math.log(self.params.min_relative)
