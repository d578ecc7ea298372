"""The camera's sensor: optics blur, read and shot noise, quantisation, JPEG, jitter.

All applied after the scene (quantised to 8 bits first: the blur and the noise
then work on integers, which is cheaper and changes the result by less than the
rounding) and all seeded: each frame's noise comes from its own
generator, seeded by the sequence's sensor seed and the frame index, so any frame
renders alone to the same bytes as in a full pass.

Noise model: per pixel, Gaussian-like with variance ``read_noise^2 + shot_noise
* signal`` (gray levels, signal = the pixel's luma), the usual photon-transfer
model of a CMOS sensor. The same sample is added to the three channels: noise of
luminance only, which is what detectors see after their gray conversion; the
chroma noise of a Bayer sensor (largely correlated between channels after
demosaicing) is not modelled. The samples are Irwin-Hall sums of four uniform
bytes, rescaled to zero mean and unit variance: exact first two moments, tails
cut at 3.5 sigma, at a third of the cost of ``Generator.standard_normal``
(noise would otherwise be the largest single cost of a frame).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from datasets.sim.params import SensorParams

#: Mean and standard deviation of the sum of four uniform bytes.
_IH_MEAN = 4 * 127.5
_IH_STD = math.sqrt(4 * (256**2 - 1) / 12.0)


def unit_noise(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Approximately standard-normal float32 samples (see the module docstring)."""
    n = int(np.prod(shape))
    if n == 0:  # rng.bytes(0) still draws one word: keep the generator's state
        rng.bytes(0)
        return np.zeros(shape, np.float32)
    # The bytes of ``rng.bytes(4 n)`` (which numpy defines as these uint32
    # draws, little-endian) without its two copies (to bytes, then sliced);
    # test_fast_paths checks they are the same.
    words = rng.integers(0, 4294967296, size=n, dtype=np.uint32)
    raw = words.astype("<u4", copy=False).view(np.uint8).reshape(4, n)
    total = np.add(raw[0], raw[1], dtype=np.uint16)
    total += raw[2]
    total += raw[3]
    out = total.astype(np.float32)
    out -= np.float32(_IH_MEAN)
    out *= np.float32(1.0 / _IH_STD)
    return out.reshape(shape)


def expose(radiance: np.ndarray, params: SensorParams, rng: np.random.Generator) -> np.ndarray:
    """Turn scene radiance into an 8-bit BGR image.

    Parameters
    ----------
    radiance : (H, W, 3) float32
        Display-referred radiance, 1.0 = full scale (not modified).
    params : SensorParams
        Blur, noise and compression.
    rng : numpy.random.Generator
        This frame's noise generator.

    Returns
    -------
    (H, W, 3) uint8
    """
    # Radiance is non-negative by construction; convertScaleAbs rounds and
    # saturates to [0, 255].
    out = cv2.convertScaleAbs(radiance, alpha=255.0)
    if params.blur_sigma_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), params.blur_sigma_px, borderType=cv2.BORDER_REPLICATE)
    if params.read_noise > 0 or params.shot_noise > 0:
        luma = cv2.cvtColor(out, cv2.COLOR_BGR2GRAY)
        levels = np.arange(256, dtype=np.float32)
        sigma_of = np.sqrt(np.float32(params.read_noise**2) + params.shot_noise * levels)
        sigma = np.take(sigma_of, luma)
        sigma *= unit_noise(rng, luma.shape)
        noisy = out.astype(np.int16)
        noisy += np.rint(sigma).astype(np.int16)[..., None]
        out = np.clip(noisy, 0, 255).astype(np.uint8)
    if params.jpeg_quality > 0:
        out = jpeg_round_trip(out, params.jpeg_quality)
    return out


def jpeg_round_trip(image: np.ndarray, quality: int) -> np.ndarray:
    """``image`` (H, W, 3) uint8 BGR encoded as JPEG at ``quality`` (1-100) and
    decoded again: the compression artefacts a recorded frame carries."""
    ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:  # pragma: no cover - OpenCV always encodes a uint8 BGR image
        raise RuntimeError("JPEG encoding failed")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)


def jitter_series(params: SensorParams, n_frames: int, rng: np.random.Generator) -> np.ndarray:
    """Camera jitter angles per frame, radians: (n_frames, 3) roll, pitch, yaw.

    A stationary AR(1) process per axis with RMS `jitter_deg_rms` and lag-one
    correlation `jitter_correlation`, clipped at 4 sigma (so the rendering margin
    is bounded). All zeros when jitter is off.
    """
    sigma = math.radians(params.jitter_deg_rms)
    out = np.zeros((n_frames, 3))
    if sigma == 0 or n_frames == 0:
        return out
    rho = params.jitter_correlation
    eps = rng.standard_normal((n_frames, 3))
    out[0] = sigma * eps[0]
    innovation = sigma * math.sqrt(1.0 - rho * rho)
    for k in range(1, n_frames):
        out[k] = rho * out[k - 1] + innovation * eps[k]
    return np.clip(out, -4 * sigma, 4 * sigma)
