"""Blobs of a difference image: threshold, clean, merge, label.

The change-detection stage shared by `frame-diff` (`detectors.framediff`) and the
frame-difference source of `fusion` (`detectors.fusion.evidence`): the pixels of
``diff`` above a level, an opening that removes isolated noisy pixels, a dilation
by ``merge_px`` that joins the fragments of one object, 8-connected components.
"""

from __future__ import annotations

import cv2
import numpy as np


def changed_components(
    diff: np.ndarray, level: float, open_px: int, merge_px: int
) -> tuple[np.ndarray, np.ndarray]:
    """The connected components of ``diff > level`` and their mean difference.

    Parameters
    ----------
    diff : (H, W) ndarray
        Absolute difference image (uint8 or float).
    level : float
        Pixels strictly above it are changed.
    open_px : int
        Side of the square opening element, px (<= 1: no opening).
    merge_px : int
        Dilation radius, px, of the elliptical element ``2 * merge_px + 1`` wide
        (0: no dilation). The components' boxes then include the growth.

    Returns
    -------
    stats : (count, 5) ndarray of int32
        `cv2.connectedComponentsWithStats`'s rows ``x, y, w, h, area``; row 0 is
        the background. ``count`` is 1 when nothing changed.
    mean : (count,) ndarray of float64
        Mean of ``diff`` over each component's pixels (of the dilated mask).
    """
    mask = (diff > level).astype(np.uint8)
    if open_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((open_px, open_px), np.uint8))
    if merge_px > 0:
        size = 2 * merge_px + 1
        mask = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    sums = np.bincount(labels.ravel(), weights=diff.ravel(), minlength=count)
    return stats, sums / np.maximum(stats[:, cv2.CC_STAT_AREA], 1)
