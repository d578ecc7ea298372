"""`pf-saa`: the particle-filter sense-and-avoid detector (the paper's ref. [54]).

Per frame (see ``README.md`` beside this file for the interpretation of the
paper's description, sentence by sentence):

1. `horizon`: the horizon of the frame, from the image (or the ownship attitude),
   and the mask below it;
2. `detectors.registration`: the previous-to-current background homography from
   corners below the previous frame's horizon (the whole frame as a fallback);
3. `candidates`: blobs of the registered frame difference; `parallax`: those
   that the local background motion explains are dropped;
4. `particles`: the SMC-PHD particle filter (predict through the homography and a
   constant-velocity model, update with the candidates' proximity likelihood);
5. `tracks`: extraction of objects, confirmation over ``k`` frames, stable ids;
6. `particles`: births around unexplained candidates, pruning, systematic
   resampling with the detector's own seeded Generator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from datasets.model import Camera, Frame
from detectors.base import Detection
from detectors.horizon import HorizonParams, below_horizon_mask, estimate_horizon
from detectors.morphology import close_minus_open_lines
from detectors.pfsaa.candidates import (
    CandidateParams,
    Candidates,
    extract_candidates,
    registered_difference,
    robust_threshold,
)
from detectors.pfsaa.extent import ExtentParams, grow_candidates
from detectors.pfsaa.parallax import ParallaxParams, ParallaxResult, explained_by_parallax
from detectors.pfsaa.particles import (
    FilterParams,
    ParticleSet,
    birth,
    concatenate,
    inside,
    predict,
    prune,
    resample_if_needed,
    update,
)
from detectors.pfsaa.tracks import TrackManager, TrackParams, consolidate_labels, dominant_labels
from detectors.registration import RegistrationParams, estimate_homography, warp_previous
from detectors.registry import register
from plumbing.params import validate
from plumbing.pixels import homography_from_opencv


@dataclass(frozen=True)
class PfSaaParams:
    """Parameters of `PfSaaDetector`, one table per stage.

    Attributes
    ----------
    horizon : HorizonParams
        Horizon estimate and below-horizon mask (`detectors.horizon`, the shared stage).
    registration : RegistrationParams
        Corners, Lucas-Kanade and RANSAC of the background registration
        (`detectors.registration`); its defaults are the shared ones.
    registration_fallback : bool
        When too few corners below the horizon give a homography, try again with
        corners from the whole frame. True: over a smooth sea the only texture may
        be the skyline or clouds, and a homography from them beats none (without
        one the frame gives no candidates).
    candidates : CandidateParams
        Frame difference and blob extraction (`detectors.pfsaa.candidates`).
    parallax : ParallaxParams
        Rejection of candidates explained by the local background motion
        (`detectors.pfsaa.parallax`).
    extent : ExtentParams
        Growing candidates into their silhouettes in the current frame
        (`detectors.pfsaa.extent`).
    filter : FilterParams
        The particle filter (`detectors.pfsaa.particles`).
    tracks : TrackParams
        Confirmation and expiry of tracks (`detectors.pfsaa.tracks`).
    """

    horizon: HorizonParams = field(default_factory=HorizonParams)
    registration: RegistrationParams = field(default_factory=RegistrationParams)
    registration_fallback: bool = True
    candidates: CandidateParams = field(default_factory=CandidateParams)
    parallax: ParallaxParams = field(default_factory=ParallaxParams)
    extent: ExtentParams = field(default_factory=ExtentParams)
    filter: FilterParams = field(default_factory=FilterParams)
    tracks: TrackParams = field(default_factory=TrackParams)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class FrameDiagnostics:
    """What the detector saw in the last frame (for tests, plots and debugging).

    Attributes
    ----------
    horizon_source : str
        ``"image"``, ``"attitude"`` or ``"none"`` (the previous frame's horizon,
        whose mask the registration used).
    homography : (3, 3) ndarray or None
        Previous-to-current background homography, project pixel coordinates.
    n_inliers : int
        RANSAC inliers of the registration.
    used_fallback : bool
        Whether the corners came from the whole frame.
    candidates : Candidates
        The candidates given to the particle filter.
    rejected : Candidates
        The candidates that the parallax test dropped.
    parallax : ParallaxResult or None
        The parallax test of the tested candidates (``rejected`` and the rest, in
        order of strength), None when it did not run.
    n_particles : int
        Particles after resampling.
    total_weight : float
        Sum of the PHD weights: the expected number of objects.
    """

    horizon_source: str
    homography: np.ndarray | None
    n_inliers: int
    used_fallback: bool
    candidates: Candidates
    rejected: Candidates
    parallax: ParallaxResult | None
    n_particles: int
    total_weight: float


@register("pf-saa")
class PfSaaDetector:
    """Particle-filter sense-and-avoid detector (the paper's ref. [54]).

    Parameters
    ----------
    params : PfSaaParams, optional
        Defaults to ``PfSaaParams()``.
    seed : int
        Seeds the detector's `numpy.random.Generator` (created in `reset`), the only
        source of randomness of the particle filter.
    """

    Params = PfSaaParams

    def __init__(self, params: PfSaaParams | None = None, *, seed: int = 0) -> None:
        self.params = params if params is not None else PfSaaParams()
        self.seed = seed

    def reset(self, camera: Camera) -> None:
        """Start a sequence seen by ``camera``: drop every state, reseed."""
        self._camera = camera
        self._rng = np.random.default_rng(self.seed)
        self._previous: np.ndarray | None = None  # pre-filtered gray for differencing
        self._previous_raw: np.ndarray | None = None  # gray for registration
        self._previous_mask: np.ndarray | None = None
        self._previous_horizon_source = "none"
        self._particles = ParticleSet.empty()
        self._tracks = TrackManager(self.params.tracks)
        self._next_label = 0
        self.diagnostics: FrameDiagnostics | None = None

    def process(self, frame: Frame) -> list[Detection]:
        """Detections in ``frame`` (confirmed tracks only; the first frame has none)."""
        if not hasattr(self, "_camera"):
            raise RuntimeError("PfSaaDetector.process() called before reset(camera)")
        camera = self._camera
        if frame.image.shape != camera.shape:
            raise ValueError(
                f"frame {frame.index}: image shape {frame.image.shape} does not match the "
                f"camera given to reset() ({camera.shape})"
            )
        p = self.params
        raw = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        if p.candidates.blur_sigma > 0:
            raw = cv2.GaussianBlur(raw, (0, 0), p.candidates.blur_sigma)
        filtered = raw
        if p.candidates.cmo_length:
            filtered = close_minus_open_lines(raw, p.candidates.cmo_length)
        horizon = estimate_horizon(raw, camera, frame.ownship, p.horizon)
        mask = below_horizon_mask(raw.shape, horizon, p.horizon.margin_px)

        previous, previous_raw, previous_mask = (
            self._previous,
            self._previous_raw,
            self._previous_mask,
        )
        horizon_source = self._previous_horizon_source
        self._previous, self._previous_raw, self._previous_mask = filtered, raw, mask
        self._previous_horizon_source = "none" if horizon is None else horizon.source
        if previous is None:
            return []

        homography_cv, n_inliers, used_fallback = self._register(previous_raw, raw, previous_mask)
        rejected, parallax = Candidates.empty(), None
        if homography_cv is None:
            candidates = Candidates.empty()
            homography = None
        else:
            candidates, rejected, parallax = self._candidates(previous, filtered, homography_cv)
            homography = homography_from_opencv(homography_cv)
        detections = self._filter_step(candidates, homography)
        self.diagnostics = FrameDiagnostics(
            horizon_source,
            homography,
            n_inliers,
            used_fallback,
            candidates,
            rejected,
            parallax,
            len(self._particles),
            self._particles.total_weight,
        )
        return detections

    def _candidates(
        self, previous: np.ndarray, current: np.ndarray, homography: np.ndarray
    ) -> tuple[Candidates, Candidates, ParallaxResult | None]:
        """Candidates of the registered difference, those explained by parallax
        removed: ``(kept, rejected, test result)``."""
        p = self.params
        # The CMO's replicated border reaches half its element into the image.
        inset = p.candidates.border_px + p.candidates.cmo_length // 2
        warped = warp_previous(previous, homography)
        diff = registered_difference(previous, current, homography, inset, warped)
        if not p.parallax.parallax_test:
            found = extract_candidates(diff, p.candidates)
            return grow_candidates(current, found, p.extent), Candidates.empty(), None
        limit = max(p.parallax.max_tested, p.candidates.max_candidates)
        tested = extract_candidates(diff, p.candidates, limit)
        threshold = robust_threshold(diff, p.candidates)
        result = explained_by_parallax(warped, current, tested, threshold, p.parallax)
        kept = tested.take(np.flatnonzero(~result.parallax)[: p.candidates.max_candidates])
        return grow_candidates(current, kept, p.extent), tested.take(result.parallax), result

    def _register(
        self, previous: np.ndarray, current: np.ndarray, mask: np.ndarray
    ) -> tuple[np.ndarray | None, int, bool]:
        """Background homography (OpenCV coordinates) from below-horizon corners,
        falling back to the whole frame."""
        p = self.params
        result = estimate_homography(previous, current, p.registration, mask)
        if result.homography is not None:
            return result.homography, result.n_inliers, False
        if p.registration_fallback and not mask.all():
            result = estimate_homography(previous, current, p.registration, None)
            return result.homography, result.n_inliers, True
        return None, result.n_inliers, False

    def _filter_step(
        self, candidates: Candidates, homography: np.ndarray | None
    ) -> list[Detection]:
        p = self.params.filter
        width, height = self._camera.size
        particles = predict(self._particles, homography, p, self._rng)
        particles = inside(particles, width, height)
        result = update(particles, candidates.centres, p, float(width * height))
        particles = result.particles
        extracted = np.flatnonzero(result.existence >= p.extraction_threshold)
        owners = dominant_labels(particles.label, result.contributions, extracted)
        particles = consolidate_labels(particles, result.contributions, extracted, owners)
        detections, expired = self._tracks.step(
            particles, candidates, extracted, owners, result.existence, (width, height)
        )
        if expired:
            particles = particles.take(~np.isin(particles.label, expired))
        unexplained = np.flatnonzero(result.existence < p.extraction_threshold)
        if len(unexplained):
            masses = p.birth_mass * (1.0 - result.existence[unexplained])
            newborn = birth(candidates.centres[unexplained], masses, p, self._rng, self._next_label)
            self._next_label += len(unexplained)
            particles = concatenate(particles, newborn)
        particles = prune(particles, p.prune_mass)
        self._particles = resample_if_needed(particles, p, self._rng)
        return detections
