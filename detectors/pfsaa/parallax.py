"""Rejection of candidates that the local background motion explains (parallax).

Stage 1b of `pf-saa` (see ``README.md`` beside this file). The background
homography is exact only for a plane (the sea, far terrain) or for a rotating
camera. Everything off that plane moves differently: clouds of the layer above the
flight level, cloud sprites at their own depth, mountains rising above the
horizon, the slopes of a valley. Their textured edges leave residue in the
registered difference, and the residue returns frame after frame at a consistent
place, which the particle filter cannot tell from an aircraft.

What tells them apart is the neighbourhood. Residue from parallax moves *with* the
background around it: the local background motion, estimated from a ring of pixels
around the candidate, explains it. An aircraft moves against its background (or
has none: clear sky). So for every candidate, the residual translation ``d`` of
the ring (the local motion left after the global homography) is estimated by
Lucas-Kanade over the ring's pixels (Lucas & Kanade 1981; Baker & Matthews 2004,
the forward-additive algorithm, translation model). Directions in which the ring
has no texture are not estimated (their component of ``d`` is zero: the
aperture problem, solved in the eigenbasis of the structure tensor). When
``|d|`` is at least `ParallaxParams.min_shift_px` and shifting the registered
previous frame by ``d`` removes most of the candidate's changed pixels, the
candidate is parallax and is dropped.

This is a local version of the below-horizon registration of the paper's
description: the registration model is trusted only where the image agrees with
it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from detectors.pfsaa.candidates import Candidates
from plumbing.params import param, search, validate


@dataclass(frozen=True)
class ParallaxParams:
    """Parameters of the parallax test.

    Attributes
    ----------
    parallax_test : bool
        Apply the test. True: without it, cloud residue on the simulator's cloudy
        ocean made 23,462 of the 24,053 false positives of the seed-1 grid
        (README, "Measured").
    ring_px : int
        Width (px) of the ring around a candidate's box from which the local
        background motion is estimated. 12: wider than the Lucas-Kanade basin of
        a blurred edge (a few px) and than the residual shifts it must measure
        (up to `max_shift_px`), small enough that the motion is uniform across it
        (the cloud layer's residual flow changes by ~0.2 px over 12 px).
    gap_px : int
        Gap (px) between the box and the ring, so that the object's own edges,
        which the difference box can miss by a pixel or two, do not enter the
        ring. 3.
    min_texture : float
        Smallest eigenvalue of the ring's structure tensor, per ring pixel, in
        (gray levels per px)^2, for a direction to be estimated. 0.5: about three
        times what sensor noise of 1.5 gray levels gives after the 1-px blur, so a
        smooth sky never yields a motion estimate.
    min_shift_px : float
        Smallest local residual motion (px per frame) that counts as parallax.
        0.5: below it the registration residue is under the blur and the
        threshold's reach, and a target on a collision course, which only grows
        (0.1-0.3 px per frame at its edges), is not mistaken for its own
        background.
    max_shift_px : float
        The estimate is clipped to this (px): beyond it the linearisation of
        Lucas-Kanade fails, and such residue is a failed registration rather than
        parallax. 4.
    explained_fraction : float
        The candidate is parallax when, after shifting the registered previous
        frame by the local motion, at most this fraction of its changed pixels
        still exceed the threshold. 0.3: an aircraft moving against its
        background keeps most of its difference; residue explained by the
        background loses nearly all of it (sensor noise and the motion's
        variation across the ring leave the rest).
    iterations : int
        Lucas-Kanade iterations. 4: the estimate of a translation of a few px
        converges in two or three.
    max_tested : int
        At most this many candidates (the strongest) are tested per frame, before
        `CandidateParams.max_candidates` of the survivors go to the filter. 40:
        residue may outnumber the filter's budget, and an aircraft must not be
        crowded out by clutter that the test would have removed; about 0.1 ms
        per candidate.
    """

    parallax_test: bool = True
    ring_px: int = param(12, integer=True, ge=2)
    gap_px: int = param(3, integer=True, ge=0)
    min_texture: float = param(0.5, gt=0)
    min_shift_px: float = param(0.5, ge=0)
    max_shift_px: float = param(4.0, ge=0)
    explained_fraction: float = param(0.3, ge=0, lt=1, search=search(0.1, 0.6))
    iterations: int = param(4, integer=True, ge=1)
    max_tested: int = param(40, integer=True, ge=1)

    def __post_init__(self) -> None:
        validate(
            self,
            [("max_shift_px", lambda: self.max_shift_px > self.min_shift_px, "> min_shift_px")],
        )


@dataclass(frozen=True)
class ParallaxResult:
    """Outcome of the parallax test for ``M`` candidates.

    Attributes
    ----------
    shift : (M, 2) ndarray
        Local residual background motion ``(dx, dy)`` (px per frame) around each
        candidate; 0 in directions without texture.
    remaining : (M,) ndarray
        Fraction of each candidate's changed pixels still above the threshold
        after compensating ``shift`` (1 where nothing was compensated).
    parallax : (M,) ndarray of bool
        Candidates explained by the local background motion.
    """

    shift: np.ndarray
    remaining: np.ndarray
    parallax: np.ndarray


def _sample(image: np.ndarray, x0: int, y0: int, x1: int, y1: int, d: np.ndarray) -> np.ndarray:
    """``image(x + d)`` for the pixels ``[x0, x1) x [y0, y1)`` (bilinear, border
    replicated), as float32."""
    centre = (0.5 * (x0 + x1 - 1) + d[0], 0.5 * (y0 + y1 - 1) + d[1])
    return cv2.getRectSubPix(image, (x1 - x0, y1 - y0), centre, patchType=cv2.CV_32F)


def ring_shift(
    gx: np.ndarray,
    gy: np.ndarray,
    template: np.ndarray,
    current: np.ndarray,
    window: tuple[int, int, int, int],
    ring: np.ndarray,
    params: ParallaxParams,
) -> np.ndarray:
    """Translation ``d`` with ``current(x) ~ previous(x - d)`` over a ring of pixels.

    Lucas-Kanade with a translation model and the previous frame as the template
    (Lucas & Kanade 1981; Baker & Matthews 2004, section 2): the template's
    gradient ``g`` and ``A = sum g g^T`` over the ring are computed once, and each
    iteration solves ``A delta = -sum g (current(x + d) - previous(x))``. ``A`` is
    inverted in its eigenbasis, only along eigenvectors whose eigenvalue is at
    least ``min_texture`` per ring pixel: the other components stay 0 (no texture,
    no evidence: the aperture problem).

    Parameters
    ----------
    gx, gy : (h, w) ndarray of float32
        Gradient (gray levels per px) of the previous patch over ``window``.
    template : (h, w) ndarray of float32
        The registered previous frame over ``window``.
    current : (H, W) ndarray of float32
        The whole current frame (sampled at sub-pixel offsets).
    window : (x0, y0, x1, y1) of int
        The patch, in pixel indices of ``current``.
    ring : (h, w) ndarray of float32
        1 on the pixels that estimate the motion, 0 elsewhere.
    params : ParallaxParams

    Returns
    -------
    (2,) ndarray
        ``(dx, dy)`` px, clipped to a norm of ``max_shift_px``.
    """
    d = np.zeros(2)
    n = float(ring.sum())
    if n <= 0:
        return d
    gx, gy = gx * ring, gy * ring
    a, b, c = float((gx * gx).sum()), float((gx * gy).sum()), float((gy * gy).sum())
    # Eigen-decomposition of the symmetric 2x2 structure tensor in closed form.
    mean, half = 0.5 * (a + c), math.hypot(0.5 * (a - c), b)
    values = np.array([mean - half, mean + half])
    textured = values >= params.min_texture * n
    if not textured.any():
        return d
    angle = 0.5 * math.atan2(2.0 * b, a - c)  # direction of the larger eigenvalue
    major = np.array([math.cos(angle), math.sin(angle)])
    vectors = np.column_stack([[-major[1], major[0]], major])  # columns: minor, major
    # Pseudo-inverse restricted to the textured directions.
    scale = np.where(textured, 1.0 / np.where(textured, values, 1.0), 0.0)
    inverse = (vectors * scale) @ vectors.T
    for _ in range(params.iterations):
        r = _sample(current, *window, d) - template
        delta = -(inverse @ np.array([float((gx * r).sum()), float((gy * r).sum())]))
        d = d + delta
        norm = math.hypot(d[0], d[1])
        if norm > params.max_shift_px:
            d *= params.max_shift_px / norm
        if math.hypot(delta[0], delta[1]) < 0.01:
            break
    return d


def explained_by_parallax(
    warped_previous: np.ndarray,
    current: np.ndarray,
    candidates: Candidates,
    threshold: float,
    params: ParallaxParams = ParallaxParams(),
) -> ParallaxResult:
    """Which candidates the local background motion explains.

    Parameters
    ----------
    warped_previous : (H, W) ndarray of uint8
        The previous (pre-filtered) gray frame warped onto the current one by the
        background homography.
    current : (H, W) ndarray of uint8
        The current (pre-filtered) gray frame.
    candidates : Candidates
        The frame's candidates (boxes in project pixel coordinates, pixel edges).
    threshold : float
        The frame's difference threshold (gray levels) that made the candidates.
    params : ParallaxParams

    Returns
    -------
    ParallaxResult
    """
    if warped_previous.shape != current.shape or current.ndim != 2:
        raise ValueError(
            f"explained_by_parallax: expected two (H, W) images of one shape, got "
            f"{warped_previous.shape} and {current.shape}"
        )
    m = len(candidates)
    shift = np.zeros((m, 2))
    remaining = np.ones(m)
    parallax = np.zeros(m, bool)
    if m == 0:
        return ParallaxResult(shift, remaining, parallax)
    height, width = current.shape
    previous = warped_previous.astype(np.float32)
    now = current.astype(np.float32)
    pad = params.gap_px + params.ring_px
    # Every candidate's box grown by the gap, in pixel indices: no ring uses them, so
    # that an object's other fragments (its leading and trailing edges, say) never
    # measure the motion of "its background".
    boxes = candidates.boxes
    blocked = np.column_stack(
        [
            np.floor(boxes[:, 0]) - params.gap_px,
            np.floor(boxes[:, 1]) - params.gap_px,
            np.ceil(boxes[:, 2]) + params.gap_px,
            np.ceil(boxes[:, 3]) + params.gap_px,
        ]
    ).astype(np.int64)
    for i, (x0, y0, x1, y1) in enumerate(boxes):
        bx0, by0 = math.floor(x0), math.floor(y0)
        bx1, by1 = math.ceil(x1), math.ceil(y1)
        wx0, wy0 = max(bx0 - pad, 0), max(by0 - pad, 0)
        wx1, wy1 = min(bx1 + pad, width), min(by1 + pad, height)
        ring = np.ones((wy1 - wy0, wx1 - wx0), np.float32)
        near = np.flatnonzero(
            (blocked[:, 0] < wx1)
            & (blocked[:, 2] > wx0)
            & (blocked[:, 1] < wy1)
            & (blocked[:, 3] > wy0)
        )
        for u0, v0, u1, v1 in blocked[near]:  # this candidate's own box among them
            ring[max(v0 - wy0, 0) : max(v1 - wy0, 0), max(u0 - wx0, 0) : max(u1 - wx0, 0)] = 0
        # Gradients from a patch one pixel larger, so that they are central differences
        # everywhere in the window.
        gx0, gy0 = max(wx0 - 1, 0), max(wy0 - 1, 0)
        big = previous[gy0 : min(wy1 + 1, height), gx0 : min(wx1 + 1, width)]
        crop = (slice(wy0 - gy0, wy0 - gy0 + wy1 - wy0), slice(wx0 - gx0, wx0 - gx0 + wx1 - wx0))
        gx = cv2.Sobel(big, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)[crop]
        gy = cv2.Sobel(big, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)[crop]
        template = previous[wy0:wy1, wx0:wx1]
        d = ring_shift(gx, gy, template, now, (wx0, wy0, wx1, wy1), ring, params)
        shift[i] = d
        if math.hypot(d[0], d[1]) < params.min_shift_px:
            continue
        box_now = now[by0:by1, bx0:bx1]
        before = np.abs(box_now - previous[by0:by1, bx0:bx1]) > threshold
        n_before = int(np.count_nonzero(before))
        if n_before == 0:
            continue
        # previous(x - d) over the box.
        moved = _sample(previous, bx0, by0, bx1, by1, -d)
        after = np.abs(box_now - moved) > threshold
        remaining[i] = np.count_nonzero(after) / n_before
        parallax[i] = remaining[i] <= params.explained_fraction
    return ParallaxResult(shift, remaining, parallax)
