"""The HMM filter on the pixel grid: sum-product prediction, update, normalisation.

Lai, Mejias and Ford (2011) write the HMM filter for a target whose
state ``x_k`` is one of the ``N`` pixels as

    alpha_k = N_k B(Y_k) A alpha_{k-1},

where ``alpha_k`` is the vector of state probabilities given the measurements
``Y_1..Y_k``, ``A`` the transition matrix, ``B(Y_k)`` the diagonal matrix of
measurement likelihoods ``b^i = P(Y_k | x_k = i)`` (see `measurement`) and
``N_k = 1 / || B(Y_k) A alpha_{k-1} ||_1`` the normalising constant. Because
``A`` is the same small patch ``T`` at every pixel (see `transitions`), the
product ``A alpha`` is a 2-D convolution with ``T``, one ``cv2.filter2D`` call.

``1 / N_k = sum_i b^i (A alpha_{k-1})^i`` is the predictive likelihood of the
frame (relative to the no-target likelihood when ``b`` is a likelihood ratio), so
``log(1 / N_k)`` accumulated over frames is the log-likelihood ratio of "a target
moving as ``T`` says" against "no target"; `statistic.smooth` turns it into the
paper's test statistic.

Inferred (not in the paper): a small *jump* probability ``rho`` mixes a uniform
distribution into every prediction, ``(1 - rho) A alpha + rho / N``. It is the
standard way to let a target appear anywhere (and a filter that locked onto
noise let go), and it keeps every *prediction* at least ``rho / N``, far above
float32's subnormal range, where arithmetic is slow. The posterior is not
bounded so: a high-SNR likelihood ratio divides the background by a large
total, into subnormals, which `hmm_predict` handles by an exact rescaling.
"""

from __future__ import annotations

import cv2
import numpy as np

from detectors.tbd import reductions
from detectors.tbd.transitions import translate

#: The power of two `hmm_predict` scales its source by: a probability map (at
#: most 1) times it stays far below float32's maximum (3.4e38), and its smallest
#: normal value (1.2e-38; subnormals are set to 0 first) times it, 2.2e-19, stays
#: normal after a product with any transition weight above 1e-19.
SCALE = 2.0**64
_UP = np.float32(SCALE)
_DOWN = np.float32(1.0 / SCALE)
_TINY = np.finfo(np.float32).tiny  # the smallest normal float32, 1.18e-38


def prediction_kernel(patch: np.ndarray) -> np.ndarray:
    """The ``cv2.filter2D`` kernel that applies the transition ``patch``.

    ``filter2D`` computes a correlation, ``dst(x) = sum_u K(u) src(x + u)``; the
    prediction is the convolution ``p(x) = sum_d T(d) alpha(x - d)``, so the
    kernel is the patch flipped in both axes.
    """
    return np.ascontiguousarray(patch[::-1, ::-1], dtype=np.float32)


def hmm_predict(
    prob: np.ndarray, kernel: np.ndarray, jump: float, shift: tuple[int, int] = (0, 0)
) -> np.ndarray:
    """Predicted state probabilities ``(1 - jump) A prob + jump / N``.

    Parameters
    ----------
    prob : (H, W) ndarray of float32
        Current state probabilities (summing to 1).
    kernel : (k, k) ndarray of float32
        `prediction_kernel` of the transition patch.
    jump : float
        Probability of a jump to a uniformly drawn pixel, in ``[0, 1)``.
    shift : (int, int)
        ``(dx, dy)``: the transition first moves the target by this many pixels
        (a fast filter's velocity, `transitions.velocity_filters`), then by the
        patch; probability whose intermediate position lies outside the image is
        lost too.

    Returns
    -------
    (H, W) ndarray of float32
        The prediction. Probability that the patch moves beyond the image is lost
        (the target left the field of view).
    """
    n = prob.size
    source = translate(prob, shift[0], shift[1], 0.0)
    if kernel.size > 1 and np.all(kernel == kernel.flat[0]):
        # A flat patch (the fast filters'): the same sum, computed separably in
        # O(1) per pixel instead of in proportion to the patch's area.
        out = cv2.boxFilter(
            source, cv2.CV_32F, kernel.shape[::-1], normalize=False, borderType=cv2.BORDER_CONSTANT
        )
        out *= np.float32(kernel.flat[0] * (1.0 - jump))
        out += np.float32(jump / n)
        return out
    # Far from a target the posterior can fall into float32's subnormal range
    # (a high-SNR likelihood ratio divides the background by a large total), where
    # arithmetic on them takes a slow microcode path: one such filter2D costs 400x
    # a normal one. So the subnormal inputs are set to 0 (a comparison and a
    # selection, no arithmetic on them), and the rest is scaled by 2**64 (exact: a
    # power of two) so that no product of a small input and a transition weight
    # is subnormal either; the result, at least jump / n, is scaled back exactly.
    # What this drops or rounds differently is below 1e-36, far below half an ulp
    # of the jump term jump / n that every output sums, so the output is the same
    # bits as the plain filter2D's (`tests/detectors/tbd/test_hmm.py` compares
    # the two bit for bit on posteriors full of subnormals).
    normal = np.where(source < _TINY, np.float32(0.0), source)
    normal *= _UP
    out = cv2.filter2D(
        normal,
        cv2.CV_32F,
        kernel * np.float32(1.0 - jump),
        delta=jump / n * SCALE,
        borderType=cv2.BORDER_CONSTANT,
    )
    out *= _DOWN
    return out


def hmm_update(predicted: np.ndarray, likelihood: np.ndarray) -> tuple[np.ndarray, float]:
    """Bayes update and normalisation: ``alpha = N B p`` and ``log(1 / N)``.

    Parameters
    ----------
    predicted : (H, W) ndarray of float32
        Predicted state probabilities ``p``.
    likelihood : (H, W) ndarray of float32
        Measurement likelihoods ``b`` (> 0).

    Returns
    -------
    posterior : (H, W) ndarray of float32
        ``b p / sum(b p)``; the uniform distribution if ``sum(b p)`` is 0.
    log_inverse_norm : float
        ``log(sum(b p)) = log(1 / N_k)`` (``-inf`` if the sum is 0).
    """
    unnormalised = cv2.multiply(predicted, likelihood)
    total = reductions.total(unnormalised)
    if not total > 0.0:
        return np.full_like(predicted, 1.0 / predicted.size), float("-inf")
    # The float32 product ``unnormalised * float32(1 / total)`` computed in float64
    # (exact: 24-bit by 24-bit mantissas fit in 53) and rounded once to float32:
    # the same bits by IEEE 754's correct rounding, but where the background falls
    # into float32's subnormal range the float32 multiply takes a slow microcode
    # path (6x slower over a whole map) and the float64 one does not.
    scale = np.float64(np.float32(1.0 / total))
    posterior = np.multiply(unnormalised, scale, dtype=np.float64).astype(np.float32)
    return posterior, float(np.log(total))


def hmm_step(
    prob: np.ndarray,
    likelihood: np.ndarray,
    kernel: np.ndarray,
    jump: float,
    shift: tuple[int, int] = (0, 0),
) -> tuple[np.ndarray, float]:
    """One frame of the HMM filter: `hmm_predict` then `hmm_update`."""
    return hmm_update(hmm_predict(prob, kernel, jump, shift), likelihood)
