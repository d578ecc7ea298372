"""The silhouette of an object in a gray frame around a candidate: its box.

Shared by `pf-saa` (its extent stage, `detectors.pfsaa.extent`, which grows a
fragment of the registered difference into the aircraft it belongs to) and
`cmo-hmm` / `cmo-viterbi` (their box, `detectors.tbd`, which covers the aircraft
around the filter's estimate on a part the CMO passes) and `fusion` (its
measurement). One implementation; what differs between the callers is stated in a
`SilhouetteRule`:

1. window: the candidate's box with a margin (``margin_px``, at least
   ``margin_scale`` times the box's longer side);
2. background and its noise (``background``): ``"border"``, one level, the median
   of the window's outer frame of pixels (a close aircraft may fill more than half
   the window, its outer frame still lies on the background), or ``"rows"``, one
   level per row, the median of the window's ``side_px`` side columns in that row
   (near the horizon the scene is layered in rows: sky gradient, haze, skyline,
   terrain); the noise is the robust standard deviation (1.4826 times the median
   absolute deviation) of the outer frame about the model. A window whose noise
   exceeds ``max_spread`` (texture) has no silhouette;
3. foreground (``seed``): ``"peak"``, the pixel next to the candidate (its box
   grown by one pixel) that departs most from the background gives the polarity
   and the level, ``max(fraction * |its departure|, sigmas * noise,
   min_contrast)``, and the silhouette is the region of that polarity around it;
   ``"box"``, pixels of either polarity departing by that level (``fraction``
   does not apply) are foreground and the silhouette is every foreground region
   touching the box. Regions include their pixels above ``hysteresis`` times the
   level (and ``min_contrast``) connected to one above the level (hysteresis
   thresholding, Canny 1986); pieces up to ``2 gap`` pixels apart are one region
   (8-connected); ``inclusive`` says whether the level itself is foreground;
4. a silhouette cut by the window's side (not an image edge) doubles the margin,
   at most ``max_doublings`` times (``on_cut = "double"``; after that there is no
   silhouette), or is cut to the window (``on_cut = "clip"``); one larger than
   ``max_area_fraction`` of the image is refused.

The box covers the silhouette's pixels (pixel ``(r, c)`` spans
``[c, c + 1] x [r, r + 1]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from detectors.noise import robust_sigma
from plumbing.params import param, validate


@dataclass(frozen=True)
class SilhouetteRule:
    """How `silhouette_box` finds the silhouette (the module docstring, steps 1-4).

    Attributes
    ----------
    seed : {"peak", "box"}
        ``"peak"``: the region around the strongest departure next to the box, of
        its polarity; ``"box"``: every region of either polarity touching the box.
    background : {"border", "rows"}
        One level for the window (median of its outer frame) or one per row
        (median of its side columns).
    margin_px : int
        Least margin of the window around the box, px, >= 1.
    margin_scale : float
        The margin is at least this times the box's longer side, >= 0.
    max_doublings : int
        Doublings of the margin while the silhouette is cut or absent, >= 0.
    on_cut : {"double", "clip"}
        A silhouette cut by the window's side: double the margin (none after the
        last doubling), or cut it to the window.
    side_px : int
        ``"rows"``: width of the side columns, px, >= 1.
    fraction : float
        ``"peak"``: the level is at least this fraction of the seed's departure,
        in [0, 1].
    sigmas : float
        The level is at least this many noise standard deviations, >= 0.
    min_contrast : float
        The level is at least this many gray levels, >= 0.
    hysteresis : float
        Pixels above this fraction of the level (and ``min_contrast``) join a
        region through a pixel above the level, in (0, 1] (1: no hysteresis).
    gap : int
        Pieces up to ``2 gap`` px apart are one region, in [0, 10].
    max_spread : float
        A window whose noise exceeds it has no silhouette, gray levels, > 0
        (``inf``: never refused).
    max_area_fraction : float
        A silhouette larger than this fraction of the image is refused, in (0, 1].
    inclusive : bool
        A pixel departing by exactly the level is foreground (True: "at least", the
        TBD box's rule) or not (False: "more than", pf-saa's). It matters: on a
        smooth sky the level is often ``min_contrast``, a whole number of gray
        levels, which many pixels' contrast equals.
    """

    seed: Literal["peak", "box"] = param("peak", choices=("peak", "box"))
    background: Literal["border", "rows"] = param("border", choices=("border", "rows"))
    margin_px: int = param(24, integer=True, ge=1)
    margin_scale: float = param(0.0, ge=0, finite=True)
    max_doublings: int = param(0, integer=True, ge=0)
    on_cut: Literal["double", "clip"] = param("clip", choices=("double", "clip"))
    side_px: int = param(3, integer=True, ge=1)
    fraction: float = param(0.3, ge=0, le=1)
    sigmas: float = param(3.0, ge=0, finite=True)
    min_contrast: float = param(0.0, ge=0, finite=True)
    hysteresis: float = param(1.0, gt=0, le=1)
    gap: int = param(0, integer=True, ge=0, le=10)
    max_spread: float = param(math.inf, gt=0)
    max_area_fraction: float = param(1.0, gt=0, le=1)
    inclusive: bool = True

    def __post_init__(self) -> None:
        validate(self)


def _background(
    patch: np.ndarray, rule: SilhouetteRule, only_right: bool, only_left: bool
) -> tuple[np.ndarray | np.float32, float]:
    """The background model of the window ``patch`` and the noise about it."""
    if rule.background == "border":
        frame = np.concatenate([patch[0], patch[-1], patch[1:-1, 0], patch[1:-1, -1]])
        level = np.float32(np.median(frame))
        return level, robust_sigma(frame - level)
    # A side cut by the image edge may lie on the object itself: the other one alone
    # is the background then.
    left_side, right_side = patch[:, : rule.side_px], patch[:, -rule.side_px :]
    if only_right:
        sides = right_side
    elif only_left:
        sides = left_side
    else:
        sides = np.concatenate([left_side, right_side], axis=1)
    rows = np.median(sides, axis=1)[:, None]
    # The spread about that model over the whole window border, the top and bottom
    # rows included: they test the model rather than fit it.
    ring = np.concatenate([(sides - rows).ravel(), patch[0] - rows[0], patch[-1] - rows[-1]])
    return rows, robust_sigma(ring)


def hysteresis_components(
    weak: np.ndarray, strong: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hysteresis thresholding (Canny 1986) with the components' boxes.

    Parameters
    ----------
    weak, strong : (H, W) ndarray of bool
        The pixels above the low and the high threshold (``strong`` implies
        ``weak``).

    Returns
    -------
    labels : (H, W) ndarray of int32
        The 8-connected components of the weak pixels (0: not weak).
    stats : (n, 5) ndarray of int32
        ``cv2.connectedComponentsWithStats``' boxes and areas of the components.
    held : (n,) ndarray of bool
        Whether the component holds a strong pixel; ``held[labels]`` is the
        hysteresis mask.

    Notes
    -----
    Not ``skimage.filters.apply_hysteresis_threshold``, for two measured reasons
    (``python -m experiments bench pfsaa-hysteresis``, one core, shared machine,
    2026-12-17): it is 4-connected only (``ndimage.label``'s default structure, no
    connectivity argument), where an aircraft's thin diagonal rim must stay part
    of its silhouette (on the benchmark's 640x480 image with diagonal rims the
    masks differ in 123 of 6,028 pixels; ``tests/detectors/test_silhouette.py``
    checks that the definition at 4-connectivity is exactly skimage's); and the
    silhouette needs the components' boxes, so the library adds a labelling pass:
    23.9 against 3.6 ms at 640x480 (6.7x), 0.28 against 0.036 ms on a 40x40 window
    (7.8x; the usual window, up to 20 candidates a frame, each up to four windows).
    """
    n, labels, stats, _ = cv2.connectedComponentsWithStats(weak.view(np.uint8), connectivity=8)
    held = np.zeros(n, bool)
    held[labels[strong]] = True
    held[0] = False  # the background (not weak) is never a component
    return labels, stats, held


def silhouette_box(
    gray: np.ndarray, box: np.ndarray | tuple[float, float, float, float], rule: SilhouetteRule
) -> np.ndarray | None:
    """Box of the silhouette in ``gray`` around the candidate ``box`` (the module
    docstring).

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        The gray frame.
    box : (4,) array-like
        ``(x0, y0, x1, y1)`` of the candidate, px (pixel edges); one pixel
        ``(col, row, col + 1, row + 1)`` for a point estimate.
    rule : SilhouetteRule

    Returns
    -------
    (4,) ndarray of float64 or None
        ``(x0, y0, x1, y1)`` of the silhouette; None when the window is textured
        (``max_spread``), when no silhouette is found (or it stays cut by the
        window with ``on_cut = "double"``), or when it is larger than
        ``max_area_fraction`` of the image.
    """
    height, width = gray.shape
    bx0, by0 = math.floor(box[0]), math.floor(box[1])
    bx1, by1 = math.ceil(box[2]), math.ceil(box[3])
    margin = max(rule.margin_px, math.ceil(rule.margin_scale * max(bx1 - bx0, by1 - by0)))
    for _ in range(rule.max_doublings + 1):
        wx0, wy0 = max(bx0 - margin, 0), max(by0 - margin, 0)
        wx1, wy1 = min(bx1 + margin, width), min(by1 + margin, height)
        patch = gray[wy0:wy1, wx0:wx1].astype(np.float32)
        only_right = wx0 == 0 and bx0 - margin < 0 and wx1 < width  # left side cut off
        only_left = wx1 == width and bx1 + margin > width and wx0 > 0
        background, noise = _background(patch, rule, only_right, only_left)
        if noise > rule.max_spread:
            return None
        departure = patch - background
        # The box's pixels (for a point estimate, the 3x3 neighbourhood with "peak").
        grow = 1 if rule.seed == "peak" else 0
        sy0, sx0 = max(by0 - grow, wy0) - wy0, max(bx0 - grow, wx0) - wx0
        sy1, sx1 = min(by1 + grow, wy1) - wy0, min(bx1 + grow, wx1) - wx0
        floor = max(rule.sigmas * noise, rule.min_contrast)
        above = np.greater_equal if rule.inclusive else np.greater
        if rule.seed == "peak":
            seed_area = departure[sy0:sy1, sx0:sx1]
            sr, sc = np.unravel_index(int(np.argmax(np.abs(seed_area))), seed_area.shape)
            sr, sc = int(sr) + sy0, int(sc) + sx0
            peak = float(departure[sr, sc])
            level = max(rule.fraction * abs(peak), floor)
            if peak == 0.0 or not above(abs(peak), level):
                return None
            contrast = departure if peak > 0 else -departure
        else:
            level = floor
            contrast = np.abs(departure)
        strong = above(contrast, np.float32(level))
        weak_level = max(rule.hysteresis * level, rule.min_contrast)
        weak = strong if rule.hysteresis == 1.0 else above(contrast, np.float32(weak_level))
        if rule.gap:
            kernel = np.ones((2 * rule.gap + 1,) * 2, np.uint8)
            joined = cv2.dilate(weak.view(np.uint8), kernel).view(bool)
        else:
            joined = weak
        labels, _, held = hysteresis_components(joined, strong)
        if rule.seed == "peak":
            chosen = np.array([labels[sr, sc]])
        else:
            chosen = np.unique(labels[sy0:sy1, sx0:sx1])
        chosen = chosen[(chosen > 0) & held[chosen]]
        if len(chosen) == 0:
            margin *= 2
            continue
        # The silhouette's own pixels only: the dilation joins, it does not grow.
        rows, cols = np.nonzero(np.isin(labels, chosen) & weak)
        x0, x1 = wx0 + int(cols.min()), wx0 + int(cols.max()) + 1
        y0, y1 = wy0 + int(rows.min()), wy0 + int(rows.max()) + 1
        # A side of the window that is an image edge does not cut the silhouette.
        cut = (
            (x0 == wx0 and wx0 > 0)
            or (y0 == wy0 and wy0 > 0)
            or (x1 == wx1 and wx1 < width)
            or (y1 == wy1 and wy1 < height)
        )
        if cut and rule.on_cut == "double":
            margin *= 2
            continue
        area = (x1 - x0) * (y1 - y0)
        if area > rule.max_area_fraction * width * height:
            return None
        return np.array([x0, y0, x1, y1], dtype=np.float64)
    return None


def grow_span(lo: float, hi: float, size: float, limit: float) -> tuple[float, float]:
    """``[lo, hi]`` grown about its centre to ``size`` at least, then shifted into
    ``[0, limit]`` (and cut to it if longer)."""
    if hi - lo < size:
        centre = (lo + hi) / 2
        lo, hi = centre - size / 2, centre + size / 2
    if lo < 0:
        lo, hi = 0.0, hi - lo
    if hi > limit:
        lo, hi = max(lo - (hi - limit), 0.0), limit
    return lo, hi


def silhouette_at(
    gray: np.ndarray, row: int, col: int, rule: SilhouetteRule, min_size: float
) -> tuple[float, float, float, float]:
    """`silhouette_box` of the point estimate at pixel ``(row, col)``, grown about its
    centre to at least ``min_size`` on each side and kept inside the image; without
    a silhouette, the ``min_size`` box around the pixel."""
    height, width = gray.shape
    found = silhouette_box(gray, (col, row, col + 1, row + 1), rule)
    x0, y0, x1, y1 = (col, row, col + 1.0, row + 1.0) if found is None else found
    x0, x1 = grow_span(float(x0), float(x1), min_size, float(width))
    y0, y1 = grow_span(float(y0), float(y1), min_size, float(height))
    return x0, y0, x1, y1
