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

import cv2
import numpy as np

from datasets.model import Camera, Frame, Ownship
from detectors.base import Detection
from detectors.registration import estimate_homography
from detectors.registry import register
from detectors.silhouette import silhouette_at
from detectors.stationary import StationaryFilter
from detectors.tbd.bank import HmmFilterBank, ViterbiFilterBank
from detectors.tbd.extraction import (
    KalmanTrackAssigner,
    TrackAssigner,
    blob_box,
    find_peaks,
    silhouette_rule,
)
from detectors.tbd.measurement import cmo_response, likelihood, log_likelihood
from detectors.tbd.params import CmoHmmParams, CmoViterbiParams, TbdParams
from detectors.tbd.transitions import filter_bank_patches, velocity_filters
from detectors.tbd.viterbi import Method
from plumbing.pixels import opencv_to_project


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
        b = p.bank
        patches = filter_bank_patches(b.n_filters, b.patch_radius, b.patch_floor, b.patch_spread)
        shifts = ((0, 0),) * len(patches)
        if b.fast_filters:
            fast = velocity_filters(b.fast_filters, b.fast_speed, b.fast_radius)
            patches += tuple(patch for _, patch in fast)
            shifts += tuple(shift for shift, _ in fast)
        self.bank = self._make_bank(patches, shifts)
        self.silhouette = silhouette_rule(p.box)
        a = p.association
        self.tracks: TrackAssigner | KalmanTrackAssigner
        if a.method == "kalman":
            self.tracks = KalmanTrackAssigner(
                a.kalman_gate, a.memory, a.measurement_sigma, a.acceleration_sigma,
                a.initial_speed_sigma,
            )  # fmt: skip
        else:
            self.tracks = TrackAssigner(a.gate, a.memory)
        self.previous_gray: np.ndarray | None = None
        #: Largest test statistic of the last frame (for threshold calibration).
        self.statistic = 0.0
        #: The last increment ``log(1 / N_k)`` of the filter with that statistic.
        self.increment = 0.0
        self.n_frames = 0
        self.n_registered = 0
        self.stage = StationaryFilter(p.stationary.test, camera) if p.stationary.enabled else None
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
        response = cmo_response(gray, p.cmo.element, p.cmo.length)
        if p.registration.enabled:
            if self.previous_gray is not None:
                found = estimate_homography(self.previous_gray, gray, p.registration.homography)
                if found.homography is not None:
                    self.bank.warp(found.homography)
                    self.n_registered += 1
            self.previous_gray = gray
        attached = np.zeros((0, 4))
        if self.stage is not None:
            response, attached = self._suppress_stationary(gray, response, frame.ownship)
        statistics = self.bank.step(self._measure(response))
        winner = int(np.argmax(statistics))
        self.statistic = float(statistics[winner])
        self.increment = float(self.bank.increment[winner])
        self.n_frames += 1
        if self.n_frames <= p.decision.warmup or not self.statistic > p.decision.threshold:
            return []
        peaks = find_peaks(
            self.bank.maps[winner],
            p.peaks.max_detections + len(attached),
            p.peaks.min_separation,
            self._min_peak_value(winner),
        )
        if len(attached):
            # The filter's state still holds an attached blob for a few frames.
            peaks = [rc for rc in peaks if not _inside(rc, attached)][: p.peaks.max_detections]
        self.last_peaks = list(peaks)
        boxes, scores = [], []
        for row, col in peaks:
            q = p.box
            if q.kind == "silhouette":
                box = silhouette_at(gray, row, col, self.silhouette, q.min_size)
            else:
                box = blob_box(
                    response,
                    row,
                    col,
                    min_size=q.min_size,
                    fraction=q.blob_fraction,
                    search_radius=q.blob_radius,
                )
            boxes.append(box)
            scores.append(self.statistic + self.bank.log_relative(winner, row, col))
        # The peaks are (row, col) array indices; the tracks live in project pixel
        # coordinates (x, y), pixel centres at half-integers.
        centres = opencv_to_project(np.array(peaks, float).reshape(-1, 2)[:, ::-1])
        ids = self.tracks.assign([(x, y) for x, y in centres.tolist()], frame.index)
        return [
            Detection(*box, score=score, track=track)
            for box, score, track in zip(boxes, scores, ids)
        ]

    def _suppress_stationary(
        self, gray: np.ndarray, response: np.ndarray, ownship: Ownship | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Zero the CMO response of blobs fixed to the background; their boxes (K, 4)."""
        p = self.params
        assert self.stage is not None
        self.stage.push(gray, ownship)
        if len(self.stage.history) <= p.stationary.test.baseline:
            return response, np.zeros((0, 4))
        peaks = find_peaks(response, p.stationary.candidates, p.peaks.min_separation, 0.0)
        peaks += [rc for rc in self.last_peaks if rc not in peaks]
        boxes = np.array(
            [
                blob_box(
                    response, r, c, min_size=p.box.min_size, fraction=p.box.blob_fraction,
                    search_radius=p.box.blob_radius,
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
    col, row = opencv_to_project(np.array([rc[1], rc[0]], float)).tolist()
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
        return HmmFilterBank(patches, p.bank.jump, p.decision.forgetting, self.shape, shifts)

    def _measure(self, response: np.ndarray) -> np.ndarray:
        m = self.params.measurement
        return likelihood(
            response, m.model, epsilon=m.epsilon, snr=m.snr, z_max=m.z_max, z_norm=m.z_norm
        )

    def _min_peak_value(self, winner: int) -> float:
        return self.params.peaks.min_relative * float(self.bank.maps[winner].max())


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
        method: Method = p.bank.method  # type: ignore[attr-defined]
        return ViterbiFilterBank(
            patches, p.bank.jump, p.decision.forgetting, self.shape, method, shifts
        )

    def _measure(self, response: np.ndarray) -> np.ndarray:
        m = self.params.measurement
        return log_likelihood(
            response, m.model, epsilon=m.epsilon, snr=m.snr, z_max=m.z_max, z_norm=m.z_norm
        )

    def _min_peak_value(self, winner: int) -> float:
        return math.log(self.params.peaks.min_relative)
