"""The mountains: a procedural height field traced column by column.

Height field. A tileable fractal (power-law spectrum) shaped into ridges, scaled
to `TerrainParams.peak_m` outside a gently meandering valley along the track; the
valley floor has small hills of `floor_relief_m` RMS. Ground colour follows
height and slope (fields and meadows, forest, rock, snow on the highest slopes),
lit by the sun (Lambert) and baked into a colour texture; a fine detail texture
(1 m texels) modulates it, so near ground has texture for optical flow.

Tracing ("voxel space", SIMULATOR-NOTES.md). For a level camera each image
column is a vertical plane through the camera. Along it the terrain is sampled
at a few hundred distances ``s_k`` spaced by a fixed fraction of the distance;
each sample projects to the row ``cy + fy (z_cam - h_k) / (s_k cos)``. The
running minimum of that row over ``k`` is the top of what is drawn so far: a
pixel row belongs to the first sample whose running minimum reaches it. Its hit
distance is then refined between that sample and the one before (where the ray
was still above ground) by two steps of regula falsi on the sampled height. The
height field is read from the mip level matching the sample spacing, so thin
far ridges neither alias nor vanish. Curvature enters as the drop ``s^2 / 2R``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from datasets.sim.params import TerrainParams
from datasets.sim.sky import Sky
from datasets.sim.textures import (
    MipPlan,
    TiledTexture,
    pyramid,
    spectral_field,
    spectral_noise,
    spectrum_levels,
    weighted_colour,
)
from datasets.sim.textures import smoothstep as _smoothstep
from datasets.sim.view import LevelView

_BIG = np.int32(1 << 30)
#: Quantisation step of the 8-bit ground colour texture (lit colours reach 1.35;
#: the step is 1.5 gray levels of the final image, below the sensor noise).
COLOUR_STEP = 1.5 / 255.0
#: Finest levels of the detail texture that are read (footprints up to 16 texels).
DETAIL_LEVELS = 4


def height_field(params: TerrainParams, rng: np.random.Generator) -> np.ndarray:
    """The tileable height field, metres above the valley floor: (n, n) float32.

    Row ``i`` is world ``y = (i + 0.5) * texel`` modulo the tile, column ``j`` is
    ``x``; the valley is centred on ``y = 0`` (the track), meandering 250 m.
    """
    n = params.tile_texels
    tile = n * params.texel_m
    rough = spectral_field(n, rng, exponent=1.9, k_min=2.0)
    warp = spectral_field(n, rng, exponent=2.2, k_min=1.0, k_max=16.0)
    # Ridges: fold the fractal about its median ("ridged" noise) and add back
    # some of the raw field so that not every crest is a knife edge.
    ridged = 1.0 - np.abs(rough - np.median(rough))
    base = 0.6 * ridged + 0.4 * rough + 0.6 * warp
    lo, hi = np.percentile(base, [25.0, 99.8])
    mountains = np.clip((base - lo) / (hi - lo), 0.0, 1.0) ** 1.3
    coords = ((np.arange(n) + 0.5) * params.texel_m).astype(np.float32)
    centre = 250.0 * np.sin(2 * math.pi * 3 * coords / tile)  # along x (columns)
    dy = np.abs((coords[:, None] - centre[None, :] + tile / 2) % tile - tile / 2)
    ramp = 900.0
    mask = _smoothstep((dy - params.valley_half_width_m) / ramp)
    floor = spectral_field(n, rng, exponent=1.6, k_min=8.0, k_max=n / 8)
    heights = params.peak_m * mask * mountains + params.floor_relief_m * floor
    return heights.astype(np.float32)


def ground_colour(
    heights: np.ndarray, params: TerrainParams, sky: Sky, rng: np.random.Generator
) -> np.ndarray:
    """Lit ground colour (BGR float32, (n, n, 3)) of a height field: albedo by
    height and slope (meadow and fields, forest, rock, snow), Lambert-lit."""
    texel = np.float32(params.texel_m)
    gx = (np.roll(heights, -1, axis=1) - np.roll(heights, 1, axis=1)) / (2 * texel)
    gy = (np.roll(heights, -1, axis=0) - np.roll(heights, 1, axis=0)) / (2 * texel)
    inv = 1.0 / np.sqrt(gx * gx + gy * gy + 1.0)
    slope = np.hypot(gx, gy)
    n = heights.shape[0]
    mottle = spectral_field(n, rng, exponent=1.2, k_min=4.0)
    h = heights / np.float32(max(params.peak_m, 1.0))
    meadow = np.array([0.22, 0.42, 0.36], np.float32)
    field = np.array([0.30, 0.46, 0.50], np.float32)
    forest = np.array([0.13, 0.25, 0.16], np.float32)
    rock = np.array([0.36, 0.40, 0.45], np.float32)
    snow = np.array([0.93, 0.93, 0.92], np.float32)
    albedo = np.where((mottle > 0.3)[..., None], field, meadow)
    for colour, weight in (
        (forest, _smoothstep((h - 0.06) / 0.12 + 0.3 * mottle)),
        (rock, _smoothstep((h - 0.42) / 0.2 + (slope - 0.7) * 1.5 + 0.2 * mottle)),
        (snow, _smoothstep((h - 0.75) / 0.08 - (slope - 0.6) * 2.0 + 0.3 * mottle)),
    ):
        albedo += weight[..., None] * (colour - albedo)
    albedo *= (1.0 + 0.12 * mottle)[..., None]
    sun = sky.sun.astype(np.float32)
    lambert = np.clip((-gx * sun[0] - gy * sun[1] + sun[2]) * inv, 0.0, None)[..., None]
    up = (0.55 + 0.45 * inv)[..., None]
    light = sky.ambient.astype(np.float32) * up + sky.sun_colour.astype(np.float32) * (
        0.9 * lambert
    )
    return (albedo * light).astype(np.float32)


@dataclass
class TerrainHits:
    """Result of tracing a block of pixels.

    Attributes
    ----------
    mask : (h, w) bool
        Pixels whose ray meets the terrain within the traced distance.
    flat : (N,) ndarray of int
        Flat (row-major) block index of each hit.
    rows, cols : (N,) ndarray of int
        Block coordinates of the hits.
    distance : (N,) float32
        3-D distance of each hit, metres.
    x, y : (N,) float32
        World coordinates of each hit minus `origin` (a multiple of the
        height field's tile, which keeps float32 precise).
    origin : (float, float)
        World ``(x, y)`` of the coordinates' origin.
    """

    mask: np.ndarray
    flat: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    distance: np.ndarray
    x: np.ndarray
    y: np.ndarray
    origin: tuple[float, float] = (0.0, 0.0)

    def world_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates of the hits, float64."""
        return (self.x + self.origin[0], self.y + self.origin[1])

    def depth_image(self) -> np.ndarray:
        """Distance per block pixel, ``inf`` where the ray misses: (h, w) float32."""
        out = np.full(self.mask.shape, np.inf, np.float32)
        out.reshape(-1)[self.flat] = self.distance
        return out


@dataclass
class TerrainTextures:
    """The expensive, shareable part of a terrain: height field and textures."""

    heights: TiledTexture
    colour: TiledTexture
    detail: TiledTexture


def terrain_textures(params: TerrainParams, sky: Sky, rng: np.random.Generator) -> TerrainTextures:
    """Synthesise the height field, its lit colour and the detail texture."""
    heights = height_field(params, rng)
    colour = ground_colour(heights, params, sky, rng)
    detail = spectral_noise(1024, rng, exponent=1.5, k_min=2.0)
    return TerrainTextures(
        heights=TiledTexture(pyramid(heights, 9), params.texel_m),
        colour=TiledTexture(pyramid(colour, 9), params.texel_m, step=COLOUR_STEP),
        detail=TiledTexture(spectrum_levels(detail, 11), params.detail_texel_m),
    )


class Terrain:
    """The mountain environment's ground (see the module docstring).

    Parameters
    ----------
    params : TerrainParams
        Height field and tracing parameters.
    sky : Sky
        Lighting and haze colour.
    view : LevelView
        The canvas geometry.
    camera_height : float
        Height of the camera above the valley floor (for the nearest distance
        any row can see).
    earth_radius, visibility_m : float
        World constants.
    textures : TerrainTextures
        From `terrain_textures`, shared between sequences.
    """

    def __init__(
        self,
        params: TerrainParams,
        sky: Sky,
        view: LevelView,
        camera_height: float,
        earth_radius: float,
        visibility_m: float,
        textures: TerrainTextures,
    ) -> None:
        self.params = params
        self.view = view
        self.earth_radius = earth_radius
        self.visibility_m = visibility_m
        self.heights = textures.heights
        self.colour = textures.colour
        self.detail = textures.detail
        self._colour_offset = round(math.log2(params.texel_m / params.detail_texel_m))
        self._horizon = sky.horizon.astype(np.float32)
        # Sample distances: from half the distance at which the lowest row meets
        # a floor three relief-sigmas high (nothing nearer can be seen) out to
        # max_distance_m, spaced by step_growth of the distance (>= 1 m).
        steepest = max(float(view.row_tan[-1]), 1e-3)
        clearance = max(camera_height - 3.0 * params.floor_relief_m, 1.0)
        s = [max(5.0, 0.5 * clearance / steepest)]
        while s[-1] < params.max_distance_m:
            s.append(s[-1] + max(1.0, params.step_growth * s[-1]))
        self.steps = np.array(s)
        spacing = np.diff(self.steps, append=self.steps[-1] * (1 + params.step_growth))
        level = np.floor(np.log2(np.maximum(spacing / params.texel_m, 1.0))).astype(int)
        level = np.minimum(level, self.heights.n_levels - 1)
        self._step_blocks = [
            (int(lv), int(np.flatnonzero(level == lv)[0]), int(np.flatnonzero(level == lv)[-1]) + 1)
            for lv in np.unique(level)
        ]
        self._step_level = level
        self._drop = (self.steps**2 / (2.0 * earth_radius)).astype(np.float32)
        self._near_steps = int(np.count_nonzero(level == 0))

    def _column_geometry(self, c0: int, c1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What `trace` needs of columns ``c0:c1`` that does not depend on the
        camera's position: the horizontal reach of every step along each
        column, ``steps x dirs`` (x and y, (S, n) float64), and the inverse
        depth ``1 / (steps cos_u)`` ((S, n) float32). Kept for the full width
        (every frame traces it; the truth's patches are small and vary)."""
        key = (c0, c1)
        cache = self.__dict__.setdefault("_columns", {})
        found = cache.get(key)
        if found is not None:
            return found
        dirs = self.view.column_dirs[c0:c1]
        s = self.steps
        found = (
            np.multiply.outer(s, dirs[:, 0]),
            np.multiply.outer(s, dirs[:, 1]),
            (1.0 / np.multiply.outer(s, self.view.column_cos[c0:c1])).astype(np.float32),
        )
        if (c0, c1) == (0, self.view.width):
            cache[key] = found
        return found

    def height_at(self, x: np.ndarray, y: np.ndarray, level: int = 0) -> np.ndarray:
        """Terrain height (metres) at world points, from mip level ``level``."""
        return self.heights.sample(level, x, y)

    def trace(
        self, camera: np.ndarray, rows: tuple[int, int], cols: tuple[int, int]
    ) -> TerrainHits:
        """Trace the canvas block ``rows`` x ``cols`` (half-open pixel ranges).

        The same columns give the same answer whatever block they are traced
        in, so the truth (which traces only the intruder's patch) agrees with
        the rendered frame.
        """
        v = self.view
        r0, r1 = rows
        c0, c1 = cols
        nr, nc = r1 - r0, c1 - c0
        cz = float(camera[2])
        dirs = v.column_dirs[c0:c1]
        cos_u = v.column_cos[c0:c1]
        s = self.steps
        # World positions relative to the tile, in float64, then float32 for
        # the texture reads (fine to millimetres within the 32 km tile).
        tile = self.heights.tile_m
        ox, oy = float(np.mod(camera[0], tile)), float(np.mod(camera[1], tile))
        reach_x, reach_y, inv_depth = self._column_geometry(c0, c1)
        # Added in float64, rounded once to float32 (as ``(o + reach).astype``).
        xs = np.add(reach_x, ox, out=np.empty(reach_x.shape, np.float32))
        ys = np.add(reach_y, oy, out=np.empty(reach_y.shape, np.float32))
        heights = np.empty((s.size, nc), np.float32)
        for level, k0, k1 in self._step_blocks:
            heights[k0:k1] = self.height_at(xs[k0:k1], ys[k0:k1], level)
        heights -= self._drop[:, None]
        rows_proj = (np.float32(cz) - heights) * inv_depth
        rows_proj *= np.float32(v.fy)
        rows_proj += np.float32(v.cy - 0.5 - r0)
        top = _running_min(rows_proj)
        # First block row whose centre (i + 0.5) is at or below each running top.
        first = np.clip(np.ceil(top), 0, nr).astype(np.int32)
        new = np.empty_like(first, bool)
        new[0] = first[0] < nr
        np.less(first[1:], first[:-1], out=new[1:])  # the step uncovers new rows
        ks, us = np.nonzero(new)  # unique (row, column) targets per column
        mark = np.full((nr + 1, nc), _BIG, np.int32)
        mark[first[ks, us], us] = ks
        step = _running_min(mark[:nr])
        mask = step < _BIG
        flat = np.flatnonzero(mask)
        ii = flat // nc  # (np.divmod has no fast path for a scalar divisor)
        uu = flat - ii * nc
        k = np.take(step, flat)
        kp = np.maximum(k - 1, 0)
        # Ray drop per metre of horizontal distance, and the ray's height above
        # the terrain at the two bracketing samples.
        drop = np.take(v.row_tan[r0:r1].astype(np.float32), ii) * np.take(
            cos_u.astype(np.float32), uu
        )
        s32 = s.astype(np.float32)
        s_a, s_b = np.take(s32, kp), np.take(s32, k)
        f_a = cz - drop * s_a - np.take(heights, kp * nc + uu)
        f_b = cz - drop * s_b - np.take(heights, k * nc + uu)
        hit = _falsi(s_a, s_b, f_a, f_b)
        gx = np.take(dirs[:, 0].astype(np.float32), uu)
        gy = np.take(dirs[:, 1].astype(np.float32), uu)
        near = np.flatnonzero(k < self._near_steps) if self.params.refine_steps else ()
        if len(near):
            # Two regula-falsi steps on the finest height field where its detail
            # is resolved (near ground: what optical flow sees best).
            a, b = s_a[near], s_b[near]
            fa, fb = f_a[near], f_b[near]
            hn = hit[near]
            dn, gxn, gyn = drop[near], gx[near], gy[near]
            inv2r = np.float32(0.5 / self.earth_radius)
            for _ in range(self.params.refine_steps):
                hh = self.height_at(ox + hn * gxn, oy + hn * gyn, 0)
                fh = cz - dn * hn - (hh - hn * hn * inv2r)
                above = fh > 0
                a = np.where(above, hn, a)
                fa = np.where(above, fh, fa)
                b = np.where(above, b, hn)
                fb = np.where(above, fb, fh)
                hn = _falsi(a, b, fa, fb)
            hit[near] = hn
        return TerrainHits(
            mask=mask,
            flat=flat,
            rows=ii,
            cols=uu,
            distance=hit * np.sqrt(1.0 + drop * drop),
            x=np.float32(ox) + hit * gx,
            y=np.float32(oy) + hit * gy,
            origin=(float(camera[0]) - ox, float(camera[1]) - oy),
        )

    def shade(self, hits: TerrainHits) -> tuple[np.ndarray, np.ndarray]:
        """BGR radiance (after haze) of traced hits.

        Returns
        -------
        order : (N,) ndarray of int
            Index into the hits of each returned colour.
        colour : (N, 3) float32
            Radiance of hit ``order[i]``.
        """
        # hits.x/y are relative to a multiple of the height field's tile, which
        # is also a multiple of the detail tile (both are powers of two texels
        # with a power-of-two texel ratio), so they address both textures.
        top = self.colour.n_levels - 1 + self._colour_offset
        # Mip level of the pixel footprint on the detail texture: distance / fx
        # across the view, and with mip_footprint "larger" (the GPU rule) the
        # larger of that and the footprint along the view.
        footprint = hits.distance / np.float32(self.view.fx)
        if self.params.mip_footprint == "larger":
            np.maximum(footprint, along_view_footprint(hits), out=footprint)
        level = np.log2(footprint)
        level += np.float32(-math.log2(self.detail.texel_m))
        np.clip(level, 0, top, out=level)
        plan = MipPlan.build(level)
        o = plan.order
        x = self.colour.wrap(np.take(hits.x, o))
        y = self.colour.wrap(np.take(hits.y, o))
        colour = plan.sample(self.colour, x, y, offset=self._colour_offset, wrapped=True)
        # The detail texture modulates the ground up to footprints of a colour
        # texel; beyond it fades out over one level (the colour texture has the
        # coarser variation itself), which saves reading its far levels.
        xd, yd = self.detail.wrap(x), self.detail.wrap(y)
        detail = plan.sample(self.detail, xd, yd, top=DETAIL_LEVELS, wrapped=True)
        for lv, a, b in plan.bounds:
            if lv == DETAIL_LEVELS - 1:
                detail[a:b] *= np.float32(DETAIL_LEVELS) - plan.level[a:b]
        haze = np.take(hits.distance, o)
        haze *= np.float32(-3.912 / self.visibility_m)
        np.exp(haze, out=haze)
        # colour * (1 + 0.28 detail) * haze + horizon * (1 - haze)
        detail *= np.float32(0.28)
        detail += np.float32(1.0)
        detail *= haze
        colour *= detail[:, None]
        colour += weighted_colour(1.0 - haze, self._horizon)
        return o, colour


def along_view_footprint(hits: TerrainHits) -> np.ndarray:
    """Ground footprint of each hit's pixel along the view (image rows), metres.

    The texture is mapped on the world ``(x, y)`` plane, so a pixel's footprint
    along its column is the horizontal distance between its hit and the next
    row's. Of the rows above and below, the nearer hit is taken: across an
    occlusion edge (a crest against a far slope) the other one jumps.
    Where the ground is seen at a grazing angle (hill crests, the far side of
    the valley floor) this is many times ``distance / fx`` (used with
    ``TerrainParams.mip_footprint = "larger"``).

    Returns
    -------
    (N,) float32
        Per hit; 0 where no neighbouring row is a hit.
    """
    h, w = hits.mask.shape
    x = np.full((h, w), np.nan, np.float32)
    y = np.full((h, w), np.nan, np.float32)
    x.reshape(-1)[hits.flat] = hits.x
    y.reshape(-1)[hits.flat] = hits.y
    step = np.full((h + 1, w), np.inf, np.float32)  # step[i]: rows i-1 and i
    step[1:h] = np.hypot(x[1:] - x[:-1], y[1:] - y[:-1])
    np.nan_to_num(step, copy=False, nan=np.inf)
    along = np.minimum(step[:-1], step[1:])  # the nearer neighbour
    along[~np.isfinite(along)] = 0.0
    return np.take(along.reshape(-1), hits.flat)


def _running_min(a: np.ndarray) -> np.ndarray:
    """``np.minimum.accumulate(a, axis=0)``; a loop over rows is twice as fast
    for these wide, short arrays."""
    out = np.empty_like(a)
    out[0] = a[0]
    for k in range(1, a.shape[0]):
        np.minimum(out[k - 1], a[k], out=out[k])
    return out


def _falsi(s_a, s_b, f_a, f_b):
    """Zero of the line through ``(s_a, f_a)`` and ``(s_b, f_b)``, clipped to the
    bracket (``f_a > 0 >= f_b``; degenerate brackets give ``s_a``)."""
    denom = f_a - f_b
    ok = denom > 1e-6
    lam = np.where(ok, f_a / np.where(ok, denom, 1.0), 0.0)
    return s_a + np.clip(lam, 0.0, 1.0).astype(np.float32) * (s_b - s_a)
