"""The extent of a candidate object in the current frame.

Stage 1c of `pf-saa` (see ``README.md`` beside this file). The registered
difference shows where an object *changed*, not where it *is*. For an aircraft
crossing the view that is nearly the same thing. For one on a collision course,
which holds its bearing and only grows, the difference is a few thin fragments
along its edges (the wing tips, the top of the fuselage): each a candidate of its
own, whose box and centroid miss the aircraft's centre and jump from frame to
frame between fragments.

So each candidate is grown into the silhouette it belongs to in the current
frame. Around the candidate's box, the local background of each row is the
median of the window's side columns in that row, and its spread the robust
standard deviation of those columns about it; pixels that differ from their
row's background by more than `ExtentParams.extent_sigma` spreads (the spread
of the whole window border about the row model) (and at least
`ExtentParams.min_contrast` gray levels) are foreground, and the foreground
components touching the box (with hysteresis) are the object. If they reach the
window's border the window is doubled (at most `ExtentParams.max_doublings`
times); if they still do, the structure is larger than any aircraft worth a
window (a cloud, a ridge) and the candidate keeps its difference box. Candidates
whose grown boxes overlap are one object: they are merged, and the merged
candidate is measured at the centre of its silhouette, where the object now is.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import connected_components

from detectors.pfsaa.candidates import Candidates
from detectors.silhouette import SilhouetteRule
from detectors.silhouette import silhouette_box as shared_silhouette_box
from plumbing.params import param, validate


@dataclass(frozen=True)
class ExtentParams:
    """Parameters of the extent refinement.

    Attributes
    ----------
    grow_extent : bool
        Grow candidates into their silhouettes and merge overlapping ones. True:
        on the simulator's collision courses, boxes on fragments of the aircraft
        were most of the false positives left once parallax was removed.
    window_px : int
        Initial margin (px) of the window around the candidate's box. 8: room for
        the rest of a distant aircraft around a fragment, and a border that lies
        on the background.
    window_scale : float
        The margin is at least this times the box's longer side. 1.0: a fragment
        can be a tip of a wing whose span is twice the fragment's length.
    max_doublings : int
        How often the window may be doubled while the silhouette touches its
        border (or crosses its side columns). 3: the margin reaches 64 px, so a
        wing tip seen alone still finds a wing of 60 px.
    side_px : int
        Width (px) of the window's side columns that give each row's background.
        3: a median of six pixels per row, robust to one of them on an edge.
    max_spread : float
        Largest spread (gray levels) of the background for which a silhouette is
        sought. 8: a smooth background (sky, haze, the far sea) spreads by its
        sensor noise, 1-3 gray levels, while over texture (terrain, near waves,
        clouds) a threshold cannot tell an object's extent from the texture's;
        there the candidate keeps its difference box.
    extent_sigma : float
        A pixel is foreground when it differs from its row's background by more
        than this many robust standard deviations of the side columns. 4.0, the
        difference threshold's value: noise alone passes 6e-5 of the time.
    min_contrast : float
        ... and by at least this many gray levels (0-255). 12, the difference
        threshold's floor: quantisation and the smooth gradient of a clear sky
        across the window stay background.
    hysteresis : float
        Pixels above this fraction of the foreground level (and above
        `min_contrast`) join the silhouette when connected to a pixel above it
        (hysteresis thresholding). 0.5: over a textured background, whose spread
        raises the level, the blurred rim of an aircraft, half as contrasted as
        its core, is still part of its extent.
    max_extent_fraction : float
        A grown box is kept only up to this fraction of the image area (the
        candidates' own limit). 0.05.
    """

    grow_extent: bool = True
    window_px: int = param(8, integer=True, ge=2)
    window_scale: float = param(1.0, ge=0)
    max_doublings: int = param(3, integer=True, ge=0)
    side_px: int = param(3, integer=True, ge=1)
    max_spread: float = param(8.0, gt=0)
    extent_sigma: float = param(4.0, gt=0)
    min_contrast: float = param(12.0, ge=0, lt=255)
    hysteresis: float = param(0.5, gt=0, le=1)
    max_extent_fraction: float = param(0.05, gt=0, le=1)

    def __post_init__(self) -> None:
        validate(self)


def silhouette_box(
    gray: np.ndarray, box: np.ndarray, params: ExtentParams = ExtentParams()
) -> np.ndarray | None:
    """Box of the foreground components of ``gray`` that touch ``box``: the shared
    `detectors.silhouette.silhouette_box` with pf-saa's rule (`extent_rule`).

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The current (blurred) gray frame.
    box : (4,) ndarray
        ``(x0, y0, x1, y1)`` of the candidate, px (pixel edges).
    params : ExtentParams

    Returns
    -------
    (4,) ndarray or None
        The silhouette's box (pixel edges): where the object is now, without the
        part of the difference it left during the last frame. None when the
        background is textured (``max_spread``), when in no window a silhouette
        touches the box without reaching the window's border, or when it
        exceeds ``max_extent_fraction`` of the image.
    """
    return shared_silhouette_box(gray, box, extent_rule(params))


@functools.lru_cache(maxsize=8)
def extent_rule(params: ExtentParams) -> SilhouetteRule:
    """pf-saa's silhouette rule (the module docstring): a background per row from
    the window's side columns, foreground of either polarity above
    ``extent_sigma`` spreads and ``min_contrast`` with hysteresis, the components
    touching the candidate's box, the window doubled while they reach its side."""
    return SilhouetteRule(
        seed="box",
        background="rows",
        margin_px=params.window_px,
        margin_scale=params.window_scale,
        max_doublings=params.max_doublings,
        on_cut="double",
        side_px=params.side_px,
        fraction=0.0,
        sigmas=params.extent_sigma,
        min_contrast=params.min_contrast,
        hysteresis=params.hysteresis,
        gap=0,
        max_spread=params.max_spread,
        max_area_fraction=params.max_extent_fraction,
        inclusive=False,
    )


def _groups(boxes: np.ndarray) -> np.ndarray:
    """Group index of each box: boxes that overlap, directly or through others,
    share a group (connected components of the overlap graph)."""
    if len(boxes) == 0:
        return np.zeros(0, np.intp)
    overlap = (
        (boxes[:, None, 0] < boxes[None, :, 2])
        & (boxes[None, :, 0] < boxes[:, None, 2])
        & (boxes[:, None, 1] < boxes[None, :, 3])
        & (boxes[None, :, 1] < boxes[:, None, 3])
    )
    _, group = connected_components(overlap, directed=False)
    return group


def grow_candidates(
    gray: np.ndarray, candidates: Candidates, params: ExtentParams = ExtentParams()
) -> Candidates:
    """Candidates grown into their silhouettes, overlapping ones merged.

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The current (blurred) gray frame.
    candidates : Candidates
        Strongest first.
    params : ExtentParams

    Returns
    -------
    Candidates
        One per group of overlapping grown boxes, in the order of each group's
        strongest member; its box is the union of the group's boxes, its centre
        the box centre when a silhouette was found (else the strongest member's
        centroid), its strength the strongest member's; ``grown`` says which
        boxes are silhouettes.
    """
    m = len(candidates)
    if m == 0 or not params.grow_extent:
        return candidates
    boxes = candidates.boxes.copy()
    grown = np.zeros(m, bool)
    for i in range(m):
        found = silhouette_box(gray, boxes[i], params)
        if found is not None:
            boxes[i], grown[i] = found, True
    group = _groups(boxes)
    _, first = np.unique(group, return_index=True)
    first = np.sort(first)  # the strongest member of each group, strength order kept
    out_boxes = np.zeros((len(first), 4))
    out_centres = np.zeros((len(first), 2))
    out_grown = np.zeros(len(first), bool)
    for k, lead in enumerate(first):
        members = group == group[lead]
        b = boxes[members]
        out_boxes[k] = (b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max())
        out_grown[k] = grown[members].any()
        if out_grown[k]:
            out_centres[k] = 0.5 * (out_boxes[k, :2] + out_boxes[k, 2:])
        else:
            out_centres[k] = candidates.centres[lead]
    return Candidates(out_centres, out_boxes, candidates.strengths[first], out_grown)
