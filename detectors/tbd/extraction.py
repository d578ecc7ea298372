"""Target extraction: from a filter's state map to boxes with track ids.

The paper declares a target at the arg-max of the winning filter's state
probabilities. Inferred, for several targets: further local maxima of the same
map, at least ``min_separation`` pixels from the stronger ones and no weaker
than ``min_relative`` times the peak. The box comes from the CMO blob around
the estimate (the connected region where the response is at least ``fraction``
of its local peak), grown to a minimum size, since a state is one pixel but the
target may cover several. Track ids link an estimate to the nearest one of the
previous frames within a gate (greedy nearest neighbour).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detectors.noise import robust_sigma

#: Candidates examined per requested peak (bounds the work on flat maps).
_CANDIDATES_PER_PEAK = 64


def find_peaks(
    values: np.ndarray, max_peaks: int, min_separation: float, min_value: float
) -> list[tuple[int, int]]:
    """Pixels ``(row, col)`` of the largest local maxima of ``values``, largest first.

    Parameters
    ----------
    values : (H, W) ndarray of float32
        State map (probabilities, or log scores).
    max_peaks : int
        At most this many peaks; 1 returns just the arg-max.
    min_separation : float
        Least distance in pixels between two returned peaks.
    min_value : float
        Peaks below this value are not returned (the arg-max always is).

    Returns
    -------
    list of (int, int)
    """
    _, _, _, (col, row) = cv2.minMaxLoc(values)
    if max_peaks == 1:
        return [(row, col)]
    size = 2 * math.ceil(min_separation) + 1
    local_max = cv2.dilate(values, np.ones((size, size), np.uint8))
    candidate = (values >= local_max) & (values >= min_value)
    rows, cols = np.nonzero(candidate)
    found = values[rows, cols]
    keep = min(found.size, _CANDIDATES_PER_PEAK * max_peaks)
    order = np.argsort(-found, kind="stable")[:keep]
    peaks = [(row, col)]
    for i in order:  # a loop over a few candidates, not over pixels
        r, c = int(rows[i]), int(cols[i])
        if all((r - pr) ** 2 + (c - pc) ** 2 >= min_separation**2 for pr, pc in peaks):
            peaks.append((r, c))
            if len(peaks) == max_peaks:
                break
    return peaks


def blob_box(
    response: np.ndarray,
    row: int,
    col: int,
    *,
    min_size: float,
    fraction: float,
    search_radius: int,
) -> tuple[float, float, float, float]:
    """Box ``(x0, y0, x1, y1)`` of the CMO blob at pixel ``(row, col)``.

    The blob is the 8-connected region of pixels within ``search_radius`` of the
    estimate whose response rises above the window's median (its background) by
    at least ``fraction`` of the rise of the largest response in the 3x3
    neighbourhood of the estimate (which seeds the region): a half-maximum
    contour for ``fraction = 0.5``. The box
    covers the blob's pixels (pixel ``(r, c)`` spans ``[c, c + 1] x [r, r + 1]``),
    is grown about its centre to at least ``min_size`` on each side, and is
    clipped to the image.
    """
    height, width = response.shape
    r0, r1 = max(row - search_radius, 0), min(row + search_radius + 1, height)
    c0, c1 = max(col - search_radius, 0), min(col + search_radius + 1, width)
    window = response[r0:r1, c0:c1]
    sr0, sc0 = max(row - 1, r0) - r0, max(col - 1, c0) - c0
    seed_area = window[sr0 : row + 2 - r0, sc0 : col + 2 - c0]
    peak = float(seed_area.max())
    background = float(np.median(window))
    if peak > background:
        sr, sc = np.unravel_index(int(np.argmax(seed_area)), seed_area.shape)
        sr, sc = int(sr) + sr0, int(sc) + sc0
        mask = (window >= background + fraction * (peak - background)).astype(np.uint8)
        _, labels = cv2.connectedComponents(mask, connectivity=8)
        rows, cols = np.nonzero(labels == labels[sr, sc])
        x0, x1 = c0 + cols.min(), c0 + cols.max() + 1.0
        y0, y1 = r0 + rows.min(), r0 + rows.max() + 1.0
    else:  # nothing stands out: a box around the estimated pixel
        x0, x1, y0, y1 = col, col + 1.0, row, row + 1.0
    x0, x1 = _grow(float(x0), float(x1), min_size, float(width))
    y0, y1 = _grow(float(y0), float(y1), min_size, float(height))
    return x0, y0, x1, y1


def silhouette_box(
    gray: np.ndarray,
    row: int,
    col: int,
    *,
    min_size: float,
    fraction: float,
    search_radius: int,
    gap: int = 0,
    sigmas: float = 0.0,
) -> tuple[float, float, float, float]:
    """Box ``(x0, y0, x1, y1)`` of the object's silhouette in the gray frame at ``(row, col)``.

    The CMO passes only features smaller than its element, so on an aircraft
    wider than that (a crossing or close target, tens of pixels) its response,
    and the filter's estimate, sit on a small part (a fin, a wing tip, a wheel)
    and the CMO blob box misses the rest. The silhouette is read from the gray
    levels instead: the background is the median of the outer frame of pixels of
    the window within ``search_radius`` of the estimate; the seed is the pixel of the 3x3
    neighbourhood that departs most from it, whose sign gives the polarity (a
    dark aircraft on bright sky, or a bright one); the silhouette is the
    8-connected region around the seed departing from the background with that
    sign by at least ``fraction`` of the seed's departure and by at least
    ``sigmas`` times the background's noise (1.4826 times the median absolute
    deviation of the outer frame: the silhouette of a dim target must not run
    into the noise around it), where pieces separated
    by up to ``2 gap`` pixels count as connected (parts of an aircraft joined by
    thin, faint structure: wheels and gear legs, fin and fuselage). The box covers it
    (pixel ``(r, c)`` spans ``[c, c + 1] x [r, r + 1]``), grown about its centre to
    at least ``min_size`` and clipped to the image; a window with no departure
    or a seed within the noise gives the ``min_size`` box around the estimate. An
    object larger than the
    window is cut to it, so the box never exceeds ``2 search_radius + 1`` pixels.
    """
    height, width = gray.shape
    r0, r1 = max(row - search_radius, 0), min(row + search_radius + 1, height)
    c0, c1 = max(col - search_radius, 0), min(col + search_radius + 1, width)
    window = gray[r0:r1, c0:c1].astype(np.float32)
    # The background is the median of the window's outer frame of pixels, not of
    # the whole window, which a close aircraft may fill more than half of.
    frame = np.concatenate([window[0], window[-1], window[1:-1, 0], window[1:-1, -1]])
    background = float(np.median(frame))
    noise = robust_sigma(frame - background)
    departure = window - np.float32(background)
    sr0, sc0 = max(row - 1, r0) - r0, max(col - 1, c0) - c0
    seed_area = departure[sr0 : row + 2 - r0, sc0 : col + 2 - c0]
    sr, sc = np.unravel_index(int(np.argmax(np.abs(seed_area))), seed_area.shape)
    sr, sc = int(sr) + sr0, int(sc) + sc0
    peak = float(departure[sr, sc])
    level = max(fraction * abs(peak), sigmas * noise)
    if peak != 0.0 and abs(peak) >= level:
        signed = departure if peak > 0 else -departure
        mask = (signed >= np.float32(level)).astype(np.uint8)
        joined = cv2.dilate(mask, np.ones((2 * gap + 1, 2 * gap + 1), np.uint8)) if gap else mask
        _, labels = cv2.connectedComponents(joined, connectivity=8)
        # The silhouette's own pixels only: the dilation joins, it does not grow.
        rows, cols = np.nonzero((labels == labels[sr, sc]) & (mask > 0))
        x0, x1 = c0 + cols.min(), c0 + cols.max() + 1.0
        y0, y1 = r0 + rows.min(), r0 + rows.max() + 1.0
    else:
        x0, x1, y0, y1 = col, col + 1.0, row, row + 1.0
    x0, x1 = _grow(float(x0), float(x1), min_size, float(width))
    y0, y1 = _grow(float(y0), float(y1), min_size, float(height))
    return x0, y0, x1, y1


def _grow(lo: float, hi: float, size: float, limit: float) -> tuple[float, float]:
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


@dataclass
class _Track:
    id: int
    x: float
    y: float
    frame: int


class TrackAssigner:
    """Stable ids for target estimates, by greedy nearest-neighbour gating.

    Parameters
    ----------
    gate : float
        Largest distance in pixels between an estimate and a track's last
        position for the estimate to continue the track.
    memory : int
        Frames a track survives without an estimate.
    """

    def __init__(self, gate: float, memory: int) -> None:
        self.gate = gate
        self.memory = memory
        self.tracks: list[_Track] = []
        self.next_id = 0

    def assign(self, points: list[tuple[float, float]], frame: int) -> list[int]:
        """Track ids of ``points`` (``(x, y)`` pixels, strongest first) in ``frame``."""
        self.tracks = [t for t in self.tracks if frame - t.frame <= self.memory]
        taken: set[int] = set()
        ids = []
        for x, y in points:
            best, best_d2 = None, self.gate**2
            for track in self.tracks:
                d2 = (track.x - x) ** 2 + (track.y - y) ** 2
                if track.id not in taken and d2 <= best_d2:
                    best, best_d2 = track, d2
            if best is None:
                best = _Track(self.next_id, x, y, frame)
                self.next_id += 1
                self.tracks.append(best)
            best.x, best.y, best.frame = x, y, frame
            taken.add(best.id)
            ids.append(best.id)
        return ids
