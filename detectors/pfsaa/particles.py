"""The particle filter: a sequential Monte Carlo PHD filter over image position and velocity.

Stage 2 of `pf-saa` (see ``README.md`` beside this file). The paper names its
ref. [54]'s operations: "the sampling of new particles around detected objects,
likelihood estimation for particle weighting based on proximity to objects, and
the selection of high-likelihood particles to represent objects posing a collision
risk", with resampling that keeps "the particle set" on "the most probable object
paths". One particle set has to represent an unknown, changing number of objects
(the intruder and the clutter of the frame difference), so the weights follow the
standard multi-object particle filter, the SMC probability hypothesis density
(PHD) filter (Vo, Singh & Doucet 2005), with births sampled around the detected
candidates (Ristic, Clark, Vo & Vo 2012, "Adaptive target birth intensity for PHD
and CPHD filters"):

- the weights are not normalised to 1: their sum is the expected number of
  objects, and each candidate's share of the update (`UpdateResult.existence`, in
  [0, 1)) is the probability that it is a real object rather than clutter. A
  normalised single-target filter would make all objects compete for one unit of
  weight, so the strongest would starve the others;
- resampling keeps that sum (and so, for a fixed count, the mean weight).

State of a particle: position ``(x, y)`` in pixels (project convention, origin at
the image corner) and velocity ``(vx, vy)`` in pixels per frame relative to the
registered background, plus the label of the object hypothesis it belongs to
(used by `detectors.pfsaa.tracks` for stable track ids).

Everything is vectorised over particles; randomness comes only from the
`numpy.random.Generator` passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from plumbing.params import param, search, validate


@dataclass(frozen=True)
class FilterParams:
    """Parameters of the particle filter.

    Attributes
    ----------
    n_particles : int
        Particles kept after resampling. 2000 gives a few hundred particles to each
        of the handful of objects a frame typically holds (an intruder and
        persistent clutter) and costs about a millisecond per step.
    birth_particles : int
        New particles sampled around each candidate not explained by an existing
        object. 100 fill the birth cloud (2-D position, 2-D velocity) densely enough
        that the next frame's candidate finds particles near it.
    birth_mass : float
        Expected number of new objects per unexplained candidate, shared by its
        birth particles. 0.1: most candidates of a frame difference are clutter.
    birth_position_sigma : float
        Spread (px) of birth positions about the candidate's centroid. 2 px, the
        centroid's error for blobs of a few pixels.
    birth_velocity_sigma : float
        Spread (px/frame) of birth velocities about zero. 4 px/frame covers the image
        motion of intruders relative to the registered background (a collision
        course keeps the bearing, so under a few px/frame; crossing traffic more).
    acceleration_sigma : float
        Random acceleration (px/frame^2) of the discrete white-noise-acceleration
        model: ``p += v + a / 2``, ``v += a``. 0.5: relative image motion of aircraft
        changes slowly.
    position_sigma : float
        Extra position noise (px/frame) per step: the registration's residual and
        the jitter of blob centroids. 1 px.
    survival_probability : float
        Probability that an object stays in view from one frame to the next. 0.98:
        intruders stay in view for seconds; out-of-image particles are dropped
        separately.
    detection_probability : float
        Probability that an object yields a candidate in a frame. 0.8: the frame
        difference misses objects that momentarily hold still against the
        background, or cross a patch of the same gray level.
    clutter_rate : float
        Expected number of false candidates per frame, spread uniformly over the
        image. 5: the frame difference of a textured, moving background leaves a
        few residue blobs per frame.
    likelihood_sigma : float
        Standard deviation (px) of the Gaussian likelihood of a candidate's centroid
        given a particle's position: "proximity to the detected objects". 4 px: a
        blob's centroid moves by up to half its per-frame displacement between the
        leading and trailing edges.
    ess_fraction : float
        Resample when the effective sample size falls below this fraction of the
        particle count (and whenever births have grown the set beyond
        `n_particles`). 0.5 is the customary value (Doucet & Johansen 2009).
    extraction_threshold : float
        A candidate whose existence probability reaches this value is taken as an
        object (Ristic, Clark & Vo 2010). 0.5: more likely an object than clutter.
    prune_mass : float
        Hypotheses (labels) whose total weight falls below this are removed. 1e-3:
        a thousandth of an object is no longer worth particles.
    """

    n_particles: int = param(2000, integer=True, ge=1)
    birth_particles: int = param(100, integer=True, ge=1)
    birth_mass: float = param(0.1, gt=0, le=1)
    birth_position_sigma: float = param(2.0, ge=0)
    birth_velocity_sigma: float = param(4.0, ge=0)
    acceleration_sigma: float = param(0.5, ge=0)
    position_sigma: float = param(1.0, ge=0)
    survival_probability: float = param(0.98, gt=0, le=1)
    detection_probability: float = param(0.8, gt=0, lt=1, search=search(0.5, 0.99))
    clutter_rate: float = param(5.0, gt=0, search=search(0.5, 50.0, log=True))
    likelihood_sigma: float = param(4.0, gt=0)
    ess_fraction: float = param(0.5, ge=0, le=1)
    extraction_threshold: float = param(0.5, gt=0, lt=1, search=search(0.2, 0.9))
    prune_mass: float = param(1e-3, ge=0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class ParticleSet:
    """``n`` weighted particles.

    Attributes
    ----------
    position : (n, 2) ndarray of float64
        ``(x, y)``, px.
    velocity : (n, 2) ndarray of float64
        ``(vx, vy)``, px per frame.
    weight : (n,) ndarray of float64
        Non-negative PHD weights; their sum is the expected number of objects.
    label : (n,) ndarray of int64
        Object hypothesis each particle belongs to.
    """

    position: np.ndarray
    velocity: np.ndarray
    weight: np.ndarray
    label: np.ndarray

    def __len__(self) -> int:
        return len(self.weight)

    @classmethod
    def empty(cls) -> ParticleSet:
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), np.zeros(0, np.int64))

    def take(self, index: np.ndarray) -> ParticleSet:
        """The particles at ``index`` (an integer or boolean array)."""
        return ParticleSet(
            self.position[index], self.velocity[index], self.weight[index], self.label[index]
        )

    @property
    def total_weight(self) -> float:
        return float(self.weight.sum())


def concatenate(first: ParticleSet, second: ParticleSet) -> ParticleSet:
    """Both particle sets in one, ``first`` first."""
    return ParticleSet(
        np.concatenate([first.position, second.position]),
        np.concatenate([first.velocity, second.velocity]),
        np.concatenate([first.weight, second.weight]),
        np.concatenate([first.label, second.label]),
    )


def apply_homography(homography: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``points`` (n, 2) mapped by the 3x3 ``homography``; non-finite where the
    mapping sends a point to infinity or behind the camera (``w <= 0``)."""
    mapped = points @ homography[:2, :2].T + homography[:2, 2]
    w = points @ homography[2, :2] + homography[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        out = mapped / w[:, None]
    out[w <= 1e-9] = np.nan
    return out


def predict(
    particles: ParticleSet,
    homography: np.ndarray | None,
    params: FilterParams,
    rng: np.random.Generator,
) -> ParticleSet:
    """Move the particles to the current frame.

    The camera's motion first: position ``p`` and the point ``p + v`` are mapped
    through the previous-to-current background ``homography`` (project pixel
    coordinates), so a particle keeps its place on the background and its velocity
    relative to it. Then the constant-velocity model with white-noise acceleration
    ``a ~ N(0, acceleration_sigma^2)`` and position jitter ``e ~ N(0,
    position_sigma^2)``: ``p' = p + v + a / 2 + e``, ``v' = v + a``. Weights are
    multiplied by the survival probability.

    Parameters
    ----------
    particles : ParticleSet
    homography : (3, 3) ndarray or None
        None when the registration failed (the identity is assumed).
    params : FilterParams
    rng : numpy.random.Generator

    Returns
    -------
    ParticleSet
        Particles whose mapped position is not finite are dropped.
    """
    n = len(particles)
    position, velocity = particles.position, particles.velocity
    if homography is not None and n:
        moved = apply_homography(homography, position)
        velocity = apply_homography(homography, position + velocity) - moved
        position = moved
    acceleration = rng.normal(0.0, params.acceleration_sigma, (n, 2))
    jitter = rng.normal(0.0, params.position_sigma, (n, 2))
    predicted = ParticleSet(
        position + velocity + 0.5 * acceleration + jitter,
        velocity + acceleration,
        particles.weight * params.survival_probability,
        particles.label,
    )
    finite = np.all(np.isfinite(predicted.position), axis=1) & np.all(
        np.isfinite(predicted.velocity), axis=1
    )
    return predicted if finite.all() else predicted.take(finite)


def inside(particles: ParticleSet, width: int, height: int) -> ParticleSet:
    """The particles within the image ``[0, width) x [0, height)``: an object that
    leaves the field of view can give no more candidates."""
    x, y = particles.position[:, 0], particles.position[:, 1]
    keep = (x >= 0) & (x < width) & (y >= 0) & (y < height)
    return particles if keep.all() else particles.take(keep)


@dataclass(frozen=True)
class UpdateResult:
    """Result of `update`.

    Attributes
    ----------
    particles : ParticleSet
        The particles with their updated weights.
    contributions : (n, M) ndarray
        ``pD g(z_m | x_i) w_i / (kappa + C_m)``: the weight particle ``i`` takes from
        candidate ``m``.
    existence : (M,) ndarray
        ``C_m / (kappa + C_m)``, the column sums of ``contributions``: the
        probability that candidate ``m`` is a real object.
    """

    particles: ParticleSet
    contributions: np.ndarray
    existence: np.ndarray


def gaussian_likelihood(positions: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """``g[i, m] = N(centres[m]; positions[i], sigma^2 I)`` (2-D), per px^2.

    Parameters
    ----------
    positions : (n, 2) ndarray
    centres : (M, 2) ndarray
    sigma : float

    Returns
    -------
    (n, M) ndarray
    """
    # Per axis rather than summing over a length-2 last axis, which numpy reduces slowly.
    dx = positions[:, 0, None] - centres[None, :, 0]
    dy = positions[:, 1, None] - centres[None, :, 1]
    exponent = dx * dx
    exponent += dy * dy
    exponent *= -0.5 / sigma**2
    return np.exp(exponent, out=exponent) / (2.0 * math.pi * sigma**2)


def update(
    particles: ParticleSet,
    centres: np.ndarray,
    params: FilterParams,
    image_area: float,
) -> UpdateResult:
    """The PHD measurement update with the candidates' centroids.

    Implements (Vo, Singh & Doucet 2005, eq. 22)::

        w_i' = w_i [ (1 - pD) + sum_m pD g(z_m | x_i) / (kappa + C_m) ],
        C_m  = sum_j pD g(z_m | x_j) w_j,

    with ``g`` the Gaussian likelihood of the candidate given the particle ("weights
    from a likelihood based on proximity to objects") and ``kappa =
    clutter_rate / image_area`` the uniform clutter intensity.

    Parameters
    ----------
    particles : ParticleSet
    centres : (M, 2) ndarray
        Candidate centroids, px.
    params : FilterParams
    image_area : float
        Image area in px^2 (for the clutter intensity).

    Returns
    -------
    UpdateResult
    """
    p_d = params.detection_probability
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    n, m = len(particles), len(centres)
    if m == 0 or n == 0:
        weights = particles.weight * (1.0 - p_d) if m == 0 else particles.weight
        return UpdateResult(replace(particles, weight=weights), np.zeros((n, m)), np.zeros(m))
    kappa = params.clutter_rate / image_area
    weighted = gaussian_likelihood(particles.position, centres, params.likelihood_sigma)
    weighted *= p_d * particles.weight[:, None]
    contributions = weighted / (kappa + weighted.sum(axis=0))[None, :]
    weights = (1.0 - p_d) * particles.weight + contributions.sum(axis=1)
    return UpdateResult(
        replace(particles, weight=weights), contributions, contributions.sum(axis=0)
    )


def birth(
    centres: np.ndarray,
    masses: np.ndarray,
    params: FilterParams,
    rng: np.random.Generator,
    first_label: int,
) -> ParticleSet:
    """New particles "sampled around detected objects".

    ``params.birth_particles`` particles per candidate, positions
    ``N(centre, birth_position_sigma^2 I)``, velocities ``N(0,
    birth_velocity_sigma^2 I)``, sharing the candidate's birth mass equally; the
    particles of candidate ``m`` get the new label ``first_label + m``.

    Parameters
    ----------
    centres : (M, 2) ndarray
        Candidate centroids, px.
    masses : (M,) ndarray
        Birth mass (expected number of new objects) of each candidate.
    params : FilterParams
    rng : numpy.random.Generator
    first_label : int

    Returns
    -------
    ParticleSet
        ``M * birth_particles`` particles.
    """
    centres = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    masses = np.asarray(masses, dtype=np.float64).reshape(-1)
    if len(masses) != len(centres):
        raise ValueError(f"birth: {len(centres)} centres but {len(masses)} masses")
    if np.any(masses < 0) or not np.all(np.isfinite(masses)):
        raise ValueError(f"birth: masses must be finite and >= 0, got {masses}")
    k = params.birth_particles
    n = len(centres) * k
    position = np.repeat(centres, k, axis=0) + rng.normal(0.0, params.birth_position_sigma, (n, 2))
    velocity = rng.normal(0.0, params.birth_velocity_sigma, (n, 2))
    weight = np.repeat(masses / k, k)
    label = first_label + np.repeat(np.arange(len(centres), dtype=np.int64), k)
    return ParticleSet(position, velocity, weight, label)


def effective_sample_size(weights: np.ndarray) -> float:
    """``(sum w)^2 / sum w^2``: the number of equally weighted particles that would
    carry as much information (Kong, Liu & Wong 1994). For unnormalised weights, so
    it holds for PHD weights too; 0 for an empty or all-zero set.

    (filterpy 2.0 has no helper for this; its book defines the same formula for
    normalised weights.)
    """
    weights = np.asarray(weights, dtype=np.float64)
    squares = float(np.dot(weights, weights))
    return 0.0 if squares == 0 else float(weights.sum()) ** 2 / squares


def systematic_resample(weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``n`` particles drawn by systematic resampling (Kitagawa 1996).

    One uniform offset ``u ~ U[0, 1)`` places the ``n`` pointers ``(u + k) / n``,
    ``k = 0..n-1``, on the cumulative normalised weights; particle ``i`` is copied
    once per pointer in its interval. Each particle is copied ``floor(n w_i)`` or
    ``ceil(n w_i)`` times (``w`` normalised), ``n w_i`` on average.

    Hand-written because filterpy's ``systematic_resample`` draws its offset from
    numpy's global random state (``numpy.random.random``), which airprox forbids:
    results must be reproducible from the detector's own seeded Generator. It also
    steps through the pointers in a Python loop; `numpy.searchsorted` does it in C.

    Parameters
    ----------
    weights : (N,) array_like
        Non-negative weights, not all zero (need not sum to 1).
    n : int
        Number of indices to draw.
    rng : numpy.random.Generator

    Returns
    -------
    (n,) ndarray of intp
        Non-decreasing indices into ``weights``.

    Raises
    ------
    ValueError
        For negative, non-finite or all-zero weights, or ``n < 0``.
    """
    weights = np.asarray(weights, dtype=np.float64).reshape(-1)
    if n < 0:
        raise ValueError(f"systematic_resample: n must be >= 0, got {n}")
    if not np.all(np.isfinite(weights)) or np.any(weights < 0):
        raise ValueError("systematic_resample: weights must be finite and >= 0")
    total = weights.sum()
    if total <= 0:
        raise ValueError("systematic_resample: the weights sum to 0; nothing to resample")
    cumulative = np.cumsum(weights) / total
    cumulative[-1] = 1.0  # so that rounding cannot leave the last pointer unmatched
    pointers = (rng.random() + np.arange(n)) / n
    # Pointer u picks the first i with cumulative[i] > u: zero-weight particles,
    # whose interval is empty, are never picked.
    return np.searchsorted(cumulative, pointers, side="right")


def resample(particles: ParticleSet, n: int, rng: np.random.Generator) -> ParticleSet:
    """``n`` particles by `systematic_resample`, each of weight ``total / n``.

    The total weight (the expected number of objects) is kept, so for ``n ==
    len(particles)`` the mean weight is too.
    """
    if len(particles) == 0 or n == 0:
        return ParticleSet.empty()
    total = particles.total_weight
    chosen = particles.take(systematic_resample(particles.weight, n, rng))
    return replace(chosen, weight=np.full(n, total / n))


@dataclass(frozen=True)
class LabelSummary:
    """Per object hypothesis (label), sorted by label.

    Attributes
    ----------
    labels : (L,) ndarray of int64
    mass : (L,) ndarray
        Total weight of the label's particles.
    position, velocity : (L, 2) ndarray
        Weighted means of the label's particles (unweighted where the mass is 0).
    """

    labels: np.ndarray
    mass: np.ndarray
    position: np.ndarray
    velocity: np.ndarray

    def index(self) -> dict[int, int]:
        """Label to row."""
        return dict(zip(self.labels.tolist(), range(len(self.labels))))


def label_summary(particles: ParticleSet) -> LabelSummary:
    """Mass and weighted mean state of every label's particles."""
    labels, inverse = np.unique(particles.label, return_inverse=True)
    n_labels = len(labels)
    mass = np.bincount(inverse, weights=particles.weight, minlength=n_labels)
    count = np.bincount(inverse, minlength=n_labels)
    has_mass = mass > 0
    means = []
    for values in (particles.position, particles.velocity):
        mean = np.zeros((n_labels, 2))
        for axis in (0, 1):  # two bincounts per coordinate, over all particles at once
            weighted = np.bincount(
                inverse, weights=particles.weight * values[:, axis], minlength=n_labels
            )
            plain = np.bincount(inverse, weights=values[:, axis], minlength=n_labels)
            mean[:, axis] = np.where(
                has_mass, weighted / np.where(has_mass, mass, 1.0), plain / np.maximum(count, 1)
            )
        means.append(mean)
    return LabelSummary(labels, mass, means[0], means[1])


def prune(particles: ParticleSet, min_mass: float) -> ParticleSet:
    """Drop the particles of every label whose total weight is below ``min_mass``."""
    if len(particles) == 0:
        return particles
    labels, inverse = np.unique(particles.label, return_inverse=True)
    mass = np.bincount(inverse, weights=particles.weight, minlength=len(labels))
    keep = mass[inverse] >= min_mass
    return particles if keep.all() else particles.take(keep)


def resample_if_needed(
    particles: ParticleSet, params: FilterParams, rng: np.random.Generator
) -> ParticleSet:
    """Bring the set back to ``n_particles`` by systematic resampling when needed.

    Resamples when the count differs from ``params.n_particles`` (births have
    grown it, pruning or leaving the image has shrunk it) or the effective sample
    size has fallen below ``ess_fraction`` of it; otherwise returns the set
    unchanged. Keeping the count fixed spends the whole budget on the current
    hypotheses, in proportion to their weight.
    """
    n = len(particles)
    if n == 0 or particles.total_weight <= 0:
        return ParticleSet.empty()
    target = params.n_particles
    if n != target or effective_sample_size(particles.weight) < params.ess_fraction * n:
        return resample(particles, target, rng)
    return particles
