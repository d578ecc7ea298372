"""Tileable procedural textures, their mip pyramids, and sampling at world positions.

Every texture of the simulator (wave slopes, height field, ground detail, cloud
density) is synthesised in the Fourier domain: white noise shaped by a radial
power law. A field built from a discrete Fourier series is periodic, so it tiles
seamlessly, and its coarser mip levels come from the same spectrum cropped to
fewer frequencies (an exact low-pass), not from a border-sensitive blur.

Sampling (`TiledTexture.sample`) uses ``cv2.remap`` on a texture padded by a wrap
margin, so bilinear interpolation is correct across the tile seam. The mip level
of each pixel comes from its footprint on the surface (``distance / fx``): a far
surface is sampled from a low-passed level, as a camera integrates it, instead of
shimmering with aliased texture.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: Wrap margin (texels) around each padded level; bilinear needs 1.
PAD = 2
#: Width of the maps handed to cv2.remap (it refuses maps of 32767 columns or more).
_REMAP_COLS = 4096


def spectral_noise(
    n: int,
    rng: np.random.Generator,
    exponent: float,
    k_min: float = 1.0,
    k_max: float | None = None,
    anisotropy: tuple[float, float] = (1.0, 0.0),
) -> np.ndarray:
    """Complex ``n x n`` spectrum of a tileable random field.

    The amplitude falls as ``|k| ** -exponent`` between ``k_min`` and ``k_max``
    (cycles per tile); ``exponent = 1 + H`` gives fractional Brownian motion with
    Hurst exponent ``H``.

    Parameters
    ----------
    n : int
        Size of the (square) tile in texels.
    rng : numpy.random.Generator
        Source of the random phases and amplitudes.
    exponent : float
        Power-law exponent of the amplitude spectrum.
    k_min, k_max : float
        Band limits, cycles per tile (``k_max`` defaults to ``n / 2``).
    anisotropy : (float, float)
        ``(stretch, angle_rad)``: the spectrum is compressed by ``stretch`` along
        the direction ``angle_rad`` (elongated crests across it, as wind waves).

    Returns
    -------
    (n, n) complex ndarray
        The spectrum (``numpy.fft`` layout) of a real field with unit RMS.
    """
    k_max = n / 2 if k_max is None else k_max
    f = np.fft.fftfreq(n, 1.0 / n)
    kx, ky = np.meshgrid(f, f)
    stretch, angle = anisotropy
    if stretch != 1.0:
        c, s = np.cos(angle), np.sin(angle)
        along = kx * c + ky * s
        across = -kx * s + ky * c
        kx, ky = along, across * stretch
    k = np.hypot(kx, ky)
    amplitude = np.zeros_like(k)
    band = (k >= k_min) & (k <= k_max)
    amplitude[band] = k[band] ** -exponent
    white = np.fft.fft2(rng.standard_normal((n, n)))  # Hermitian: the field is real
    spectrum = white * amplitude
    field = np.fft.ifft2(spectrum).real
    rms = float(np.sqrt(np.mean(field**2)))
    return spectrum / (rms if rms > 0 else 1.0)


def spectral_field(
    n: int,
    rng: np.random.Generator,
    exponent: float,
    k_min: float = 1.0,
    k_max: float | None = None,
) -> np.ndarray:
    """A tileable real random field (unit RMS, float32) with the power-law
    amplitude spectrum of `spectral_noise`, synthesised directly in the
    half-plane Fourier domain (one inverse real FFT: cheap at 2048 x 2048)."""
    k_max = n / 2 if k_max is None else k_max
    fy = np.fft.fftfreq(n, 1.0 / n).astype(np.float32)
    fx = np.fft.rfftfreq(n, 1.0 / n).astype(np.float32)
    k = np.hypot(fx[None, :], fy[:, None])
    band = (k >= k_min) & (k <= k_max)
    amplitude = np.where(band, np.maximum(k, 1e-6) ** np.float32(-exponent), 0).astype(np.float32)
    shape = amplitude.shape
    spectrum = (
        rng.standard_normal(shape, dtype=np.float32)
        + 1j * rng.standard_normal(shape, dtype=np.float32)
    ) * amplitude
    field = np.fft.irfft2(spectrum.astype(np.complex64), s=(n, n))
    rms = float(np.sqrt(np.mean(field * field)))
    return (field / (rms if rms > 0 else 1.0)).astype(np.float32)


def spectrum_levels(spectrum: np.ndarray, levels: int) -> list[np.ndarray]:
    """Real fields of a spectrum at sizes ``n, n/2, n/4, ...`` (mip levels).

    Level ``l`` keeps the frequencies below its Nyquist limit with a Gaussian
    taper (to avoid ringing), i.e. it is the field low-passed at ``2**l`` texels
    and resampled, exactly periodic.
    """
    n = spectrum.shape[0]
    out = []
    for level in range(levels):
        m = n >> level
        if m < 4:
            break
        idx = np.concatenate([np.arange(m // 2), np.arange(n - m // 2, n)])
        cropped = spectrum[np.ix_(idx, idx)]
        if level > 0:
            f = np.fft.fftfreq(m, 1.0 / m)
            kx, ky = np.meshgrid(f, f)
            cropped = cropped * np.exp(-((kx**2 + ky**2) / (0.35 * m) ** 2))
        out.append((np.fft.ifft2(cropped).real * (m * m) / (n * n)).astype(np.float32))
    return out


def pyramid(image: np.ndarray, levels: int) -> list[np.ndarray]:
    """Gaussian mip pyramid of a tileable image (wrap-padded before each
    ``cv2.pyrDown`` so the seam is filtered like the interior)."""
    out = [np.ascontiguousarray(image)]
    for _ in range(levels - 1):
        src = out[-1]
        if min(src.shape[:2]) < 8:
            break
        pad = 4
        padded = cv2.copyMakeBorder(src, pad, pad, pad, pad, cv2.BORDER_WRAP)
        down = cv2.pyrDown(padded)
        h, w = src.shape[0] // 2, src.shape[1] // 2
        out.append(np.ascontiguousarray(down[pad // 2 : pad // 2 + h, pad // 2 : pad // 2 + w]))
    return out


@dataclass
class TiledTexture:
    """A tileable texture with mip levels, addressed in world metres.

    Parameters
    ----------
    levels : list of (n, n) or (n, n, c) ndarray
        Level 0 at ``texel_m`` per texel, level ``l`` at ``texel_m * 2**l``.
    texel_m : float
        Size of a level-0 texel, metres.
    step : float, optional
        Store the texture as 8-bit integers of this step (values from 0 to
        ``255 * step``); samples are returned as float32 all the same.
    """

    levels: list[np.ndarray]
    texel_m: float
    step: float | None = None

    def __post_init__(self) -> None:
        self.size = [lv.shape[0] for lv in self.levels]
        self.channels = self.levels[0].shape[2:]
        padded = [cv2.copyMakeBorder(lv, PAD, PAD, PAD, PAD, cv2.BORDER_WRAP) for lv in self.levels]
        if self.step is not None:
            # 8-bit storage: a quarter of the memory and of the memory traffic
            # of the (random-access, cache-bound) remaps.
            padded = [np.clip(np.round(p / self.step), 0, 255).astype(np.uint8) for p in padded]
        self._padded = padded
        self.levels = []  # only the padded copies are kept (memory)

    @property
    def n_levels(self) -> int:
        return len(self._padded)

    @property
    def tile_m(self) -> float:
        """Period of the texture in metres."""
        return self.size[0] * self.texel_m

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """World coordinates reduced to ``[0, tile_m)`` (float32), for
        ``sample(..., wrapped=True)``."""
        x = np.asarray(x, np.float32)
        tile = np.float32(self.tile_m)
        out = x - np.floor(x * np.float32(1.0 / self.tile_m)) * tile
        # Rounding can land exactly on the tile edge; fold it back.
        out[out >= tile] -= tile
        return out

    def sample(self, level: int, x: np.ndarray, y: np.ndarray, wrapped: bool = False) -> np.ndarray:
        """Bilinear samples of level ``level`` at world points ``(x, y)`` (metres).

        Texel ``(i, j)`` of level ``l`` covers world ``x`` in
        ``[j, j + 1) * texel_m * 2**l`` (``y`` likewise with ``i``), so its centre
        is at ``(j + 0.5) * texel``; any real coordinate is valid (the tile wraps),
        or, with ``wrapped``, coordinates already reduced by `wrap` (cheaper).

        Returns
        -------
        ndarray
            Shape of ``x`` (plus the channel axis of a multi-channel texture),
            float32.
        """
        n = self.size[level]
        scale = np.float32(1.0 / (self.texel_m * (1 << level)))
        if wrapped:
            # Coordinates already in [0, tile): texel coordinates fall in
            # [-0.5, n), inside the padded level.
            u = np.asarray(x, np.float32) * scale
            u += np.float32(PAD - 0.5)
            v = np.asarray(y, np.float32) * scale
            v += np.float32(PAD - 0.5)
        else:
            u = np.asarray(x, np.float32) * scale - np.float32(0.5)
            v = np.asarray(y, np.float32) * scale - np.float32(0.5)
            # floor-based wrap: cheaper than np.mod on float32 and exact enough.
            u = u - np.floor(u * np.float32(1.0 / n)) * np.float32(n) + np.float32(PAD)
            v = v - np.floor(v * np.float32(1.0 / n)) * np.float32(n) + np.float32(PAD)
        img = self._padded[level]
        if self.step is not None:
            return self._sample(img, u, v).astype(np.float32) * np.float32(self.step)
        return self._sample(img, u, v)

    def _sample(self, img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        if u.ndim == 2 and u.shape[1] < _REMAP_COLS:
            return cv2.remap(img, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        # cv2.remap wants maps narrower than 32767: fold the flat input into
        # rows (views, no copy) and the remainder into one short row.
        shape = u.shape
        uf, vf = u.reshape(-1), v.reshape(-1)
        count = uf.size
        full = count - count % _REMAP_COLS
        out = np.empty((count, *self.channels), img.dtype)
        if full:
            out[:full] = cv2.remap(
                img,
                uf[:full].reshape(-1, _REMAP_COLS),
                vf[:full].reshape(-1, _REMAP_COLS),
                cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REPLICATE,
            ).reshape(full, *self.channels)
        if full < count:
            out[full:] = cv2.remap(
                img,
                uf[full:].reshape(1, -1),
                vf[full:].reshape(1, -1),
                cv2.INTER_LINEAR,
                borderMode=cv2.BORDER_REPLICATE,
            ).reshape(count - full, *self.channels)
        return out.reshape(shape + self.channels)

    def level_of(self, footprint_m: np.ndarray) -> np.ndarray:
        """Continuous mip level for a pixel footprint (metres on the surface)."""
        with np.errstate(divide="ignore"):
            lv = np.log2(np.maximum(footprint_m, 1e-9) / self.texel_m)
        return np.clip(lv, 0.0, self.n_levels - 1).astype(np.float32)


def weighted_colour(weight: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """``weight[..., None] * colour``: a per-pixel weight (N,) or (H, W) times a
    3-vector, (..., 3). For float32 operands built as three float32 products
    merged by `cv2.merge` (numpy's outer-product broadcast over a trailing axis
    of 3 is about four times slower on one core; the same products, so the same
    bytes); other dtypes take the numpy expression."""
    c = np.asarray(colour)
    if (
        weight.dtype == np.float32
        and c.dtype == np.float32
        and c.shape == (3,)
        and 1 <= weight.ndim <= 2
        and weight.size > 0
    ):
        planes = [weight * c[0], weight * c[1], weight * c[2]]
        return cv2.merge(planes).reshape(*weight.shape, 3)
    return weight[..., None] * c


@dataclass
class MipPlan:
    """Pixels sorted by mip level, so each level is read on a contiguous slice.

    Trilinear filtering reads, for a pixel at continuous level ``L``, levels
    ``floor(L)`` and ``floor(L) + 1`` and blends them by the fraction. Sorting
    the pixels by ``floor(L)`` once (a linear-time sort of small integers) turns
    every level's read into a slice: no per-level gathers. Static geometry (the
    sea, the cloud layer) builds its plan once and stores its per-pixel data in
    plan order; the terrain builds one per frame.

    Attributes
    ----------
    order : (N,) ndarray of int
        ``order[i]`` is the original index of the ``i``-th pixel in plan order.
    level : (N,) ndarray of float32
        Continuous level of each pixel, in plan order.
    bounds : list of (int, int, int)
        ``(level, start, stop)``: the plan-order slice whose integer level is
        ``level``.
    """

    order: np.ndarray
    level: np.ndarray
    bounds: list[tuple[int, int, int]]

    @classmethod
    def build(cls, level: np.ndarray) -> MipPlan:
        """Plan for pixels at continuous levels ``level`` (flat, >= 0)."""
        lv = np.asarray(level, np.float32).ravel()
        lo = lv.astype(np.int16)  # truncation is floor for levels >= 0
        top = int(lo.max()) if lo.size else 0
        if int(lo.min(initial=0)) >= 0 and top < 256:
            # Mip levels are small: a one-byte key halves the radix sort, and
            # one comparison pass per level counts them (bincount would first
            # cast the keys to intp). Same order and counts as below.
            key = lo.astype(np.uint8)
            order = np.argsort(key, kind="stable")
            counts = np.array([np.count_nonzero(key == i) for i in range(top + 1)], int)
        else:
            order = np.argsort(lo, kind="stable")
            lo_sorted = lo[order]
            counts = np.bincount(lo_sorted, minlength=1) if lo_sorted.size else np.zeros(1, int)
        ends = np.cumsum(counts)
        bounds = [
            (int(i), int(e - c), int(e)) for i, (c, e) in enumerate(zip(counts, ends)) if c > 0
        ]
        return cls(order, lv[order], bounds)

    def sample(
        self,
        texture: TiledTexture,
        x: np.ndarray,
        y: np.ndarray,
        offset: int = 0,
        top: int | None = None,
        wrapped: bool = False,
    ) -> np.ndarray:
        """Trilinear samples at world points ``x``, ``y`` given in plan order.

        Parameters
        ----------
        texture : TiledTexture
            What to sample.
        x, y : (N,) ndarray
            World coordinates (metres) of the plan's pixels, in plan order.
        offset : int
            Plan level minus texture level (a texture with ``2**offset`` times
            coarser texels shares the plan of a finer one).
        top : int, optional
            Pixels above this texture level are left at zero (not read); by
            default every pixel reads up to the coarsest level.
        wrapped : bool
            ``x`` and ``y`` are already reduced by ``texture.wrap``.
        """
        out = np.zeros((self.level.size, *texture.channels), np.float32)
        clip = texture.n_levels - 1
        for level, a, b in self.bounds:
            lt = level - offset
            if top is not None and lt > top:
                continue
            top_level = clip
            xs, ys = x[a:b], y[a:b]
            if lt < 0 or lt >= top_level:
                out[a:b] = texture.sample(min(max(lt, 0), top_level), xs, ys, wrapped)
                continue
            v0 = texture.sample(lt, xs, ys, wrapped)
            v1 = texture.sample(lt + 1, xs, ys, wrapped)
            frac = self.level[a:b] - np.float32(level)
            if texture.channels:
                frac = frac[:, None]
            # out = v0 + frac (v1 - v0), in v1's buffer (same roundings).
            np.subtract(v1, v0, out=v1)
            v1 *= frac
            np.add(v0, v1, out=out[a:b])
        return out


@dataclass
class RowPlan:
    """Mip levels by image row, for surfaces whose level varies along rows only.

    For a level camera the sea and the cloud layer have a footprint that
    depends almost only on the row (along a row it varies with the ray's
    obliquity, at most ~10 % at the image corners, a seventh of a mip level).
    One level per row makes every level's read a contiguous band of rows: plain
    2-D remaps, no gathers or scatters.

    Attributes
    ----------
    bands : list of (int, int, int, ndarray)
        ``(level, row_start, row_stop, frac)``: rows of integer level ``level``
        and their fractional part (column vector, float32).
    """

    bands: list[tuple[int, int, int, np.ndarray]]

    @classmethod
    def build(cls, row_level: np.ndarray) -> RowPlan:
        """Plan from the continuous level of each row (any order of levels)."""
        lv = np.asarray(row_level, np.float32)
        lo = np.floor(lv).astype(int)
        bands = []
        start = 0
        for r in range(1, lv.size + 1):
            if r == lv.size or lo[r] != lo[start]:
                frac = (lv[start:r] - lo[start])[:, None].astype(np.float32)
                bands.append((int(lo[start]), start, r, frac))
                start = r
        return cls(bands)

    def sample(self, texture: TiledTexture, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Trilinear samples at world points ``x``, ``y`` ((rows, W) float32)."""
        out = np.empty((*x.shape, *texture.channels), np.float32)
        top = texture.n_levels - 1
        for level, a, b, frac in self.bands:
            xs, ys = x[a:b], y[a:b]
            if level >= top:
                out[a:b] = texture.sample(top, xs, ys)
                continue
            v0 = texture.sample(level, xs, ys)
            v1 = texture.sample(level + 1, xs, ys)
            f = frac[..., None] if texture.channels else frac
            out[a:b] = v0 + f * (v1 - v0)
        return out


def smoothstep(x: np.ndarray) -> np.ndarray:
    """The cubic Hermite ramp ``3x^2 - 2x^3`` of ``x`` clipped to [0, 1]: 0 below 0, 1
    above 1, with zero slope at both ends (blends of the terrain's materials and the
    clouds' edges)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)
