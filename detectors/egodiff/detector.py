"""`egomotion-diff`: the registered-difference detector (`EgoDiffDetector`).

Per frame (see ``README.md`` beside this file): gray; the background homography
from the previous frame (`background`); the registered CMO difference,
thresholded and split into candidates (`candidates`); candidates the local
background motion explains dropped (`parallax`); the survivors associated with
constant-velocity Kalman tracks carried by the homography, and reported once a
track is confirmed (`tracks`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.egodiff.background import background_motion
from detectors.egodiff.candidates import (
    CandidateParams,
    Candidates,
    cmo_response,
    dilate_reference,
    find_candidates,
    local_contrast_keep,
)
from detectors.egodiff.parallax import ParallaxParams, explained_by_parallax
from detectors.egodiff.silhouette import SilhouetteParams, group_boxes, to_silhouettes
from detectors.egodiff.tracks import Tracker, TrackParams
from detectors.registration import RegistrationParams, warp_previous
from detectors.registry import register
from plumbing.params import param, validate


@dataclass(frozen=True)
class EgoDiffParams:
    """Parameters of `EgoDiffDetector`, one nested dataclass per stage.

    Attributes
    ----------
    registration : RegistrationParams
        Corners, KLT tracking and RANSAC of the background homography (the
        shared `detectors.registration`), in pixels of the frame scaled by
        `registration_scale`: 200 corners 4 px apart, a 15 px KLT window over 2
        pyramid levels, a 1 px RANSAC threshold (at half scale: 2 px of the
        full frame, within the candidate stage's dilation).
    registration_scale : float
        Scale of the frames for the registration, in (0, 1]. 0.5: corners and
        KLT cost a quarter, and the homography stays accurate to a fraction of
        a full-frame pixel on textured ground (a test).
    candidates : CandidateParams
        CMO, registered difference, robust threshold, connected components.
    parallax : ParallaxParams
        The residual-flow consistency test against near-terrain parallax.
    tracks : TrackParams
        Kalman association and the short confirmation.
    silhouette : SilhouetteParams
        Before the parallax test, candidates at most ``group_px`` apart are one
        group, read as one object's silhouette in the gray frame
        (`silhouette.to_silhouettes`).
    without_registration : {"identity", "skip"}
        What a frame without a homography (too few corners or inliers: clear
        sky over a calm sea) does. ``"identity"``: difference against the
        unwarped previous frame. Where there is no texture to register there is
        none to leave residue either, and an aircraft is the texture. ``"skip"``:
        no candidates, and the tracks coast.
    group_px : float
        Confirmed detections whose boxes are at most this far apart (px) are one
        object and are reported as the union of their boxes, with the best
        member's score and track id, >= 0 (0: no grouping). A large, close
        aircraft breaks into several CMO fragments (wings, tail, fuselage); one
        object is one detection.
    max_detections : int
        At most this many detections per frame, the highest scores first, >= 1.
    """

    registration: RegistrationParams = field(
        default_factory=lambda: RegistrationParams(
            max_corners=200, min_distance=4.0, lk_window=15, lk_levels=2, ransac_threshold=1.0
        )
    )
    registration_scale: float = param(0.5, gt=0, le=1)
    candidates: CandidateParams = field(default_factory=CandidateParams)
    parallax: ParallaxParams = field(default_factory=ParallaxParams)
    tracks: TrackParams = field(default_factory=TrackParams)
    silhouette: SilhouetteParams = field(default_factory=SilhouetteParams)
    without_registration: Literal["identity", "skip"] = param(
        "identity", choices=("identity", "skip")
    )
    group_px: float = param(8.0, ge=0)
    max_detections: int = param(5, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(self)


@register("egomotion-diff")
class EgoDiffDetector:
    """Ego-motion-compensated frame difference with CMO and track confirmation.

    After Li et al., "Fast and robust UAV to UAV detection and tracking from
    video", IROS 2016: background motion from KLT feature tracks and a RANSAC
    homography, the warped previous frame subtracted, candidates pruned by their
    motion against the background, and Kalman tracking for temporal consistency.

    Parameters
    ----------
    params : EgoDiffParams, optional
        Defaults to ``EgoDiffParams()``.
    seed : int
        Unused (every stage is deterministic); kept for the plugin contract.
    """

    Params = EgoDiffParams

    def __init__(self, params: EgoDiffParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else EgoDiffParams()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        self._gray: np.ndarray | None = None
        self._cmo: np.ndarray | None = None
        self._tracker = Tracker(self.params.tracks)

    def process(self, frame: Frame) -> list[Detection]:
        p = self.params
        image = frame.image
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        cmo = cmo_response(gray, p.candidates)
        previous, previous_cmo = self._gray, self._cmo
        self._gray, self._cmo = gray, cmo
        if previous is None or previous_cmo is None or previous.shape != gray.shape:
            self._tracker = Tracker(p.tracks)
            return []
        motion = background_motion(previous, gray, p.registration, p.registration_scale)
        if motion.homography is None:
            if p.without_registration == "skip":
                # No background model, no candidates: the tracks coast (and age).
                self._tracker.step(None, Candidates.empty())
                return []
            motion = replace(motion, homography=np.eye(3))
        candidates, warped = find_candidates(cmo, previous_cmo, motion.homography, p.candidates)
        candidates = to_silhouettes(gray, cmo, candidates, p.group_px, p.silhouette)
        if len(candidates) and p.candidates.local_contrast > 0:
            # After the silhouette step: the ring is measured around the whole object.
            positive = cmo.astype(np.float32) - dilate_reference(warped, p.candidates)
            keep = local_contrast_keep(candidates, positive, p.candidates)
            candidates = candidates.subset(keep)
        grays = None
        if len(candidates) and p.parallax.parallax_test and p.parallax.probes > 0:
            grays = (warp_previous(previous, motion.homography), gray)
        parallax = explained_by_parallax(
            candidates, motion, cmo, warped, p.candidates.tolerance_px, p.parallax, grays
        )
        candidates = candidates.subset(~parallax)
        hits = self._tracker.step(motion.homography, candidates)
        if not hits:
            return []
        ids = np.array([t for t, _ in hits])
        rows = np.array([j for _, j in hits])
        boxes, scores = candidates.boxes[rows], candidates.strength[rows]
        groups = group_boxes(boxes, p.group_px)
        height, width = gray.shape
        detections = []
        for g in np.unique(groups):
            members = np.flatnonzero(groups == g)
            best = members[np.lexsort((ids[members], -scores[members]))[0]]
            x0, y0 = boxes[members, :2].min(axis=0)
            x1, y1 = boxes[members, 2:].max(axis=0)
            detections.append(
                Detection(
                    max(x0, 0.0),
                    max(y0, 0.0),
                    min(x1, width),
                    min(y1, height),
                    float(scores[best]),
                    int(ids[best]),
                )
            )
        detections.sort(key=lambda d: (-d.score, d.track))
        return detections[: p.max_detections]
