"""Transition patches of the pixel-state hidden Markov models.

Every pixel is a state of the target's Markov chain. Lai, Mejias and Ford (2011)
restrict the target's motion between frames to a small neighbourhood, so the
transition matrix ``A`` is banded and fully described by a small patch ``T``:
``T[dy + r, dx + r] = P(x_k = x + (dx, dy) | x_{k-1} = x)`` for ``|dx|, |dy| <= r``,
the same at every pixel. Their filter bank runs several HMM filters, each with a
patch that favours one direction of slow image motion, and keeps the one that
explains the data best.

The sector shapes below are *inferred* (the paper shows its patches as figures,
not formulas): filter ``m`` of ``M`` favours the direction
``theta_m = 2 pi m / M`` (``x`` right, ``y`` down, so ``theta = pi/2`` is
downwards); an offset belongs to its sector when its direction lies within
``pi / M`` of ``theta_m`` (boundaries inclusive, so with ``M = 4`` the diagonals
belong to two neighbouring sectors) or when it is zero (a target on a collision
course keeps a constant bearing and hardly moves in the image, so every filter
must allow it to stay). In-sector offsets get weight 1, the others weight
``floor``; both are tapered by ring, ``exp(-c^2 / (2 spread^2))`` with
``c = max(|dx|, |dy|)`` the ring of the patch the move lands in (0 the centre, 1
the 8 neighbours, 2 the next 16), when ``spread > 0``, so that slow motions are
favoured over the largest ones the patch allows; the patch is normalised to sum
to 1. Tapering by ring rather than by Euclidean length keeps the number of
distinct values small (five for a 5x5 sector patch), which is what the Viterbi
filter's max-product prediction costs (see `viterbi`).
"""

from __future__ import annotations

import math

import numpy as np


def sector_patch(
    radius: int, direction: float, half_width: float, floor: float, spread: float = 0.0
) -> np.ndarray:
    """Transition patch favouring the image motions within a direction sector.

    Parameters
    ----------
    radius : int
        Largest motion per frame in pixels along ``x`` and ``y``: the patch is
        ``(2 radius + 1)`` square.
    direction : float
        Centre of the sector in radians (0 = ``+x`` right, ``pi/2`` = ``+y`` down).
    half_width : float
        Half the sector's opening angle in radians, in ``(0, pi]``.
    floor : float
        Weight of the out-of-sector offsets relative to the in-sector ones, in
        ``[0, 1]`` (1 gives a uniform patch).
    spread : float
        Standard deviation in pixels of the Gaussian taper of the weights by the
        ring ``max(|dx|, |dy|)`` of the move; 0 (default) disables it.

    Returns
    -------
    (2 radius + 1, 2 radius + 1) ndarray of float32
        ``T[dy + radius, dx + radius]``: probability of moving by ``(dx, dy)``;
        sums to 1.

    Raises
    ------
    ValueError
        Naming the argument that is out of range.

    Examples
    --------
    Rightwards, 45 degrees either side: stay, or move right or diagonally right
    (a move on the sector's edge counts as inside):

    >>> sector_patch(1, 0.0, math.pi / 4, 0.0) * 4
    array([[0., 0., 1.],
           [0., 1., 1.],
           [0., 0., 1.]], dtype=float32)
    """
    if not isinstance(radius, int) or radius < 1:
        raise ValueError(f"radius must be an integer >= 1, got {radius!r}")
    if not 0 < half_width <= math.pi:
        raise ValueError(f"half_width must be in (0, pi], got {half_width!r}")
    if not 0 <= floor <= 1:
        raise ValueError(f"floor must be in [0, 1], got {floor!r}")
    if not spread >= 0:
        raise ValueError(f"spread must be >= 0, got {spread!r}")
    offsets = np.arange(-radius, radius + 1, dtype=np.float64)
    dx, dy = np.meshgrid(offsets, offsets)
    angle = np.arctan2(dy, dx) - direction
    # Angular distance to the sector centre, wrapped to [0, pi].
    distance = np.abs(np.angle(np.exp(1j * angle)))
    inside = (distance <= half_width + 1e-9) | ((dx == 0) & (dy == 0))
    weights = np.where(inside, 1.0, floor)
    if spread > 0:
        ring = np.maximum(np.abs(dx), np.abs(dy))
        weights = weights * np.exp(-(ring**2) / (2.0 * spread**2))
    return (weights / weights.sum()).astype(np.float32)


def filter_bank_patches(
    n_filters: int, radius: int, floor: float, spread: float = 0.0
) -> tuple[np.ndarray, ...]:
    """The ``n_filters`` sector patches of the bank, sectors tiling the circle.

    Filter ``m`` favours the direction ``2 pi m / n_filters`` with a half-width
    of ``pi / n_filters``; ``n_filters = 1`` gives a single patch that allows
    every direction equally (a random walk).

    Parameters
    ----------
    n_filters : int
        Number of filters, >= 1.
    radius : int
        Patch radius in pixels (see `sector_patch`).
    floor : float
        Relative weight of the out-of-sector offsets (see `sector_patch`).
    spread : float
        Gaussian taper of the weights in pixels, 0 for none (see `sector_patch`).

    Returns
    -------
    tuple of (2 radius + 1, 2 radius + 1) ndarray of float32
    """
    if not isinstance(n_filters, int) or n_filters < 1:
        raise ValueError(f"n_filters must be an integer >= 1, got {n_filters!r}")
    half_width = math.pi / n_filters
    return tuple(
        sector_patch(radius, 2 * math.pi * m / n_filters, half_width, floor, spread)
        for m in range(n_filters)
    )


def velocity_filters(
    n_filters: int, speed: float, radius: int
) -> tuple[tuple[tuple[int, int], np.ndarray], ...]:
    """Transitions of the fast-motion filters: a shift by a velocity, then a flat patch.

    The sector patches allow at most ``radius`` px of motion per frame, the slow
    image motion of a target on a collision course. A target that crosses the
    view moves faster (3 to 20 px/frame in the simulator's crossing encounter).
    A patch large enough for that would cost in proportion to its area, so the
    fast filters (*inferred*, an extension of the paper's bank of direction
    filters to velocity hypotheses, as in velocity-matched track-before-detect)
    split the transition in two: a translation by the filter's integer velocity
    ``(round(speed cos theta_m), round(speed sin theta_m))``,
    ``theta_m = 2 pi m / n_filters``, which costs one array copy, then a flat
    ``(2 radius + 1)`` square patch for the uncertainty about it, which OpenCV
    applies separably (`cv2.boxFilter`, and `cv2.dilate` with a rectangle).

    Parameters
    ----------
    n_filters : int
        Number of velocity directions, >= 1.
    speed : float
        Image speed of every filter's velocity, px/frame, > 0.
    radius : int
        Half-size of the flat patch, px, >= 0.

    Returns
    -------
    tuple of ((dx, dy), patch)
        The shift in pixels (``x`` right, ``y`` down) and the
        ``(2 radius + 1)`` square patch (uniform, summing to 1) of each filter.

    Examples
    --------
    >>> [shift for shift, _ in velocity_filters(4, 6.0, 2)]
    [(6, 0), (0, 6), (-6, 0), (0, -6)]
    """
    if not isinstance(n_filters, int) or n_filters < 1:
        raise ValueError(f"n_filters must be an integer >= 1, got {n_filters!r}")
    if not speed > 0:
        raise ValueError(f"speed must be > 0, got {speed!r}")
    if not isinstance(radius, int) or radius < 0:
        raise ValueError(f"radius must be an integer >= 0, got {radius!r}")
    side = 2 * radius + 1
    patch = np.full((side, side), 1.0 / side**2, np.float32)
    out = []
    for m in range(n_filters):
        theta = 2 * math.pi * m / n_filters
        shift = (round(speed * math.cos(theta)), round(speed * math.sin(theta)))
        out.append((shift, patch.copy()))
    return tuple(out)


def translate(values: np.ndarray, dx: int, dy: int, fill: float) -> np.ndarray:
    """``values`` moved by ``(dx, dy)`` pixels (``x`` right, ``y`` down).

    ``out[y, x] = values[y - dy, x - dx]``; pixels with no source get ``fill``
    (0 for probabilities: what moves out of the image is lost; ``-inf`` for log
    scores). Returns ``values`` itself for a zero shift.
    """
    if dx == 0 and dy == 0:
        return values
    height, width = values.shape
    out = np.full_like(values, fill)
    if abs(dx) >= width or abs(dy) >= height:
        return out
    out[max(dy, 0) : height + min(dy, 0), max(dx, 0) : width + min(dx, 0)] = values[
        max(-dy, 0) : height + min(-dy, 0), max(-dx, 0) : width + min(-dx, 0)
    ]
    return out
