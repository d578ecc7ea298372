"""The ocean: a sea-level sphere with procedural wind waves, Fresnel sky reflection
and sun glint.

Geometry. Each pixel's ray meets the sea sphere (radius ``R``, the earth's) at a
distance that depends only on the ray and the camera's height; for a level
camera in level flight both are constant, so the distance, the hit's offset from
the camera and the pixel's footprint are computed once (`SeaGeometry`). The
sphere is centred below the camera (``R`` below the sea point under it): the
curvature enters as the usual drop ``s^2 / 2R`` relative to the camera, which is
what makes the horizon dip 0.56 deg at 1000 ft and keeps far rays finite. Over
a whole sequence the sphere's own drift under the moving camera changes hit
heights by millimetres.

Appearance. The waves are a tileable field of surface slopes (a power-law height
spectrum with elongated crests across the wind, differentiated in the Fourier
domain), sampled at each hit's world position from the mip level its footprint
asks for, and drifting with the waves' phase speed. The wave normal gives, per
pixel: the Fresnel reflectance (Schlick, water ``F0 = 0.02``), the sky reflected
along the mirror direction, the sun's specular glint (a Phong lobe around the
half vector) and the water's body colour; then haze for the distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from datasets.sim.params import SeaParams
from datasets.sim.sky import Sky, transmittance
from datasets.sim.textures import RowPlan, TiledTexture, spectral_noise, spectrum_levels
from datasets.sim.view import LevelView

#: Fresnel reflectance of water at normal incidence ((n - 1) / (n + 1))^2, n = 1.33.
WATER_F0 = 0.02


def sea_distance(rays: np.ndarray, height: float, earth_radius: float) -> np.ndarray:
    """Distance along unit ``rays`` (..., 3) from a camera ``height`` metres above a
    sphere of radius ``earth_radius`` to the sphere; ``inf`` where a ray misses.

    Solves ``|o + t d| = R`` with ``o = (0, 0, R + h)``, the camera relative to the
    sphere's centre, for the nearer root.
    """
    dz = np.asarray(rays, float)[..., 2]
    big = earth_radius + height
    b = big * dz  # o . d
    disc = b * b - (height * height + 2.0 * height * earth_radius)
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    hit = (disc >= 0) & (dz < 0) & (t > 0)
    return np.where(hit, t, np.inf)


def wave_texture(params: SeaParams, rng: np.random.Generator) -> TiledTexture:
    """Tileable wave texture with mip levels down to 4 x 4 texels.

    Channels: the surface slopes ``dh/dx``, ``dh/dy`` (RMS ``params.slope_rms``),
    and whitecap foam cover in [0, 1] (the highest crests, in patches set by a
    gust field), as scattered whitecaps of a moderate breeze; 0 everywhere
    without `SeaParams.whitecaps`.
    """
    n = params.tile_texels
    tile_m = n * params.texel_m
    k_peak = tile_m / params.wavelength_m  # cycles per tile
    wind = math.radians(params.wind_deg)
    height = spectral_noise(
        n, rng, exponent=2.0, k_min=0.7 * k_peak, k_max=n / 2, anisotropy=(2.0, wind)
    )
    f = np.fft.fftfreq(n, 1.0 / n) * (2 * math.pi / tile_m)  # rad per metre
    kx, ky = np.meshgrid(f, f)
    sx, sy = 1j * kx * height, 1j * ky * height
    rms = math.sqrt(float(np.mean(np.fft.ifft2(sx).real ** 2 + np.fft.ifft2(sy).real ** 2)))
    scale = params.slope_rms / rms if rms > 0 else 0.0
    crest = np.fft.ifft2(height).real
    gust = np.fft.ifft2(spectral_noise(n, rng, exponent=1.5, k_min=1.0, k_max=8.0)).real
    foam = np.clip((crest + 0.8 * gust - 2.6) / 0.8, 0.0, 1.0) ** 2
    if not params.whitecaps:
        foam[:] = 0.0  # a calm sea (the gust field is still drawn: same stream)
    foam_levels = spectrum_levels(np.fft.fft2(foam), 16)
    levels_x = spectrum_levels(sx * scale, 16)
    levels_y = spectrum_levels(sy * scale, 16)
    levels = [
        np.dstack([a, b, np.clip(c, 0.0, 1.0)]) for a, b, c in zip(levels_x, levels_y, foam_levels)
    ]
    return TiledTexture(levels, params.texel_m)


@dataclass
class SeaGeometry:
    """Per-pixel constants of the sea for a level view, over the block of rows
    ``row0:`` (every row at or below the horizon). Rays that miss the sphere
    (the few right at the horizon) get zero transmittance: their colour is the
    horizon's, as the sky's is there.

    Attributes
    ----------
    row0 : int
        First canvas row of the block.
    hit : (h, W) bool
        Rays that meet the sea.
    distance : (h, W) float32
        3-D distance to the hit, metres (``inf`` for misses).
    offset_x, offset_y : (h, W) float32
        World offset of the hit from the camera, metres.
    view, half, normal : (3, h, W) float32
        Unit vectors: hit to camera, half vector to the sun (None: built per
        heading by `Sea.half_vectors`), sphere normal.
    haze : (h, W) float32
        Koschmieder transmittance of the distance.
    plan : RowPlan
        Mip level of each row of the wave texture.
    """

    row0: int
    hit: np.ndarray
    distance: np.ndarray
    offset_x: np.ndarray
    offset_y: np.ndarray
    view: np.ndarray
    half: np.ndarray
    normal: np.ndarray
    haze: np.ndarray
    plan: RowPlan


def sea_geometry(
    view: LevelView,
    height: float,
    earth_radius: float,
    visibility_m: float,
    sun: np.ndarray,
    texture: TiledTexture,
    texture_footprint: str = "larger",
) -> SeaGeometry:
    """Compute the sea's per-pixel constants for ``view`` at camera ``height``;
    ``texture_footprint`` is `SeaParams.mip_footprint`."""
    t_all = sea_distance(view.rays, height, earth_radius)
    hit_all = np.isfinite(t_all)
    rows = np.flatnonzero(hit_all.any(axis=1))
    row0 = int(rows[0]) if rows.size else view.height
    d = view.rays[row0:]
    hit = hit_all[row0:]
    tt = np.where(hit, t_all[row0:], 0.0)
    centre = np.array([0.0, 0.0, height + earth_radius])
    normal = d * tt[..., None] + centre
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    v = -d
    h = v + sun
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    cos_in = np.clip(np.sum(v * normal, axis=-1), 1e-3, 1.0)
    # Footprint: a pixel subtends t / f on the ray; on the surface it stretches by
    # 1 / cos(incidence) along the view. "larger" reads the mip level of that
    # longer axis (the GPU's trilinear rule, as Unity renders): the waves do not
    # alias along the view, where the geometric mean of the two axes ("mean")
    # leaves them under-filtered by up to 2^(log2(1 / cos) / 2) and their
    # flow in the lower half of the image points away from the scene's (measured on seed 1).
    stretch = 1.0 / cos_in if texture_footprint == "larger" else 1.0 / np.sqrt(cos_in)
    footprint = tt / view.fx * stretch
    level = texture.level_of(np.where(hit, footprint, np.inf))
    row_level = np.array(
        [lv[m].mean() if m.any() else texture.n_levels - 1 for lv, m in zip(level, hit)]
    )
    haze = np.where(hit, transmittance(tt, visibility_m), 0.0)

    def planes(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.moveaxis(a, -1, 0), np.float32)

    return SeaGeometry(
        row0=row0,
        hit=hit,
        distance=np.where(hit, tt, np.inf).astype(np.float32),
        offset_x=(d[..., 0] * tt).astype(np.float32),
        offset_y=(d[..., 1] * tt).astype(np.float32),
        view=planes(v),
        half=planes(h),
        normal=planes(normal),
        haze=haze.astype(np.float32),
        plan=RowPlan.build(row_level),
    )


def sea_geometry_fast(
    view: LevelView,
    height: float,
    earth_radius: float,
    visibility_m: float,
    texture: TiledTexture,
    texture_footprint: str = "larger",
) -> SeaGeometry:
    """`sea_geometry` for a manoeuvring frame, whose height changes every frame:
    the same quantities, mostly in float32, without the per-pixel vector
    norms (the sphere normal at a hit is ``(o + t d) / R`` exactly, ``|o + t d|
    = R``) and without the half vectors (`Sea.half_vectors` builds those for
    each heading). The distance itself is float64 (its discriminant cancels
    near the horizon). Agrees with `sea_geometry` to float32 rounding (test)."""
    rays = view.rays
    t_all = sea_distance(rays, height, earth_radius)
    hit_all = np.isfinite(t_all)
    rows = np.flatnonzero(hit_all.any(axis=1))
    row0 = int(rows[0]) if rows.size else view.height
    d = np.moveaxis(rays[row0:], -1, 0).astype(np.float32)  # (3, h, W)
    hit = hit_all[row0:]
    tt = np.where(hit, t_all[row0:], 0.0).astype(np.float32)
    inv_r = np.float32(1.0 / earth_radius)
    normal = np.empty_like(d)
    np.multiply(d[0], tt * inv_r, out=normal[0])
    np.multiply(d[1], tt * inv_r, out=normal[1])
    normal[2] = (d[2] * tt + np.float32(earth_radius + height)) * inv_r
    cos_in = np.clip(-(d[0] * normal[0] + d[1] * normal[1] + d[2] * normal[2]), 1e-3, 1.0)
    stretch = 1.0 / cos_in if texture_footprint == "larger" else 1.0 / np.sqrt(cos_in)
    footprint = tt * np.float32(1.0 / view.fx) * stretch
    level = texture.level_of(np.where(hit, footprint, np.inf))
    # Mean level of each row's hits (as `sea_geometry`), without a Python loop.
    counts = hit.sum(axis=1)
    sums = np.where(hit, level, 0.0).sum(axis=1)
    row_level = np.where(counts > 0, sums / np.maximum(counts, 1), texture.n_levels - 1)
    haze = np.where(hit, transmittance(tt, visibility_m), np.float32(0.0))
    return SeaGeometry(
        row0=row0,
        hit=hit,
        distance=np.where(hit, tt, np.float32(np.inf)),
        offset_x=d[0] * tt,
        offset_y=d[1] * tt,
        view=-d,
        half=None,
        normal=normal,
        haze=haze.astype(np.float32),
        plan=RowPlan.build(row_level),
    )


class Sea:
    """Renders the sea into a level canvas.

    Parameters
    ----------
    params : SeaParams
        Waves and water colour.
    sky : Sky
        Sun and sky, for reflections and lighting.
    view : LevelView
        The canvas geometry.
    height : float
        Camera height above the sea, metres (constant in level flight).
    earth_radius, visibility_m : float
        World constants.
    texture : TiledTexture
        The wave texture (`wave_texture`), shared between sequences.
    fast : bool
        Build the geometry with `sea_geometry_fast` (a manoeuvring frame's).
    """

    def __init__(
        self,
        params: SeaParams,
        sky: Sky,
        view: LevelView,
        height: float,
        earth_radius: float,
        visibility_m: float,
        texture: TiledTexture,
        fast: bool = False,
    ) -> None:
        self.params = params
        self.sky = sky
        self.texture = texture
        if fast:
            self.geometry = sea_geometry_fast(
                view, height, earth_radius, visibility_m, texture, params.mip_footprint
            )
        else:
            self.geometry = sea_geometry(
                view, height, earth_radius, visibility_m, sky.sun, texture, params.mip_footprint
            )
        wind = math.radians(params.wind_deg)
        self._drift = np.array([math.cos(wind), math.sin(wind)]) * params.drift_mps
        light = sky.ambient * 0.9 + sky.sun_colour * 0.25 * max(sky.sun[2], 0.0)
        body = np.asarray(params.water_colour) * light
        horizon = sky.horizon
        zenith = np.asarray(sky.params.zenith_colour)
        foam = 0.85 * (sky.ambient + sky.sun_colour * max(sky.sun[2], 0.0))
        # colour = horizon + T (body - horizon) + T F (horizon - body)
        #          + T F w (zenith - horizon) + T g sun + T foam (foam - body),
        # the haze-mixed sum of body colour, sky reflection (w: the sky gradient
        # weight of the reflected ray) and glint, as one (N, 5) @ (5, 3) product.
        self._basis = np.array(
            [body - horizon, horizon - body, zenith - horizon, sky.sun_colour, foam - body],
            np.float32,
        )
        self._horizon = horizon.astype(np.float32)

    def texture_coords(
        self, camera_xy: np.ndarray, t: float, heading: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates, in the drifting wave pattern, of the block's hits
        (``heading``: see `shade`)."""
        g = self.geometry
        shift = np.asarray(camera_xy, float) - self._drift * t
        # Reduce the camera offset modulo the tile in float64 before the float32
        # per-pixel add, so precision does not decay along the flight.
        tile = self.texture.tile_m
        ox, oy = g.offset_x, g.offset_y
        if heading != 0.0:
            c, s = np.float32(math.cos(heading)), np.float32(math.sin(heading))
            ox, oy = c * ox - s * oy, s * ox + c * oy
        return (
            ox + np.float32(np.mod(shift[0], tile)),
            oy + np.float32(np.mod(shift[1], tile)),
        )

    def half_vectors(self, heading: float) -> np.ndarray:
        """Unit half vectors between each hit's view direction and the sun, in
        the frame of the geometry's view turned by ``heading`` (radians, about
        the vertical): (3, h, W) float32."""
        if heading == 0.0 and self.geometry.half is not None:
            return self.geometry.half
        c, s = math.cos(heading), math.sin(heading)
        sun = self.sky.sun
        # The sun in the geometry's frame: R_z(-heading) sun.
        local = np.array([c * sun[0] + s * sun[1], -s * sun[0] + c * sun[1], sun[2]], np.float32)
        h = self.geometry.view + local[:, None, None]
        h *= 1.0 / np.sqrt(np.sum(h * h, axis=0))
        return h

    def shade(self, camera_xy: np.ndarray, t: float, heading: float = 0.0) -> np.ndarray:
        """BGR radiance (after haze) of the block ``row0:``: (h, W, 3) float32.

        ``heading`` (radians) turns the view the geometry was built for about
        the vertical: the hits' distances, incidence and mip levels do not
        change, their world offsets turn with it, and the wave slopes and the
        sun are turned into the geometry's frame (exact: a level camera's rays
        at another heading are the same rays turned about the vertical).
        """
        g = self.geometry
        x, y = self.texture_coords(camera_xy, t, heading)
        tex = g.plan.sample(self.texture, x, y)
        sx, sy = tex[..., 0], tex[..., 1]
        if heading != 0.0:
            c, s = np.float32(math.cos(heading)), np.float32(math.sin(heading))
            sx, sy = c * sx + s * sy, c * sy - s * sx
        nx = g.normal[0] - sx
        ny = g.normal[1] - sy
        nz = g.normal[2]
        inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
        vx, vy, vz = g.view
        cos_v = np.clip((nx * vx + ny * vy + nz * vz) * inv, 0.0, 1.0)
        reflect_z = np.maximum(2.0 * cos_v * nz * inv - vz, 0.0)
        c = 1.0 - cos_v
        c2 = c * c
        fresnel = WATER_F0 + (1.0 - WATER_F0) * (c2 * c2 * c)
        hx, hy, hz = self.half_vectors(heading)
        cos_h = np.clip((nx * hx + ny * hy + nz * hz) * inv, 1e-6, 1.0)
        # Floor the exponent: glints below 1e-26 are invisible, and denormal
        # floats would slow every later operation.
        glint = np.exp(np.maximum(np.log(cos_h) * np.float32(self.params.glint_sharpness), -60.0))
        haze = g.haze
        tf = haze * fresnel
        weights = np.empty((*haze.shape, 5), np.float32)
        weights[..., 0] = haze
        weights[..., 1] = tf
        weights[..., 2] = tf * (1.0 - np.exp(reflect_z * np.float32(-1.0 / 0.12)))
        weights[..., 3] = tf * glint * np.float32(12.0)
        weights[..., 4] = haze * tex[..., 2]
        return weights @ self._basis + self._horizon
