"""A camera profile's pipeline: radiance to an 8-bit frame.

Order of a real camera: the exposure (the scene's motion over the sensor,
`datasets.sim.blur`), the lens (vignetting and blur, fixed to the sensor), the
sensor (shot and read noise, with the chroma noise that demosaicing leaves),
then the encoder (JPEG). The scene is quantised to 8 bits after the motion
blur and the vignetting; the lens blur and the noise work on integers, as in
`datasets.sim.sensor` (cheaper; the change is below the rounding).

Noise: per pixel, variance ``read_noise^2 + shot_noise * signal`` (photon
transfer, gray levels), the same luma sample on the three channels plus an
independent per-channel sample of ``chroma_noise`` times its std, one per 2x2
Bayer quad (demosaicing interpolates each colour over its neighbours, so the
chroma error is shared by the quad's pixels).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import cv2
import numpy as np

from datasets.sim.blur import motion_blur
from datasets.sim.camera import CameraProfile
from datasets.sim.sensor import jpeg_round_trip, unit_noise


@lru_cache(maxsize=8)
def vignette(width: int, height: int, hfov_deg: float, loss: float) -> np.ndarray:
    """Relative illumination (H, W, 3) float32: 1 at the centre, ``1 - loss`` at
    the corners, shaped like ``cos^4`` of the field angle (natural vignetting,
    scaled to the stated corner loss)."""
    fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
    xs = (np.arange(width) + 0.5 - width / 2) / fx
    ys = (np.arange(height) + 0.5 - height / 2) / fx
    r2 = xs[None, :] ** 2 + ys[:, None] ** 2
    cos4 = 1.0 / (1.0 + r2) ** 2
    corner = cos4.min()
    rel = 1.0 - loss * (1.0 - cos4) / (1.0 - corner) if corner < 1 else np.ones_like(cos4)
    return np.repeat(rel.astype(np.float32)[..., None], 3, axis=2)


#: Rec. 601 luma weights of blue, green, red (OpenCV's BGR2GRAY).
LUMA = np.array([0.114, 0.587, 0.299], np.float32)
#: The auto-exposure gain stays within [1 / GAIN_LIMIT, GAIN_LIMIT].
GAIN_LIMIT = 8.0


def meter(radiance: np.ndarray) -> float:
    """The auto-exposure meter: mean luma of a frame's radiance (every 4th
    pixel; the mean of a smooth scene does not need more)."""
    return float(np.mean(radiance[::4, ::4] @ LUMA))


@lru_cache(maxsize=8)
def ae_weights(lag_s: float, fps: float) -> np.ndarray:
    """FIR weights of the auto-exposure's first-order lag: weight ``i`` applies
    to the frame ``i`` frames back, ``alpha (1 - alpha)^i`` with ``alpha = 1 -
    exp(-1 / (fps lag_s))``, truncated after 5 time constants and normalised
    (an IIR lag would tie every frame to all earlier ones; the truncation keeps
    each frame's gain a function of a bounded history, so a frame renders alone
    to the same bytes). Shape (M + 1,)."""
    alpha = 1.0 - np.exp(-1.0 / (fps * lag_s))
    m = int(np.ceil(5 * lag_s * fps))
    w = alpha * (1 - alpha) ** np.arange(m + 1)
    return w / w.sum()


def ae_gain(meters: np.ndarray, weights: np.ndarray, target: float) -> float:
    """Gain of a frame from the meters of it and the frames before it
    (``meters[i]`` is ``i`` frames back): the lagged mean of the gains that
    would bring each to ``target``, clipped to [1/8, 8]."""
    wanted = target / np.maximum(np.asarray(meters, float), 1e-3)
    gain = float(np.dot(weights[: len(wanted)], wanted) / weights[: len(wanted)].sum())
    return float(np.clip(gain, 1 / GAIN_LIMIT, GAIN_LIMIT))


@lru_cache(maxsize=8)
def _sigma_lut(read_noise: float, shot_noise: float) -> np.ndarray:
    """Noise std per gray level (photon transfer), (256,) float32."""
    levels = np.arange(256, dtype=np.float32)
    return np.sqrt(np.float32(read_noise**2) + np.float32(shot_noise) * levels)


def develop(
    radiance: np.ndarray,
    profile: CameraProfile,
    rng: np.random.Generator,
    hfov_deg: float,
    flows: Sequence[np.ndarray] = (),
    gain: float = 1.0,
) -> np.ndarray:
    """Turn scene radiance into the profile's 8-bit BGR frame.

    Parameters
    ----------
    radiance : (H, W, 3) float32
        Display-referred radiance, 1.0 = full scale (not modified).
    profile : CameraProfile
    rng : numpy.random.Generator
        This frame's noise generator.
    hfov_deg : float
        Horizontal field of view (shapes the vignetting).
    flows : sequence of (2, H, W) float32
        Sub-exposure displacements of every pixel (`datasets.sim.blur`); empty
        for no motion blur.
    gain : float
        Exposure gain (auto-exposure, `ae_gain`): light collected relative to
        the fixed exposure, applied before the noise (shot noise follows it).

    Returns
    -------
    (H, W, 3) uint8
    """
    h, w = radiance.shape[:2]
    # The scene moves over the sensor during the exposure; the lens falloff and
    # blur are fixed to the sensor, so they come after the motion blur.
    radiance = motion_blur(radiance, flows)
    if profile.vignetting > 0:
        # Falloff, scaling, rounding and saturation in one pass.
        vig = vignette(w, h, float(hfov_deg), profile.vignetting)
        out = cv2.multiply(radiance, vig, scale=255.0 * gain, dtype=cv2.CV_8U)
    else:
        out = cv2.convertScaleAbs(radiance, alpha=255.0 * gain)
    if profile.blur_sigma_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), profile.blur_sigma_px, borderType=cv2.BORDER_REPLICATE)
    if profile.read_noise > 0 or profile.shot_noise > 0:
        luma = cv2.cvtColor(out, cv2.COLOR_BGR2GRAY)
        sigma = cv2.LUT(luma, _sigma_lut(float(profile.read_noise), float(profile.shot_noise)))
        noise = sigma * unit_noise(rng, luma.shape)
        # The luma noise on the three channels as one contiguous int16 image
        # (numpy's broadcast over a trailing axis of 3 is several times slower
        # than cv2.merge plus a contiguous add; same integers).
        luma_noise = np.rint(noise).astype(np.int16)
        total = cv2.merge([luma_noise, luma_noise, luma_noise])
        if profile.chroma_noise > 0:
            # One chroma error per 2x2 Bayer quad (scaled by the noise level of
            # its first pixel): demosaicing interpolates each colour over the
            # quad, so its error is shared by the quad's pixels.
            hh, hw = (h + 1) // 2, (w + 1) // 2
            chroma = unit_noise(rng, (hh, hw, 3))
            scale = np.float32(profile.chroma_noise) * sigma[::2, ::2]
            chroma *= cv2.merge([scale, scale, scale])
            quads = np.rint(chroma).astype(np.int16)
            total += cv2.resize(quads, (2 * hw, 2 * hh), interpolation=cv2.INTER_NEAREST)[:h, :w]
        # uint8 + int16 saturated to uint8: the exact sum clipped to [0, 255].
        out = cv2.add(out, total, dtype=cv2.CV_8U)
    if profile.jpeg_quality > 0:
        out = jpeg_round_trip(out, profile.jpeg_quality)
    return out
