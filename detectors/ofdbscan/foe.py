"""Stage 3: the focus of expansion (FOE) of the background flow.

The paper's method (Vera-Yanez et al. 2024, section 3): "To compute the FE, the
image is partitioned into four equal sections, with the motion vectors in each
quadrant being analyzed. These vectors are then cross-referenced across quadrants
to pinpoint their intersections, culminating in a compilation of intersection
points. To mitigate noise, an averaged intersection point is determined,
establishing the FOE."

Implemented as ``method="quadrants"``:

1. Each vector defines the line through its position along its direction. The
   image is split at its centre into four quadrants; for each of the six pairs of
   quadrants, pairs of vectors (one from each) are drawn at random (all pairs when
   there are few) and their lines intersected.
2. Intersections are computed and averaged in homogeneous coordinates (unit
   3-vectors of image coordinates centred on the image and scaled by its
   half-diagonal). Two nearly parallel lines meet far outside the image or at
   infinity; in the image plane such points would dominate any mean, while on the
   unit sphere they are ordinary points near the "equator", and a camera that
   translates sideways (or yaws) gets its FOE at infinity in the direction of the
   flow instead of no FOE at all.
3. Outliers (intersections of vectors on an obstacle, of noisy or nearly
   coincident lines): a least-median-of-squares start — of a random subset of the
   intersections, the one with the smallest median angular distance to all
   intersections (it tolerates up to half of them being outliers) — then every
   intersection farther than ``outlier_factor`` times that median is dropped and
   the rest are averaged (the principal axis of their scatter matrix, the mean of
   sign-free unit vectors); the drop-and-average step is repeated once about the
   new mean.
4. A homogeneous point does not say whether the flow diverges from it (an FOE) or
   converges to it (a focus of contraction, or for a point at infinity which of
   the two opposite directions the image moves in). Each vector votes with the
   sign of its projection on the direction away from the point, and the point is
   oriented by the majority.

Alternatives for ablations: ``"lstsq"`` — the point closest to all lines in the
least-squares sense (the smallest right singular vector of the stacked lines), no
outlier handling; ``"ransac"`` — ``skimage.measure.ransac`` with `FOELineModel`:
hypotheses from random pairs of lines, scored by the number of vectors pointing at
them within ``ransac_threshold_deg``, the best one refitted by least squares on
its inliers.

No FOE is estimated (``None``, with the reason) when there is no ego-motion to
speak of: fewer than ``min_vectors`` moving vectors, or fewer than
``min_moving_fraction`` of the textured cells moving (a still camera), or no
intersection at all. The detector then takes every moving vector long enough to
trust as a candidate.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from plumbing.params import param, validate

FOEMethod = Literal["quadrants", "lstsq", "ransac"]

#: Lines whose intersection has a smaller norm than this are coincident (no point).
_DEGENERATE = 1e-9

#: Intersections the least-median-of-squares start evaluates its candidates on.
_LMEDS_SUBSET = 512


@dataclass(frozen=True)
class FOEParams:
    """Parameters of the FOE estimate.

    Attributes
    ----------
    method : {"quadrants", "lstsq", "ransac"}
        ``"quadrants"`` is the paper's (the module docstring); the others are
        ablations.
    smoothing_s : float
        Ablation, not the paper's: time constant, seconds, of an exponential
        average of each grid cell's flow that the FOE is then estimated from
        (`detectors.ofdbscan.temporal`; the candidates stay this frame's
        vectors). Default 0: the FOE of each frame's own vectors, as in the
        paper. 1 s divides the background's flow noise by about 5 and, on the
        simulator's quick frames (seed 1), halves the median FOE error (14-15 px
        to 6-7 px without an intruder) but lowers the pooled F-score (README, "FOE temporal
        average"). Must be finite and >= 0.
    max_vectors : int
        The FOE is estimated from at most this many vectors, a random subset of
        the moving ones (the still-camera test counts them all). 2000 is far more
        than the pairs need and keeps the cost independent of the frame size
        (14400 grid cells at 1280x720).
    pairs_per_quadrant_pair : int
        Vector pairs intersected for each of the six pairs of quadrants, drawn at
        random with the detector's generator (all pairs when there are fewer).
        400 gives 2400 intersections: the average is then stable to a fraction of
        a pixel while the cost stays far below the flow's.
    lmeds_candidates : int
        Intersections tried as the least-median-of-squares start (each scored by
        its median distance to a random subset of 512 intersections). 32 draws
        contain an inlier with probability 1 - 0.5**32 even if half are outliers.
    outlier_factor : float
        An intersection farther from the current estimate than this many times the
        median distance is an outlier. 3: for Gaussian scatter (Rayleigh
        distances) it keeps 99.8 % of the inliers.
    min_vectors : int
        Fewer moving vectors than this: no FOE.
    min_moving_fraction : float
        Fewer than this fraction of the textured cells moving: no ego-motion, no
        FOE (still camera). 0.05: flying at 1000 ft over the sea, a sixth or more of
        the image moves; on a still camera only the intruder does, typically 1-2 %
        of the image.
    ransac_iterations : int
        Hypotheses of ``"ransac"``.
    ransac_threshold_deg : float
        Angle in degrees between a vector's line and the direction to the
        hypothesis within which the vector is an inlier (``"ransac"``, and the
        reported inlier fraction of every method).
    ransac_max_vectors : int
        ``"ransac"`` scores its hypotheses on at most this many vectors (a random
        subset), the refit uses all inliers.
    min_inlier_fraction : float
        ``"ransac"`` gives no FOE when its best hypothesis has a smaller inlier
        fraction.
    """

    method: FOEMethod = param("quadrants", choices=get_args(FOEMethod))
    smoothing_s: float = param(0.0, ge=0, finite=True)
    max_vectors: int = param(2000, integer=True, ge=1)
    pairs_per_quadrant_pair: int = param(400, integer=True, ge=1)
    lmeds_candidates: int = param(32, integer=True, ge=1)
    outlier_factor: float = param(3.0, gt=0)
    min_vectors: int = param(16, integer=True, ge=2)
    min_moving_fraction: float = param(0.05, ge=0, le=1)
    ransac_iterations: int = param(200, integer=True, ge=1)
    ransac_threshold_deg: float = param(5.0, gt=0, lt=90)
    ransac_max_vectors: int = param(1000, integer=True, ge=1)
    min_inlier_fraction: float = param(0.3, ge=0, le=1)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "max_vectors",
                    lambda: self.max_vectors >= self.min_vectors,
                    f">= min_vectors = {self.min_vectors}",
                )
            ],
        )


@dataclass(frozen=True)
class FocusOfExpansion:
    """An oriented homogeneous focus of expansion.

    Attributes
    ----------
    h : tuple of 3 float
        ``(X, Y, W)`` in pixel coordinates (corner origin), unit norm, oriented so
        that the background flow predicted at a point ``p`` points along
        ``W * p - (X, Y)``: away from the point ``(X / W, Y / W)`` when ``W > 0``
        (expansion), towards it when ``W < 0`` (contraction), and along the
        constant ``-(X, Y)`` when ``W == 0`` (an image translation).
    method : str
        The method that estimated it.
    n_vectors : int
        Moving vectors it was estimated from (before the ``max_vectors`` subset).
    n_votes : int
        Intersections (``"quadrants"``) or lines (``"lstsq"``, ``"ransac"``) used.
    inlier_fraction : float
        Fraction of the vectors whose line passes within ``ransac_threshold_deg``
        of the FOE (all methods report it, as a quality figure).
    """

    h: tuple[float, float, float]
    method: str
    n_vectors: int
    n_votes: int
    inlier_fraction: float

    @property
    def array(self) -> np.ndarray:
        """``h`` as a (3,) float64 array."""
        return np.asarray(self.h, dtype=np.float64)

    @property
    def point(self) -> tuple[float, float] | None:
        """The FOE ``(x, y)`` in pixels, or None when it lies at infinity."""
        x, y, w = self.h
        if abs(w) <= 1e-12 * max(abs(x), abs(y)):
            return None
        return (x / w, y / w)

    @property
    def direction(self) -> tuple[float, float]:
        """Unit direction of the predicted flow far from the FOE's point, or of the
        translation when it lies at infinity (``-(X, Y)`` normalised)."""
        x, y, _ = self.h
        norm = float(np.hypot(x, y))
        return (-x / norm, -y / norm) if norm > 0 else (0.0, 0.0)


def no_foe_reason(n_moving: int, n_textured: int, params: FOEParams) -> str | None:
    """Why no FOE can be estimated from these counts, or None if one can be sought."""
    if n_moving < params.min_vectors:
        return f"fewer than {params.min_vectors} moving vectors ({n_moving})"
    if n_textured <= 0 or n_moving / n_textured < params.min_moving_fraction:
        return (
            f"no ego-motion: {n_moving} of {n_textured} textured cells move "
            f"(< {params.min_moving_fraction:g})"
        )
    return None


def estimate_foe(
    vectors: np.ndarray,
    width: int,
    height: int,
    params: FOEParams,
    rng: np.random.Generator,
    n_textured: int | None = None,
) -> tuple[FocusOfExpansion | None, str]:
    """Estimate the FOE of a set of motion vectors.

    Parameters
    ----------
    vectors : (N, 4) ndarray
        ``x, y, dx, dy`` in pixels and px/frame (moving vectors; any of zero
        length are ignored).
    width, height : int
        Image size in pixels (quadrants and normalisation).
    params : FOEParams
        Method and its parameters.
    rng : numpy.random.Generator
        Draws the vector pairs, the LMedS candidates and the RANSAC samples.
    n_textured : int, optional
        Number of textured grid cells, for the still-camera test; defaults to
        ``N`` (the test then always passes).

    Returns
    -------
    foe : FocusOfExpansion or None
        None when no FOE could be estimated.
    reason : str
        Why not (empty when an FOE was found).
    """
    vectors = np.asarray(vectors, dtype=np.float64)
    if vectors.ndim != 2 or vectors.shape[1] != 4:
        raise ValueError(f"vectors must be an (N, 4) array of x, y, dx, dy, got {vectors.shape}")
    # A vector of zero length has no direction, hence no line.
    vectors = vectors[(vectors[:, 2] != 0) | (vectors[:, 3] != 0)]
    n = len(vectors)
    reason = no_foe_reason(n, n if n_textured is None else n_textured, params)
    if reason is not None:
        return None, reason
    if n > params.max_vectors:
        vectors = vectors[np.sort(rng.choice(n, size=params.max_vectors, replace=False))]
    centre = np.array([width / 2.0, height / 2.0])
    scale = 0.5 * float(np.hypot(width, height))
    points = (vectors[:, :2] - centre) / scale
    lines = _lines(points, vectors[:, 2:])
    if params.method == "quadrants":
        e, n_votes, reason = _quadrants(vectors[:, :2], centre, lines, params, rng)
    elif params.method == "lstsq":
        e, n_votes, reason = _smallest_singular_vector(lines), len(lines), ""
    else:
        e, n_votes, reason = _ransac(lines, points, params, rng)
    if e is None:
        return None, reason
    inliers = _inlier_fraction(lines, points, e, params)
    if params.method == "ransac" and inliers < params.min_inlier_fraction:
        return None, (
            f"RANSAC consensus {inliers:.2f} below min_inlier_fraction "
            f"{params.min_inlier_fraction:g}"
        )
    # Back to pixel coordinates: p = scale * p_normalised + centre.
    h = np.array([scale * e[0] + centre[0] * e[2], scale * e[1] + centre[1] * e[2], e[2]])
    h /= np.linalg.norm(h)
    radial = h[2] * vectors[:, :2] - h[:2]
    votes = np.sign(radial[:, 0] * vectors[:, 2] + radial[:, 1] * vectors[:, 3])
    if votes.sum() < 0:
        h = -h
    foe = FocusOfExpansion(
        h=(float(h[0]), float(h[1]), float(h[2])),
        method=params.method,
        n_vectors=n,
        n_votes=int(n_votes),
        inlier_fraction=float(inliers),
    )
    return foe, ""


def _lines(points: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Homogeneous lines ``(a, b, c)`` with unit normal ``(a, b)`` through each point.

    A point ``q`` lies on the line when ``a q_x + b q_y + c = 0``.
    """
    length = np.hypot(directions[:, 0], directions[:, 1])
    nx, ny = -directions[:, 1] / length, directions[:, 0] / length
    return np.column_stack([nx, ny, -(nx * points[:, 0] + ny * points[:, 1])])


def _quadrants(
    points: np.ndarray,
    centre: np.ndarray,
    lines: np.ndarray,
    params: FOEParams,
    rng: np.random.Generator,
) -> tuple[np.ndarray | None, int, str]:
    """The paper's estimate (the module docstring, steps 1-3): point, votes, reason."""
    quadrant = (points[:, 0] >= centre[0]).astype(np.int64) + 2 * (points[:, 1] >= centre[1])
    members = [np.flatnonzero(quadrant == q) for q in range(4)]
    k = params.pairs_per_quadrant_pair
    first, second = [], []
    for a in range(4):
        for b in range(a + 1, 4):
            ia, ib = members[a], members[b]
            if len(ia) == 0 or len(ib) == 0:
                continue
            if len(ia) * len(ib) <= k:  # few vectors: every pair
                ga, gb = np.meshgrid(ia, ib, indexing="ij")
                first.append(ga.ravel())
                second.append(gb.ravel())
            else:
                first.append(ia[rng.integers(0, len(ia), k)])
                second.append(ib[rng.integers(0, len(ib), k)])
    if not first:
        return None, 0, "all moving vectors lie in one quadrant"
    points_h = np.cross(lines[np.concatenate(first)], lines[np.concatenate(second)])
    norms = np.linalg.norm(points_h, axis=1)
    keep = norms > _DEGENERATE
    if not keep.any():
        return None, 0, "no two lines from different quadrants intersect"
    units = points_h[keep] / norms[keep, None]
    return _robust_axial_mean(units, params, rng), int(keep.sum()), ""


def _robust_axial_mean(
    units: np.ndarray, params: FOEParams, rng: np.random.Generator
) -> np.ndarray:
    """Outlier-trimmed mean of sign-free unit 3-vectors (the module docstring, step 3).

    Distances are ``1 - (u . c)^2`` (the squared sine of the angle between the
    points); "``outlier_factor`` times the median distance" is applied to the
    angles, so to the squared sines as the square of the factor.
    """
    count = min(params.lmeds_candidates, len(units))
    candidates = units[rng.choice(len(units), size=count, replace=False)]
    # The medians are taken over a random subset: the median of 512 samples is within
    # a few percentiles of the full one, at a fraction of the cost.
    subset = (
        units[rng.choice(len(units), size=_LMEDS_SUBSET, replace=False)]
        if len(units) > _LMEDS_SUBSET
        else units
    )
    sin2 = 1.0 - np.square(candidates @ subset.T)
    medians = _upper_median(sin2)
    estimate = candidates[int(np.argmin(medians))]
    for _ in range(2):
        sin2 = np.maximum(1.0 - np.square(units @ estimate), 0.0)
        threshold = params.outlier_factor**2 * float(_upper_median(sin2)) + 1e-15
        inliers = units[sin2 <= threshold]
        estimate = _principal_axis(inliers)
    return estimate


def _upper_median(values: np.ndarray) -> np.ndarray:
    """The upper median along the last axis (``np.median`` without averaging the two
    middle values of an even count: one partition instead of two, which halves the
    cost of the FOE's robust average)."""
    k = values.shape[-1] // 2
    return np.partition(values, k, axis=-1)[..., k]


def _principal_axis(units: np.ndarray) -> np.ndarray:
    """Principal eigenvector of ``sum u u^T``: the mean axis of sign-free unit vectors."""
    _, vecs = np.linalg.eigh(units.T @ units)
    return vecs[:, -1]


def _smallest_singular_vector(lines: np.ndarray) -> np.ndarray:
    """The unit point ``e`` minimising ``sum (l_i . e)^2`` (homogeneous least squares)."""
    _, vecs = np.linalg.eigh(lines.T @ lines)
    return vecs[:, 0]


def _sin_residuals(lines: np.ndarray, points: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Sine of the angle between each line and the direction from its point to ``e``.

    ``|l . e|`` is ``|d x (e_w p - e_xy)|`` for a line of unit direction ``d``
    through ``p``, so dividing by ``|e_w p - e_xy|`` gives the sine. ``e`` may be
    (3,) or (3, H) for H hypotheses at once.
    """
    e2 = e if e.ndim == 2 else e[:, None]
    num = np.abs(lines @ e2)
    rx = points[:, 0:1] * e2[2] - e2[0]
    ry = points[:, 1:2] * e2[2] - e2[1]
    den = np.hypot(rx, ry)
    out = np.where(den > 1e-12, num / np.maximum(den, 1e-12), 0.0)
    return out if e.ndim == 2 else out[:, 0]


def _inlier_fraction(
    lines: np.ndarray, points: np.ndarray, e: np.ndarray, params: FOEParams
) -> float:
    sin_threshold = np.sin(np.radians(params.ransac_threshold_deg))
    return float(np.mean(_sin_residuals(lines, points, e) <= sin_threshold))


class FOELineModel:
    """The FOE as a `skimage.measure.ransac` model: the point all vector lines meet.

    Data are ``(lines, points)``: (N, 3) homogeneous lines with unit normals
    (`_lines`) and the (N, 2) points they were drawn through. ``from_estimate``
    fits the homogeneous point closest to the lines (least squares: the exact
    intersection for the two lines of a RANSAC sample, the refit for the inliers);
    the residual of a vector is the sine of the angle between its line and the
    direction from its point to the FOE (`_sin_residuals`).

    Attributes
    ----------
    e : (3,) ndarray
        The unit homogeneous point, normalised image coordinates.
    """

    def __init__(self, e: np.ndarray) -> None:
        self.e = e

    @classmethod
    def from_estimate(cls, lines: np.ndarray, points: np.ndarray) -> FOELineModel | None:
        """The model of ``lines``, or None (falsy: no estimate) when they coincide."""
        if len(lines) == 2:
            e = np.cross(lines[0], lines[1])
            norm = float(np.linalg.norm(e))
            return cls(e / norm) if norm > _DEGENERATE else None
        return cls(_smallest_singular_vector(lines))

    def residuals(self, lines: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(N,) sines of the angles between the lines and the directions to the FOE."""
        return _sin_residuals(lines, points, self.e)


def _ransac(
    lines: np.ndarray, points: np.ndarray, params: FOEParams, rng: np.random.Generator
) -> tuple[np.ndarray | None, int, str]:
    """`skimage.measure.ransac` over pairs of lines (`FOELineModel`), scored on at most
    ``ransac_max_vectors`` lines, refitted on the inliers among all: point, inliers,
    reason.

    It replaced a hand-written vectorised RANSAC that was no
    more accurate and slower: ``python -m experiments bench foe-ransac`` (640x480
    radial fields, 2.5 degrees of direction noise, 40 fields each, one core of a
    busy machine, 2026-12-17), median / p95 FOE error and ms per estimate, with
    20 % outliers 0.58 / 1.24 px, 41.6 ms (hand-written) against 0.65 / 1.19 px,
    20.3 ms (skimage); with 40 % 0.65 / 1.46 px, 42.7 ms against 0.65 / 1.29 px,
    36.8 ms. Imported here: only this ablation needs scikit-image.
    """
    from skimage.measure import ransac

    n = len(lines)
    subset = (
        rng.choice(n, size=params.ransac_max_vectors, replace=False)
        if n > params.ransac_max_vectors
        else np.arange(n)
    )
    sin_threshold = float(np.sin(np.radians(params.ransac_threshold_deg)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "No inliers found": handled below
        model, _ = ransac(
            (lines[subset], points[subset]),
            FOELineModel,
            min_samples=2,
            residual_threshold=sin_threshold,
            max_trials=params.ransac_iterations,
            rng=rng,
        )
    if model is None:
        return None, 0, "no two lines intersect"
    inliers = model.residuals(lines, points) <= sin_threshold
    if inliers.sum() < 2:
        return None, 0, "no RANSAC hypothesis has two inliers"
    return _smallest_singular_vector(lines[inliers]), int(inliers.sum()), ""
