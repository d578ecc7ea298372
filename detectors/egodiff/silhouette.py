"""The silhouette step: a near aircraft's CMO fragments grown into one candidate.

The CMO keeps features thinner than its element, so a near aircraft (tens to
hundreds of pixels) leaves its wings, tail and fuselage as separate fragments.
Two things then fail: the box of a fragment, or even the union of the
fragments, misses the body between them (the paper's matching rule counts a
false positive and a miss), and the parallax test's ring around a fragment lies
on the rest of the aircraft, measures the aircraft's own motion and drops the
fragment as "explained". So, before the parallax test, the candidates at most
``group_px`` apart are grouped (`group_boxes`) and each group is read as one
object's silhouette in the gray frame, the way `cmo-hmm` and `fusion` size
their reports (`detectors.silhouette`, the TBD box's rule): seeded at the group's
strongest CMO pixel, the 8-connected region departing from the local background
(the median of a window's outer frame) with the seed's polarity, by at least
``silhouette_fraction`` of the seed's departure and ``silhouette_sigmas`` robust
sigmas of the background, pieces up to ``2 silhouette_gap`` px apart joined.
The window reaches ``silhouette_margin_px`` past the group's box (it must see
background on every side); a silhouette cut by the window's edge doubles the
window, up to ``silhouette_max_radius`` from the seed.
The candidate's box is the union of the fragments and the silhouette; grown
boxes that overlap or touch are one candidate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from detectors.egodiff.candidates import Candidates
from detectors.silhouette import SilhouetteRule, silhouette_at
from plumbing.params import param, validate


@dataclass(frozen=True)
class SilhouetteParams:
    """Parameters of the silhouette step.

    Attributes
    ----------
    grow_to_silhouette : bool
        Apply the step (True; False: the fragments' union, the detector before
        the step, the ablation).
    silhouette_fraction : float
        Share of the seed's departure from the background a silhouette pixel
        must reach, in (0, 1] (0.3, `cmo-hmm`'s: the parts of an aircraft
        differ in contrast and must stay one silhouette).
    silhouette_gap : int
        Pieces up to ``2 silhouette_gap`` px apart are one silhouette, >= 0
        (2, `cmo-hmm`'s: wheels, gear legs, fin joined by faint structure).
    silhouette_sigmas : float
        A silhouette pixel also departs from the background by this many robust
        sigmas of the window's outer frame, >= 0 (3, `cmo-hmm`'s: the silhouette
        must not run into the sky's noise).
    silhouette_margin_px : int
        The window reaches this far past the group's box, px, >= 1 (8: a
        fragment's box can stop short of the airframe by a few pixels; the outer
        frame must be background).
    silhouette_max_radius : int
        Largest half-size of the window, px, >= 1 (96: a 190 px aircraft, the
        closest approach of the paper grid's close-in at 640x480).
    silhouette_min_px : float
        Only a group with a fragment at least this long (its box's longer side)
        is grown, px, >= 0; the other candidates stay as they are, unless their
        centre lies in a silhouette (they are part of it). 0 (every group):
        on seed 1's close-in sequences 16 px gave F 7.4 % and 10 px 12.0 %
        against 23.0 % at 0 (a 28 px aircraft's fragments are short), though on
        textured ground a small target's silhouette can run into the texture
        (``README.md``).
    """

    grow_to_silhouette: bool = param(True, choices=(True, False))
    silhouette_fraction: float = param(0.3, gt=0, le=1)
    silhouette_gap: int = param(2, integer=True, ge=0)
    silhouette_sigmas: float = param(3.0, ge=0, finite=True)
    silhouette_margin_px: int = param(8, integer=True, ge=1)
    silhouette_max_radius: int = param(96, integer=True, ge=1)
    silhouette_min_px: float = param(0.0, ge=0, finite=True)

    def __post_init__(self) -> None:
        validate(self)


def silhouette_of_group(
    gray: np.ndarray,
    cmo: np.ndarray,
    box: tuple[float, float, float, float],
    params: SilhouetteParams,
) -> tuple[float, float, float, float]:
    """``box`` (a group of fragments, pixel edges) grown to the object's silhouette.

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The current frame.
    cmo : (H, W) ndarray of uint8
        Its CMO response; the seed is its strongest pixel inside ``box``.
    box : (x0, y0, x1, y1)
        The fragments' union, px.
    params : SilhouetteParams

    Returns
    -------
    (x0, y0, x1, y1)
        The union of ``box`` and the silhouette's box, inside the image.
    """
    height, width = gray.shape
    x0, y0, x1, y1 = box
    c0, r0 = max(math.floor(x0), 0), max(math.floor(y0), 0)
    c1, r1 = min(math.ceil(x1), width), min(math.ceil(y1), height)
    if c1 <= c0 or r1 <= r0:
        return box
    patch = cmo[r0:r1, c0:c1]
    row, col = np.unravel_index(int(np.argmax(patch)), patch.shape)
    row, col = int(row) + r0, int(col) + c0
    # The window must hold the whole group and background around it; a
    # silhouette that reaches the window's edge was cut by it: the window grows.
    reach = max(col + 1 - x0, x1 - col, row + 1 - y0, y1 - row)
    radius = min(math.ceil(reach) + params.silhouette_margin_px, params.silhouette_max_radius)
    while True:
        rule = SilhouetteRule(
            seed="peak",
            background="border",
            margin_px=radius,
            on_cut="clip",
            fraction=params.silhouette_fraction,
            sigmas=params.silhouette_sigmas,
            gap=params.silhouette_gap,
            inclusive=True,
        )
        sx0, sy0, sx1, sy1 = silhouette_at(gray, row, col, rule, 1.0)
        cut = (
            (sx0 <= col - radius and sx0 > 0)
            or (sy0 <= row - radius and sy0 > 0)
            or (sx1 >= col + radius + 1 and sx1 < width)
            or (sy1 >= row + radius + 1 and sy1 < height)
        )
        if not cut or radius >= params.silhouette_max_radius:
            break
        radius = min(2 * radius, params.silhouette_max_radius)
    return (
        max(min(x0, sx0), 0.0),
        max(min(y0, sy0), 0.0),
        min(max(x1, sx1), float(width)),
        min(max(y1, sy1), float(height)),
    )


def group_boxes(boxes: np.ndarray, gap_px: float) -> np.ndarray:
    """Group label of each box: boxes at most ``gap_px`` apart (Chebyshev gap
    between their edges, 0 when they overlap) are joined, transitively.

    >>> group_boxes(np.array([[0, 0, 2, 2], [5, 0, 7, 2], [30, 0, 32, 2.0]]), 3.0).tolist()
    [0, 0, 1]
    """
    n = len(boxes)
    if n <= 1 or gap_px <= 0:
        return np.arange(n)
    gx = np.maximum(boxes[:, None, 0] - boxes[None, :, 2], boxes[None, :, 0] - boxes[:, None, 2])
    gy = np.maximum(boxes[:, None, 1] - boxes[None, :, 3], boxes[None, :, 1] - boxes[:, None, 3])
    near = np.maximum(np.maximum(gx, gy), 0.0) <= gap_px
    _, labels = connected_components(csr_matrix(near), directed=False)
    return labels


def _unite(candidates: Candidates, labels: np.ndarray, boxes: np.ndarray) -> Candidates:
    """One candidate per label: the union of its ``boxes``, the strongest member's
    strength, the box's centre; strongest first (the label breaks ties)."""
    groups = np.unique(labels)
    united = np.array(
        [
            [*boxes[labels == g, :2].min(axis=0), *boxes[labels == g, 2:].max(axis=0)]
            for g in groups
        ],
        dtype=np.float64,
    ).reshape(-1, 4)
    strength = np.array([candidates.strength[labels == g].max() for g in groups])
    order = np.lexsort((groups, -strength))
    united, strength = united[order], strength[order]
    centres = np.column_stack(
        [(united[:, 0] + united[:, 2]) / 2, (united[:, 1] + united[:, 3]) / 2]
    )
    return Candidates(united, centres, strength, candidates.threshold)


def to_silhouettes(
    gray: np.ndarray,
    cmo: np.ndarray,
    candidates: Candidates,
    group_px: float,
    params: SilhouetteParams,
) -> Candidates:
    """The candidates of one frame, each group of fragments as one silhouette.

    Parameters
    ----------
    gray, cmo : (H, W) ndarray of uint8
        The current frame and its CMO response.
    candidates : Candidates
        `candidates.find_candidates`'s fragments.
    group_px : float
        Fragments at most this far apart (px) are one group (`group_boxes`).
    params : SilhouetteParams

    Returns
    -------
    Candidates
        One per object: the box covers its fragments and its silhouette, the
        centre is the box's, the strength the strongest fragment's. Unchanged
        when ``params.grow_to_silhouette`` is False or there are none.
    """
    if not params.grow_to_silhouette or len(candidates) == 0:
        return candidates
    boxes = candidates.boxes
    side = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    labels = group_boxes(boxes, group_px)
    # Groups with a long fragment are grown; the others stay as they are.
    grow = np.isin(labels, labels[side >= params.silhouette_min_px])
    if not grow.any():
        return candidates
    keep = candidates.subset(~grow)
    grouped = _unite(candidates.subset(grow), labels[grow], boxes[grow])
    grown = np.array(
        [silhouette_of_group(gray, cmo, tuple(map(float, box)), params) for box in grouped.boxes],
        dtype=np.float64,
    ).reshape(-1, 4)
    # Two groups of one aircraft grow into the same silhouette: one candidate.
    merged = _unite(grouped, group_boxes(grown, 1.0), grown)
    # A short fragment inside a silhouette is part of that object.
    cx, cy = keep.centres[:, 0, None], keep.centres[:, 1, None]
    b = merged.boxes
    inside = ((cx >= b[:, 0]) & (cx <= b[:, 2]) & (cy >= b[:, 1]) & (cy <= b[:, 3])).any(axis=1)
    keep = keep.subset(~inside)
    out = Candidates(
        np.concatenate([merged.boxes, keep.boxes]),
        np.concatenate([merged.centres, keep.centres]),
        np.concatenate([merged.strength, keep.strength]),
        candidates.threshold,
    )
    order = np.argsort(-out.strength, kind="stable")
    return out.subset(order)
