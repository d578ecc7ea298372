"""`fusion`: track-before-detect far out, registered differencing close in,
fused per track by a Kalman filter over position, size and growth rate.

Per frame:

1. the TBD source: the `cmo-hmm` detector of `detectors.tbd` run as a component
   (CMO pre-filter, HMM filter bank, test statistic, silhouette box); a report is
   a measurement with evidence ``1 + (statistic - threshold) / |threshold|``;
2. the differencing source: blobs of the registered frame difference
   (`evidence.DifferenceEvidence`), evidence = mean difference over its threshold;
3. a TBD report inside a blob's box (grown by ``merge_px``) is one measurement
   seen by both sources;
4. each measurement's centre and size are read from the gray frame by the TBD
   package's silhouette (`detectors.silhouette.silhouette_at` with a one
   pixel minimum), the same way for either source, so a track that passes from
   one source to the other sees no jump in size (which would read as looming);
   measurements whose silhouettes overlap by half (IoU) are one object (the
   leading and trailing rims of a moving or growing target are two blobs);
5. the tracks (`tracks.FusionTracker`): association, a Kalman filter
   (`kalman`), confirmation by either source, the score rising with the growth
   rate; the ``max_detections`` best confirmed tracks updated in the frame are
   reported, their track id naming the confirming source (`sources`).

``README.md`` beside this file has the method and the measured results.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.explain import Explanation
from detectors.fusion.evidence import Blob, DifferenceEvidence, DifferenceParams
from detectors.fusion.kalman import KalmanParams
from detectors.fusion.sources import DIFF, TBD
from detectors.fusion.tracks import FusionTracker, Measurement, Report, TrackParams
from detectors.horizon import HorizonParams, estimate_horizon, signed_distance
from detectors.ofownship.egomotion import rotation_homography
from detectors.registration import Registration
from detectors.registry import register
from detectors.silhouette import silhouette_at
from detectors.tbd import CmoHmmDetector, CmoHmmParams
from detectors.tbd.extraction import silhouette_rule
from plumbing.params import param, validate

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class HorizonPriorParams:
    """The score prior for tracks near the horizon (the horizon stage used "to
    prioritise", not only to suppress): an intruder on a collision course at the ownship's altitude
    sits on the horizon, so a track there gains
    ``horizon_gain * max(0, 1 - |d| / horizon_band_px)``, ``d`` its centre's
    distance from the horizon line of the shared stage (`detectors.horizon`).

    Attributes
    ----------
    horizon_gain : float
        Score added on the line, >= 0 (0: off, the default until the full DAA
        grid has measured it; ``README.md`` has the seed-1 ablation).
    horizon_band_px : float
        Half-width of the band, px, > 0 (20: a 65 ft altitude offset at 1 km is
        about 14 px at 640x480 and 50 degrees).
    horizon_source : str
        Where the line comes from (`detectors.horizon.HorizonParams.source`;
        "attitude-first": the ownship's attitude where the frame has it, the
        image estimate otherwise).
    """

    horizon_gain: float = param(0.0, ge=0, finite=True)
    horizon_band_px: float = param(20.0, gt=0, finite=True)
    horizon_source: str = param(
        "attitude-first", choices=("auto", "image", "attitude", "none", "attitude-first")
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class FusionParams:
    """Parameters of `FusionDetector`.

    Attributes
    ----------
    tbd : CmoHmmParams
        The TBD source: every parameter of `cmo-hmm` (its defaults, tuned on the
        simulator's seed 1; ``README.md`` of `detectors.tbd`).
    difference : DifferenceParams
        The differencing source (`evidence.DifferenceParams`).
    kalman : KalmanParams
        The track filter's noise model (`kalman.KalmanParams`).
    tracking : TrackParams
        Association, confirmation and score (`tracks.TrackParams`).
    horizon : HorizonPriorParams
        The score prior near the horizon (off by default).
    use_tbd, use_difference : bool
        Switch a source off (both on by default; the ablations of ``README.md``).
        At least one must be on.
    register_tracks : bool
        Carry the tracks through the background's homography from the previous
        frame before predicting them (`kalman.warp`; True). The homography is
        the differencing source's registration (with the difference off, the
        same registration run alone). False is the detector before this stage,
        whose F fell from 0.850 to 0.545 at 4 px of camera jitter (seed 1 of
        the quick jitter study; 0.700 against 0.498 on seed 0) because jitter
        moved the target past the association gate and broke its tracks
        (``README.md``, "Under camera jitter").
    track_inlier_fraction : float
        The tracks trust the features' homography only where at least this
        fraction of the tracked corners are its RANSAC inliers, in [0, 1] (0.5):
        on a textured background nearly all are (170-250 of 170-250 on the
        simulator's terrain and clouds), on a featureless sky with sensor noise
        a homography fitted to noise corners holds some 30 % of them (15 of 50)
        and moves the image by up to 5 px that are not there. The difference
        keeps its registration as before.
    gyro_fallback : bool
        Where the features give no homography (a featureless sea or sky, where
        Shi-Tomasi finds one corner or none at 320x240), take the rotation of
        the frame interval from the ownship's gyro rate (`Ownship.angular_rate`)
        for the difference and the tracks (True; frames without it, real
        footage, keep the identity). The camera is taken on the body axes (the
        simulator's mount).
    merge_px : float
        A TBD report within this many pixels of a blob's box is the same object
        (4).
    max_detections : int
        At most this many confirmed tracks reported per frame, the best scores
        first (1: as `cmo-hmm`; the paper evaluates one intruder).
    """

    tbd: CmoHmmParams = field(default_factory=CmoHmmParams)
    difference: DifferenceParams = field(default_factory=DifferenceParams)
    kalman: KalmanParams = field(default_factory=KalmanParams)
    tracking: TrackParams = field(default_factory=TrackParams)
    horizon: HorizonPriorParams = field(default_factory=HorizonPriorParams)
    use_tbd: bool = param(True, choices=(True, False))
    use_difference: bool = param(True, choices=(True, False))
    register_tracks: bool = param(True, choices=(True, False))
    track_inlier_fraction: float = param(0.5, ge=0, le=1)
    gyro_fallback: bool = param(True, choices=(True, False))
    merge_px: float = param(4.0, ge=0, finite=True)
    max_detections: int = param(1, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "use_difference",
                    self.use_tbd or self.use_difference,
                    "true when use_tbd is false",
                ),
            ],
        )


@register("fusion")
class FusionDetector:
    """TBD + registered differencing, fused per track (the module docstring).

    Parameters
    ----------
    params : FusionParams, optional
        Defaults to ``FusionParams()``.
    seed : int
        Unused (the detector is deterministic); kept for the plugin contract.

    Attributes
    ----------
    reports : list of tracks.Report
        The last frame's reported tracks, with their confirming source, growth
        rate and time to contact (set by `process`).
    """

    Params = FusionParams

    def __init__(self, params: FusionParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else FusionParams()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        """Start a sequence: fresh sources and no tracks."""
        p = self.params
        self.shape = (camera.height, camera.width)
        self.camera = camera
        self.tbd = CmoHmmDetector(p.tbd, seed=self.seed)
        self.tbd.reset(camera)
        self.difference = DifferenceEvidence(p.difference)
        self.tracker = FusionTracker(p.tracking, p.kalman, 1.0 / camera.fps)
        self.reports: list[Report] = []

    def process(self, frame: Frame) -> list[Detection]:
        """Detections of the best confirmed tracks updated in ``frame``."""
        return self._step(frame)[0]

    def explain(self, frame: Frame) -> Explanation:
        """`process` plus the difference image and each detection's source."""
        detections, n_tbd, n_blobs = self._step(frame)
        diff = self.difference.difference
        if diff is None or diff.shape != self.shape:
            diff = np.zeros(self.shape, np.uint8)
        info: dict[str, float | int | str] = {
            "tbd_reports": n_tbd,
            "blobs": n_blobs,
            "tracks": len(self.tracker.tracks),
            "tbd_statistic": self.tbd.statistic,
            "detections": "; ".join(
                f"{r.track}: confirmed by {r.source}, updated by {r.updated_by}, "
                f"looming {r.looming:.3g}/s, ttc {r.time_to_contact:.3g} s"
                for r in self.reports
            ),
        }
        return Explanation(tuple(detections), images={"difference": diff.copy()}, info=info)

    def _step(self, frame: Frame) -> tuple[list[Detection], int, int]:
        p = self.params
        if not hasattr(self, "tracker"):
            raise RuntimeError("FusionDetector: call reset(camera) before process()")
        if frame.image.shape[:2] != self.shape:
            raise ValueError(
                f"FusionDetector: frame {frame.index} is {frame.image.shape[1]}x"
                f"{frame.image.shape[0]}, but reset() was given a "
                f"{self.shape[1]}x{self.shape[0]} camera"
            )
        gray = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        reports = self.tbd.process(frame) if p.use_tbd else []
        tracked = [tr.box for tr in self.tracker.tracks]
        gyro = self.gyro_homography(frame) if p.gyro_fallback else None
        blobs: list[Blob] = []
        if p.use_difference:
            blobs = self.difference.step(gray, tracked, gyro)
        elif p.register_tracks:
            self.difference.advance(gray, tracked, gyro)
        measurements = self.measurements(gray, reports, blobs)
        homography = (
            self.track_homography(gyro, self.difference.registration) if p.register_tracks else None
        )
        found = self.tracker.step(frame.t, measurements, homography)
        prior = self._horizon_prior(gray, frame, found)
        order = sorted(
            range(len(found)), key=lambda i: (-(found[i].score + prior[i]), found[i].track)
        )
        chosen = order[: p.max_detections]
        self.reports = [found[i] for i in chosen]
        detections = [
            Detection(*found[i].box, score=found[i].score + prior[i], track=found[i].track)
            for i in chosen
        ]
        return detections, len(reports), len(blobs)

    def track_homography(
        self, gyro: np.ndarray | None, found: Registration | None
    ) -> np.ndarray | None:
        """The homography the tracks are carried through: the features' (``found``,
        this frame's registration) where at least `track_inlier_fraction` of the
        tracked corners are its RANSAC inliers, else ``gyro`` (None without it)."""
        if (
            found is not None
            and found.homography is not None
            and found.n_inliers >= self.params.track_inlier_fraction * found.n_tracked
        ):
            return found.homography
        return gyro

    def gyro_homography(self, frame: Frame) -> np.ndarray | None:
        """The rotation homography of the frame interval from the ownship's gyro
        rate (`detectors.ofownship.egomotion.rotation_homography`, camera on the
        body axes), None for a frame without it (real footage) or the first."""
        own = frame.ownship
        if frame.index == 0 or own is None or own.angular_rate is None:
            return None
        return rotation_homography(
            self.camera, np.asarray(own.angular_rate, float), 1.0 / self.camera.fps
        )

    def _horizon_prior(self, gray: np.ndarray, frame: Frame, found: list[Report]) -> list[float]:
        """Each report's score prior near the horizon (`HorizonPriorParams`)."""
        h = self.params.horizon
        if h.horizon_gain == 0.0 or not found:
            return [0.0] * len(found)
        line = estimate_horizon(
            gray, self.camera, frame.ownship, HorizonParams(source=h.horizon_source)
        )
        if line is None:
            return [0.0] * len(found)
        x = np.array([(r.box[0] + r.box[2]) / 2 for r in found])
        y = np.array([(r.box[1] + r.box[3]) / 2 for r in found])
        near = np.clip(1.0 - np.abs(signed_distance(line, x, y)) / h.horizon_band_px, 0.0, 1.0)
        return [float(v) for v in h.horizon_gain * near]

    def measurements(
        self, gray: np.ndarray, reports: list[Detection], blobs: list[Blob]
    ) -> list[Measurement]:
        """One measurement per object from the TBD ``reports`` and difference
        ``blobs`` of the gray frame ``gray`` (steps 3 and 4 of the module docstring)."""
        p = self.params
        threshold = p.tbd.decision.threshold
        scale = max(abs(threshold), 1.0)
        taken: set[int] = set()
        out: list[tuple[Box, Measurement]] = []
        for det in reports:
            evidence = 1.0 + (det.score - threshold) / scale
            cx, cy = det.center
            box: Box = (det.x0, det.y0, det.x1, det.y1)
            sources = TBD
            radius = p.tbd.box.silhouette_radius
            match = self._blob_at(cx, cy, blobs, taken)
            if match is not None:
                taken.add(match)
                blob = blobs[match]
                sources |= DIFF
                evidence = max(evidence, blob.evidence)
                box = _union(box, (blob.x0, blob.y0, blob.x1, blob.y1))
                radius = max(radius, _half_extent(blob))
            out.append(self._measure(gray, cx, cy, radius, box, sources, evidence))
        for i, blob in enumerate(blobs):
            if i in taken:
                continue
            cx, cy = blob.center
            radius = max(p.tbd.box.silhouette_radius, _half_extent(blob))
            box = (blob.x0, blob.y0, blob.x1, blob.y1)
            out.append(self._measure(gray, cx, cy, radius, box, DIFF, blob.evidence))
        return _merge_overlapping(out)

    def _blob_at(self, x: float, y: float, blobs: list[Blob], taken: set[int]) -> int | None:
        m = self.params.merge_px
        for i, b in enumerate(blobs):  # a few blobs, not pixels
            if i not in taken and b.x0 - m <= x <= b.x1 + m and b.y0 - m <= y <= b.y1 + m:
                return i
        return None

    def _measure(
        self,
        gray: np.ndarray,
        cx: float,
        cy: float,
        radius: int,
        box: Box,
        sources: int,
        evidence: float,
    ) -> tuple[Box, Measurement]:
        q = self.params.tbd.box
        height, width = self.shape
        row = min(max(int(cy), 0), height - 1)
        col = min(max(int(cx), 0), width - 1)
        rule = replace(silhouette_rule(q), margin_px=radius)
        x0, y0, x1, y1 = silhouette_at(gray, row, col, rule, 1.0)
        size = math.sqrt((x1 - x0) * (y1 - y0))
        shown = _grow_box(box, q.min_size, width, height)
        centre = ((x0 + x1) / 2, (y0 + y1) / 2)
        # The object's extent: its silhouette and the sources' boxes (a blob of
        # registration residue along the border has its silhouette inside).
        ex0, ey0 = min(x0, box[0]), min(y0, box[1])
        ex1, ey1 = max(x1, box[2]), max(y1, box[3])
        gap = max(min(ex0, ey0, width - ex1, height - ey1), 0.0)
        return (x0, y0, x1, y1), Measurement(*centre, size, shown, sources, evidence, gap)


def _merge_overlapping(found: list[tuple[Box, Measurement]]) -> list[Measurement]:
    """One measurement per object: a measurement whose silhouette overlaps an
    earlier one's by IoU >= 0.5 joins it (sources or-ed, the larger evidence, the
    union of the boxes; the earlier one's centre and size, TBD reports first)."""
    kept: list[tuple[Box, Measurement]] = []
    for box, m in found:  # a few measurements per frame
        for i, (other_box, other) in enumerate(kept):
            if _iou(box, other_box) >= 0.5:
                kept[i] = (
                    other_box,
                    replace(
                        other,
                        sources=other.sources | m.sources,
                        evidence=max(other.evidence, m.evidence),
                        box=_union(other.box, m.box),
                        border_gap=min(other.border_gap, m.border_gap),
                    ),
                )
                break
        else:
            kept.append((box, m))
    return [m for _, m in kept]


def _iou(a: Box, b: Box) -> float:
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _half_extent(blob: Blob) -> int:
    # The silhouette's window must reach past the object to see background.
    return math.ceil(max(blob.x1 - blob.x0, blob.y1 - blob.y0) / 2.0) + 4


def _union(a: Box, b: Box) -> Box:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


def _grow_box(box: Box, min_size: float, width: int, height: int) -> Box:
    x0, y0, x1, y1 = box
    x0, x1 = _grow(x0, x1, min_size, float(width))
    y0, y1 = _grow(y0, y1, min_size, float(height))
    return (x0, y0, x1, y1)


def _grow(lo: float, hi: float, size: float, limit: float) -> tuple[float, float]:
    """``[lo, hi]`` grown about its centre to at least ``size``, kept in ``[0, limit]``."""
    lo, hi = max(lo, 0.0), min(hi, limit)
    span = max(hi - lo, min(size, limit))
    centre = (lo + hi) / 2.0
    lo = min(max(centre - span / 2.0, 0.0), limit - span)
    return lo, lo + span
