"""Image statistics that tell a rendered frame from camera footage (`bench realism`).

The same four measurements run on simulator frames and on real clips
(`experiments.benchmarks.realism` prints them side by side):

* **noise in flat patches against brightness**: the image is cut into 16x16
  blocks; the flattest third (lowest mean gradient) are "flat sky"; in each,
  the noise std is Immerkaer's estimate (J. Immerkaer, "Fast noise variance
  estimation", CVIU 64(2), 1996: ``sigma = sqrt(pi / 2) / (6 (W - 2) (H - 2))
  sum |I * N|`` with the kernel N = [[1, -2, 1], [-2, 4, -2], [1, -2, 1]],
  which is blind to a patch's linear brightness gradient);
* **edge width**: the 10-90 % rise, in pixels, of the profile across the
  strongest edges (Canny edge pixels of contrast >= 30 gray levels, sampled
  along the gradient direction with bilinear interpolation), the median;
* **blockiness**: mean absolute difference between horizontally adjacent
  pixels across the 8-pixel block grid of JPEG / MPEG over the same inside
  the blocks (1.0: no block edges; compressed flat regions give > 1);
* **temporal noise correlation**: correlation between consecutive frames of
  the high-pass residual (frame minus its 3x3 box mean) in the flat blocks of
  the first (independent sensor noise: ~0; a video codec that copies noise
  from the previous frame: > 0).

Hand-written from NumPy/OpenCV/SciPy parts: scikit-image's
``estimate_sigma`` averages over the whole image (no flat-patch selection,
no brightness dependence) and no library measures the other three.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence

import cv2
import numpy as np
from scipy.ndimage import map_coordinates

BLOCK = 16
_IMMERKAER = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float32)


def _blocks(a: np.ndarray, size: int = BLOCK) -> np.ndarray:
    """(By, Bx, size, size) view of the whole blocks of a 2-D array."""
    h, w = (a.shape[0] // size) * size, (a.shape[1] // size) * size
    return a[:h, :w].reshape(h // size, size, w // size, size).swapaxes(1, 2)


def flat_blocks(gray: np.ndarray, fraction: float = 1 / 3) -> np.ndarray:
    """Boolean (By, Bx): the ``fraction`` of blocks with the least gradient
    (Sobel magnitude after a 5x5 Gaussian, so noise does not count)."""
    smooth = cv2.GaussianBlur(gray.astype(np.float32), (5, 5), 1.5)
    gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0)
    gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1)
    energy = _blocks(np.hypot(gx, gy)).mean(axis=(2, 3))
    return energy <= np.quantile(energy, fraction)


def block_noise(gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Brightness and noise std of the flat blocks of one gray frame.

    Returns
    -------
    brightness, sigma : (M,) float64
        Mean gray level and Immerkaer noise std of each flat block.
    """
    g = gray.astype(np.float32)
    response = np.abs(cv2.filter2D(g, -1, _IMMERKAER, borderType=cv2.BORDER_REFLECT))
    flat = flat_blocks(gray)
    inner = _blocks(response)[:, :, 1:-1, 1:-1].sum(axis=(2, 3))
    sigma = math.sqrt(math.pi / 2) * inner / (6 * (BLOCK - 2) ** 2)
    mean = _blocks(g).mean(axis=(2, 3))
    return mean[flat].astype(float), sigma[flat].astype(float)


def edge_width(gray: np.ndarray, min_contrast: float = 30.0, max_edges: int = 400) -> float:
    """Median 10-90 % rise (pixels) across the strongest edges; NaN if none."""
    g = cv2.GaussianBlur(gray.astype(np.float32), (3, 3), 0.7)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0) / 8
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1) / 8
    mag = np.hypot(gx, gy)
    edges = cv2.Canny(gray.astype(np.uint8), 40, 100) > 0
    margin = 8
    edges[:margin], edges[-margin:], edges[:, :margin], edges[:, -margin:] = (False,) * 4
    ys, xs = np.nonzero(edges)
    if len(ys) == 0:
        return math.nan
    order = np.argsort(-mag[ys, xs])[:max_edges]
    ys, xs = ys[order], xs[order]
    nx = gx[ys, xs] / np.maximum(mag[ys, xs], 1e-6)
    ny = gy[ys, xs] / np.maximum(mag[ys, xs], 1e-6)
    offsets = np.arange(-6, 6.01, 0.25)
    px = xs[:, None] + nx[:, None] * offsets[None, :]
    py = ys[:, None] + ny[:, None] * offsets[None, :]
    prof = map_coordinates(gray.astype(np.float32), [py.ravel(), px.ravel()], order=1)
    prof = prof.reshape(len(ys), len(offsets))
    lo, hi = prof[:, :4].mean(axis=1), prof[:, -4:].mean(axis=1)
    keep = (hi - lo) >= min_contrast
    widths = []
    for p, a, b in zip(prof[keep], lo[keep], hi[keep], strict=True):
        q = (p - a) / (b - a)
        above10 = np.flatnonzero(q >= 0.1)
        above90 = np.flatnonzero(q >= 0.9)
        if len(above10) == 0 or len(above90) == 0:
            continue
        i, j = above10[0], above90[0]
        # Linear interpolation of the crossings between samples.
        x10 = offsets[i] - (q[i] - 0.1) / max(q[i] - q[i - 1], 1e-6) * 0.25 if i > 0 else offsets[0]
        x90 = offsets[j] - (q[j] - 0.9) / max(q[j] - q[j - 1], 1e-6) * 0.25 if j > 0 else offsets[0]
        widths.append(x90 - x10)
    return float(np.median(widths)) if widths else math.nan


#: Smallest denominator of `blockiness`, gray levels.
FLOOR = 0.05


def blockiness(gray: np.ndarray, period: int = 8) -> float:
    """Mean |horizontal difference| across the block grid over that inside it
    (at least `FLOOR`), in the flat half of the image (texture hides block
    edges)."""
    g = gray.astype(np.float32)
    d = np.abs(np.diff(g, axis=1))  # d[:, c] is between columns c and c + 1
    flat = np.repeat(np.repeat(flat_blocks(gray, 0.5), BLOCK, 0), BLOCK, 1)
    flat = flat[:, : d.shape[1]]
    d = d[: flat.shape[0], : flat.shape[1]]
    cols = np.arange(d.shape[1])
    at_edge = (cols % period) == period - 1
    edge = d[:, at_edge][flat[:, at_edge]]
    inside = d[:, ~at_edge][flat[:, ~at_edge]]
    if len(edge) == 0:
        return math.nan
    # The floor keeps the ratio finite where a codec left the blocks perfectly flat.
    return float(edge.mean() / max(inside.mean(), FLOOR))


def temporal_correlation(first: np.ndarray, second: np.ndarray) -> float:
    """Correlation of the high-pass residuals of two consecutive gray frames in
    the flat blocks of the first."""
    flat = np.repeat(np.repeat(flat_blocks(first), BLOCK, 0), BLOCK, 1)
    h, w = flat.shape
    res = []
    for g in (first, second):
        g = g.astype(np.float32)
        res.append((g - cv2.blur(g, (3, 3)))[:h, :w][flat])
    a, b = res
    if a.std() == 0 or b.std() == 0:
        return math.nan
    return float(np.corrcoef(a, b)[0, 1])


def h264_roundtrip(
    frames: Sequence[np.ndarray], fps: float, bitrate: int, preset: str = "medium"
) -> list[np.ndarray]:
    """Encode consecutive BGR frames with x264 (PyAV, in memory, one thread:
    deterministic) at ``bitrate`` bits/s and decode them again: what a low-rate
    video recording does to rendered frames.

    Raises
    ------
    ValueError
        For fewer than 2 frames or a bitrate below 10 kbit/s.
    """
    import io
    from fractions import Fraction

    import av

    if len(frames) < 2:
        raise ValueError(f"h264_roundtrip needs at least 2 frames, got {len(frames)}")
    if bitrate < 10_000:
        raise ValueError(f"h264_roundtrip: bitrate must be >= 10000 bits/s, got {bitrate}")
    h, w = frames[0].shape[:2]
    buf = io.BytesIO()
    with av.open(buf, "w", format="mp4") as out:
        stream = out.add_stream("libx264", rate=Fraction(fps).limit_denominator(1000))
        stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
        stream.bit_rate = int(bitrate)
        stream.codec_context.thread_count = 1
        stream.options = {"preset": preset}
        for image in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(image, format="bgr24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    buf.seek(0)
    with av.open(buf, "r") as inp:
        return [f.to_ndarray(format="bgr24") for f in inp.decode(video=0)]


#: Brightness bins (gray levels) of the noise statistic.
BINS: tuple[tuple[int, int], ...] = ((0, 120), (120, 180), (180, 256))


def frame_statistics(frames: Sequence[np.ndarray]) -> dict[str, float]:
    """The four statistics over consecutive BGR frames (at least two).

    Returns
    -------
    dict
        ``noise_<lo>_<hi>``: median flat-block noise std in each brightness bin
        (NaN without flat blocks there); ``edge_10_90_px``; ``blockiness``;
        ``temporal_corr``; medians over the frames (pairs for the last).
    """
    if len(frames) < 2:
        raise ValueError(f"frame_statistics needs at least 2 frames, got {len(frames)}")
    grays = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    bright, sigma = zip(*(block_noise(g) for g in grays), strict=True)
    bright, sigma = np.concatenate(bright), np.concatenate(sigma)
    out: dict[str, float] = {}
    for lo, hi in BINS:
        sel = (bright >= lo) & (bright < hi)
        out[f"noise_{lo}_{hi}"] = float(np.median(sigma[sel])) if sel.any() else math.nan
    with warnings.catch_warnings():  # an all-NaN statistic is reported as NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        out["edge_10_90_px"] = float(np.nanmedian([edge_width(g) for g in grays]))
        out["blockiness"] = float(np.nanmedian([blockiness(g) for g in grays]))
        out["temporal_corr"] = float(
            np.nanmedian([temporal_correlation(a, b) for a, b in itertools.pairwise(grays)])
        )
    return out
