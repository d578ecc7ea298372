"""The measurement model: the CMO response of a frame and the likelihood it gives.

Pre-filter (Lai, Mejias and Ford 2011): the close-minus-open (CMO)
morphological filter, ``close(I) - open(I)``, large on features smaller than the
structuring element of either polarity and zero on large uniform regions. The
QUT variant takes the pixel-wise minimum of a horizontal and a vertical line CMO
(``1 x L`` and ``L x 1``), which also suppresses long edges such as the horizon
(`detectors.morphology.close_minus_open_lines`); the alternative is one square
``L x L`` element. The response is scaled to [0, 1] by a fixed 1/255 so that a
target's measurement is comparable frame to frame.

Likelihood. The paper feeds the CMO output to the HMM filter as the measurement
probability of each pixel, ``b^i ~ Y_k^i``. Two models are offered, both
normalised to mean 1 over the frame:

``"gaussian"`` (default)
    A stated model: a target adds ``snr`` noise standard deviations to the
    response, so the likelihood ratio of "target at pixel i" to "no target" is,
    for Gaussian noise, ``exp(snr z^i - snr^2 / 2)`` with
    ``z = (y - mean(y)) / std(y)`` the frame's standard score. The CMO response
    of noise is not Gaussian (it is non-negative and skewed), so instead of the
    Gaussian constant ``exp(-snr^2 / 2)`` the ratio is divided by its frame
    mean, ``b = exp(snr z) / mean(exp(snr z))``, with ``z`` clipped at ``z_max``
    against outliers. Per-frame standardisation makes the filter independent of
    the noise level and the scene's contrast. *Inferred* (tuned on the
    simulator, see ``README.md``): the mean may be taken with ``z`` clipped at a
    lower ``z_norm``, ``b = exp(snr z) / mean(exp(snr min(z, z_norm)))``. An
    aircraft of tens of sigma needs a high ``z_max`` (20 in the detectors) to
    score above clutter that reaches 6 sigma too; the plain mean would then be
    dominated by the aircraft's own pixels and divide its likelihood down, the
    clipped one is the scale of the noise and clutter. On featureless noise
    ``z`` rarely exceeds 6 and both are the same. The log-mean-exp is computed
    shifted by its maximum, so ``exp`` cannot overflow float32.

``"ratio"``
    ``b^i = (y^i + epsilon) / (mean(y) + epsilon)``: the CMO response itself,
    as in the paper, divided by its frame mean. A constant per frame does not
    change the filter's probabilities, only its normalising constant; ``epsilon``
    keeps pixels with a zero response (common in uint8 data) from ruling the
    target out for good. It is the weaker model: noise pixels often reach 3 to
    4 times the mean response, so a dim target barely stands out per frame.

The normalisation by a frame mean is *inferred* (the paper does not state one): with
it ``log(1 / N_k)`` is about 0 on a diffuse prediction and negative on noise
whatever the noise level, so one threshold carries over between cameras and
scenes (a constant-false-alarm-rate normalisation).
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

from detectors.morphology import (
    close_minus_open,
    close_minus_open_lines,
    normalise_unit,
    structuring_element,
)
from detectors.tbd import reductions

CmoKind = Literal["lines", "square"]
Model = Literal["gaussian", "ratio"]
CMO_KINDS: tuple[str, ...] = ("lines", "square")
MODELS: tuple[str, ...] = ("gaussian", "ratio")


def cmo_response(gray: np.ndarray, kind: CmoKind = "lines", length: int = 5) -> np.ndarray:
    """The CMO pre-filter, scaled to [0, 1].

    Parameters
    ----------
    gray : (H, W) ndarray of uint8
        Gray frame.
    kind : {"lines", "square"}
        ``"lines"``: minimum of the ``length x 1`` and ``1 x length`` CMOs (QUT);
        ``"square"``: one ``length x length`` element.
    length : int
        Element size in pixels, >= 2 (features narrower than it pass).

    Returns
    -------
    (H, W) ndarray of float32
        The response in [0, 1] (gray levels / 255).
    """
    if kind == "lines":
        response = close_minus_open_lines(gray, length)
    elif kind == "square":
        response = close_minus_open(gray, structuring_element("rect", length))
    else:
        raise ValueError(f"CMO kind {kind!r} is not one of {', '.join(CMO_KINDS)}")
    return normalise_unit(response)


#: Default of ``z_max``: the detectors' (`detectors.tbd.detectors`), high enough
#: that a bright aircraft tens of sigma above the noise is not clipped.
Z_MAX = 20.0


def likelihood(
    response: np.ndarray,
    model: Model = "gaussian",
    *,
    epsilon: float = 1.0 / 255.0,
    snr: float = 2.0,
    z_max: float = Z_MAX,
    z_norm: float | None = None,
) -> np.ndarray:
    """Measurement likelihoods ``b`` of every pixel from the CMO response.

    Parameters
    ----------
    response : (H, W) ndarray of float32
        `cmo_response` output, in [0, 1].
    model : {"gaussian", "ratio"}
        See the module docstring.
    epsilon : float
        ``"ratio"``: added to every response, > 0 (one gray level by default).
    snr : float
        ``"gaussian"``: the target's assumed response in noise standard deviations.
    z_max : float
        ``"gaussian"``: largest standardised response used (default `Z_MAX`, 20, the
        detectors').
    z_norm : float, optional
        ``"gaussian"``: the normalising mean is taken with ``z`` clipped here
        instead (at ``z_max`` by default), so that a bright target's own pixels
        do not set the scale it is judged on (see the module docstring).

    Returns
    -------
    (H, W) ndarray of float32
        ``b > 0``; mean 1 over the frame when ``z_norm`` is ``z_max`` (or
        above the largest ``z``), else mean 1 with every ``z`` clipped at ``z_norm``.
    """
    if model == "ratio":
        mean = reductions.mean(response)
        scale = np.float32(1.0 / (mean + epsilon))
        out = response + np.float32(epsilon)
        out *= scale
        return out
    if model == "gaussian":
        log_b = _gaussian_log_ratio(response, snr, z_max, z_norm)
        return cv2.exp(log_b)
    raise ValueError(f"measurement model {model!r} is not one of {', '.join(MODELS)}")


def log_likelihood(
    response: np.ndarray,
    model: Model = "gaussian",
    *,
    epsilon: float = 1.0 / 255.0,
    snr: float = 2.0,
    z_max: float = Z_MAX,
    z_norm: float | None = None,
) -> np.ndarray:
    """``log b`` of `likelihood` (same arguments), computed directly for ``"gaussian"``."""
    if model == "gaussian":
        return _gaussian_log_ratio(response, snr, z_max, z_norm)
    return cv2.log(likelihood(response, model, epsilon=epsilon))


def _gaussian_log_ratio(
    response: np.ndarray, snr: float, z_max: float, z_norm: float | None = None
) -> np.ndarray:
    """``snr z - log(mean(exp(snr min(z, z_norm))))`` with ``z`` the standard score
    clipped at ``z_max`` (``z_norm`` defaults to ``z_max``)."""
    mean, std = reductions.mean_std(response)
    if std <= 0:  # a constant frame says nothing either way
        return np.zeros_like(response)
    z = (response - np.float32(mean)) * np.float32(snr / std)
    np.minimum(z, np.float32(snr * z_max), out=z)
    # log mean exp(.), shifted by the maximum so that exp does not overflow float32
    # (e^88) however bright a target is: after the shift every term is at most 1.
    if z_norm is None or z_norm >= z_max:
        top = float(z.max())
        z -= np.float32(top)
        z -= np.float32(np.log(reductions.mean(cv2.exp(z))))
        return z
    clipped = np.minimum(z, np.float32(snr * z_norm))
    top = float(clipped.max())
    clipped -= np.float32(top)
    z -= np.float32(top + np.log(reductions.mean(cv2.exp(clipped))))
    return z
