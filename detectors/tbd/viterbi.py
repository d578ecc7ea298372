"""The Viterbi (max-product) filter on the pixel grid, in the log domain.

Lai, Mejias and Ford (2011) compare the HMM filter with a Viterbi-based
filter: the sum over predecessor states is replaced by a maximum,

    delta_k^i = N_k b^i max_j (A^{ij} delta_{k-1}^j),

so ``delta_k^i`` scores the single best state path that ends in pixel ``i``
(Barniv's dynamic-programming track-before-detect is the same recursion). In the
log domain, ``L = log delta``, the prediction
``max_j (log A^{ij} + L^j) = max_d (log T(d) + L(x - d))`` is a grayscale
dilation of ``L`` by the *non-flat* structuring element ``log T``.

OpenCV's ``dilate`` is flat (it takes a max over a binary mask), so
`max_product_predict` splits the patch by value: for each distinct value ``v``
of ``T`` the maximum over the offsets with ``T(d) = v`` is one flat dilation with
that mask, and the prediction is the maximum over the groups of
``dilate(L, mask_v) + log v``. This is exact, and a sector patch has only two
values (in-sector and floor), so it costs two dilations instead of the 25
shifted copies a 5x5 patch needs done offset by offset (``method="shifts"``, kept
for comparison, as is ``scipy.ndimage.grey_dilation``, ``method="scipy"``);
``python -m experiments bench tbd`` measures the three.

Normalisation (inferred: the paper does not spell out its ``N_k`` for the
Viterbi filter): ``N_k = 1 / max_i (...)``, which keeps ``max L = 0`` and makes
``log(1 / N_k)`` the increment of the best path's log score, so that, summed over
frames, it is the score of the best track: the dynamic-programming detection
statistic. A uniform jump of probability ``rho`` (as in `hmm`) enters the
max-product as ``max(., log(rho / N))`` (the maximum of the two terms of the
mixture, a lower bound of their sum within a factor 2), which also keeps ``L``
finite.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
from scipy import ndimage

from detectors.tbd.transitions import translate

Method = Literal["grouped", "shifts", "scipy"]
METHODS: tuple[str, ...] = ("grouped", "shifts", "scipy")


def log_patch(patch: np.ndarray, jump: float = 0.0) -> np.ndarray:
    """``log((1 - jump) T)`` as float32, ``-inf`` where ``T`` is 0."""
    with np.errstate(divide="ignore"):
        return np.log(patch.astype(np.float64) * (1.0 - jump)).astype(np.float32)


def grouped_masks(log_t: np.ndarray) -> tuple[tuple[np.ndarray, np.float32], ...]:
    """The flat dilation masks of `max_product_predict`'s grouped method.

    Parameters
    ----------
    log_t : (k, k) ndarray of float32
        Log transition patch (``-inf`` for impossible moves), ``k`` odd.

    Returns
    -------
    tuple of (mask, value)
        One ``(k, k)`` uint8 mask per distinct finite value of ``log_t``, already
        flipped for ``cv2.dilate`` (which, like ``filter2D``, correlates:
        ``dst(x) = max_{u in mask} src(x + u)``, while the prediction needs
        ``L(x - d)``).
    """
    flipped = log_t[::-1, ::-1]
    values = np.unique(flipped[np.isfinite(flipped)])
    return tuple(
        (np.ascontiguousarray(flipped == v).astype(np.uint8), np.float32(v)) for v in values
    )


def max_product_predict(
    log_delta: np.ndarray,
    log_t: np.ndarray,
    method: Method = "grouped",
    masks: tuple[tuple[np.ndarray, np.float32], ...] | None = None,
    shift: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """``max_d (log_t(d) + log_delta(x - s - d))``: the non-flat grayscale dilation.

    Parameters
    ----------
    log_delta : (H, W) ndarray of float32
        Log scores, finite.
    log_t : (k, k) ndarray of float32
        Log transition patch, ``k = 2 r + 1`` odd, ``log_t[dy + r, dx + r]``.
    method : {"grouped", "shifts", "scipy"}
        How to compute it (same result; see the module docstring).
    masks : optional
        `grouped_masks` of ``log_t``, to avoid recomputing them every frame.
    shift : (int, int)
        ``s = (dx, dy)``: the transition first moves the target by this many
        pixels (a fast filter's velocity, `transitions.velocity_filters`); 0 for
        the sector filters.

    Returns
    -------
    (H, W) ndarray of float32
        Pixels outside the image take no part (they are ``-inf``).
    """
    log_delta = translate(log_delta, shift[0], shift[1], -np.inf)
    k = log_t.shape[0]
    if log_t.shape != (k, k) or k % 2 != 1:
        raise ValueError(f"log_t must be square with an odd side, got shape {log_t.shape}")
    if method == "grouped":
        if masks is None:
            masks = grouped_masks(log_t)
        out = None
        for mask, value in masks:
            # A border of -inf leaves outside pixels out of the max (the default,
            # -FLT_MAX, would also do but for a window of -inf only: a shifted map).
            shifted = cv2.dilate(
                log_delta, mask, borderType=cv2.BORDER_CONSTANT, borderValue=float("-inf")
            )
            shifted += value
            out = shifted if out is None else np.maximum(out, shifted, out=out)
        if out is None:
            raise ValueError("log_t has no finite entry: no move is possible")
        return out
    if method == "shifts":
        r = k // 2
        height, width = log_delta.shape
        padded = cv2.copyMakeBorder(log_delta, r, r, r, r, cv2.BORDER_CONSTANT, value=float("-inf"))
        out = np.full_like(log_delta, -np.inf)
        scratch = np.empty_like(log_delta)
        for (iy, ix), value in np.ndenumerate(log_t):
            if np.isfinite(value):
                dy, dx = iy - r, ix - r
                view = padded[r - dy : r - dy + height, r - dx : r - dx + width]
                np.add(view, value, out=scratch)
                np.maximum(out, scratch, out=out)
        return out
    if method == "scipy":
        # grey_dilation(f, structure=s)(x) = max_u (f(x - u) + s(u)) with u relative to
        # the centre: the same orientation as the prediction, so no flip.
        footprint = np.isfinite(log_t)
        return ndimage.grey_dilation(
            log_delta,
            footprint=footprint,
            structure=np.where(footprint, log_t, 0.0).astype(np.float32),
            mode="constant",
            cval=-np.inf,
        )
    raise ValueError(f"method {method!r} is not one of {', '.join(METHODS)}")


def viterbi_update(
    predicted: np.ndarray, log_likelihood: np.ndarray, log_floor: float
) -> tuple[np.ndarray, float]:
    """Update and max-normalisation in the log domain.

    Parameters
    ----------
    predicted : (H, W) ndarray of float32
        `max_product_predict` output.
    log_likelihood : (H, W) ndarray of float32
        ``log b``.
    log_floor : float
        ``log(rho / N)``: the jump term; every predicted score is raised to it.

    Returns
    -------
    log_delta : (H, W) ndarray of float32
        ``log b + max(predicted, log_floor) - c`` with ``c`` its maximum, so the
        best score is 0.
    log_inverse_norm : float
        ``c = log(1 / N_k)``.
    """
    scores = np.maximum(predicted, np.float32(log_floor), out=predicted)
    scores += log_likelihood
    best = float(scores.max())
    scores -= np.float32(best)
    return scores, best


def viterbi_step(
    log_delta: np.ndarray,
    log_likelihood: np.ndarray,
    log_t: np.ndarray,
    log_floor: float,
    method: Method = "grouped",
    masks: tuple[tuple[np.ndarray, np.float32], ...] | None = None,
    shift: tuple[int, int] = (0, 0),
) -> tuple[np.ndarray, float]:
    """One frame of the Viterbi filter: `max_product_predict` then `viterbi_update`."""
    predicted = max_product_predict(log_delta, log_t, method, masks, shift)
    return viterbi_update(predicted, log_likelihood, log_floor)
