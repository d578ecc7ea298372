"""Clouds: a broken layer above the ownship, and scattered clouds near its level.

The layer is a soft-edged deck on a sphere `CloudParams.layer_height_m` above the
surface: like the sea, its per-pixel distance is constant for a level camera in
level flight, so only a density texture is read per frame (at the mip level of
the footprint). Its alpha rises smoothly from the density threshold that gives
the requested cover, and its colour darkens towards the thick cores, as a cloud
base seen from below.

Scattered clouds are soft sprites on world-fixed vertical planes across the track
(normal to ``+x``): planar objects, so each is drawn with the exact homography of
its plane and moves in the image as a real object at its distance does. Their
alpha is what hides an intruder behind them, and the truth's visible fraction
uses the same alpha. No cloud comes within `track_clearance_m` (plus its radius)
of the ownship's track, so the ownship never flies through one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from datasets.sim.params import CloudParams
from datasets.sim.sky import Sky, transmittance
from datasets.sim.textures import (
    RowPlan,
    TiledTexture,
    spectral_noise,
    spectrum_levels,
    weighted_colour,
)
from datasets.sim.textures import smoothstep as _smoothstep
from datasets.sim.view import LevelView

#: Texels across a sprite texture.
SPRITE_TEXELS = 128
#: Sprite textures per world (each cloud picks one).
SPRITE_VARIANTS = 8
#: Corners of a sprite texture in OpenCV texel coordinates (homogeneous).
_SPRITE_CORNERS = np.array(
    [
        [-0.5, -0.5, 1.0],
        [SPRITE_TEXELS - 0.5, -0.5, 1.0],
        [-0.5, SPRITE_TEXELS - 0.5, 1.0],
        [SPRITE_TEXELS - 0.5, SPRITE_TEXELS - 0.5, 1.0],
    ]
)
#: Clouds nearer than this (metres, along the optical axis) are not drawn.
NEAR_M = 20.0


def layer_distance(rays: np.ndarray, height: float, layer: float, earth_radius: float):
    """Distance along unit ``rays`` from a camera at ``height`` to the layer sphere
    ``layer`` metres above the surface (camera below it); ``inf`` for rays that
    point down."""
    dz = np.asarray(rays, float)[..., 2]
    big = earth_radius + height
    b = big * dz
    c = big * big - (earth_radius + layer) ** 2  # < 0: inside the sphere
    t = -b + np.sqrt(b * b - c)
    return np.where(dz > 0, t, np.inf)


@dataclass
class CloudTextures:
    """The shareable random content of a cloudy world."""

    density: TiledTexture  # layer density, unit RMS
    threshold: float  # density above which the layer is cloud (sets the cover)
    softness: float  # density range of the soft edge
    sprites: np.ndarray  # (V, S, S, 2) float32: alpha, brightness


def cloud_textures(params: CloudParams, rng: np.random.Generator) -> CloudTextures:
    """Synthesise the layer's density texture and the sprite textures."""
    n = 512
    spectrum = spectral_noise(n, rng, exponent=1.7, k_min=2.0)
    levels = spectrum_levels(spectrum, 10)
    texel = params.layer_scale_m * 8 / n  # cells of layer_scale_m: 8 per tile
    threshold = float(np.quantile(levels[0], 1.0 - params.layer_cover))
    sprites = np.stack([_sprite(rng) for _ in range(SPRITE_VARIANTS)])
    return CloudTextures(TiledTexture(levels, texel), threshold, 0.6, sprites)


def _sprite(rng: np.random.Generator) -> np.ndarray:
    """One cumulus sprite: a cluster of soft puffs with a flat base, fractal edges.

    Returns (S, S, 2): alpha in [0, 1] and brightness (sun-lit top, grey base).
    """
    s = SPRITE_TEXELS
    c = (np.arange(s) + 0.5) / s * 2.0 - 1.0  # plane coordinates in radii
    a, b = np.meshgrid(c, c)  # a right, b down
    puff = np.zeros((s, s))
    for _ in range(int(rng.integers(5, 10))):
        pa = rng.uniform(-0.5, 0.5)
        pb = rng.uniform(-0.35, 0.25)
        r = rng.uniform(0.2, 0.42)
        puff = np.maximum(puff, 1.0 - ((a - pa) ** 2 + (b - pb) ** 2) / r**2)
    noise = np.fft.ifft2(spectral_noise(s, rng, exponent=1.3, k_min=2.0)).real
    base_cut = _smoothstep((0.45 - b) / 0.12)  # flat cloud base
    alpha = _smoothstep((puff + 0.25 * noise) / 0.35) * base_cut
    edge = _smoothstep((1.0 - np.hypot(a, b)) / 0.1)  # stays inside its square
    alpha *= edge
    bright = 1.0 - 0.4 * _smoothstep((b + 0.2) / 0.7) + 0.08 * noise
    return np.dstack([alpha, np.clip(bright, 0.3, 1.1)]).astype(np.float32)


@dataclass(frozen=True)
class CloudSprite:
    """One scattered cloud: centre (world, metres), radius (metres), texture."""

    x: float
    y: float
    z: float
    radius: float
    variant: int


def scatter_clouds(
    params: CloudParams,
    own_height: float,
    x_range: tuple[float, float],
    y_half: float,
    rng: np.random.Generator,
) -> list[CloudSprite]:
    """Scatter clouds at `scattered_per_km2` over ``x_range`` x ``[-y_half, y_half]``,
    none within `track_clearance_m` of the track (``y = 0``)."""
    area = (x_range[1] - x_range[0]) * 2 * y_half / 1e6
    count = int(rng.poisson(params.scattered_per_km2 * area))
    xs = rng.uniform(x_range[0], x_range[1], count)
    ys = rng.uniform(-y_half, y_half, count)
    rs = rng.uniform(*params.scattered_radius_m, count)
    zs = own_height + rng.uniform(*params.scattered_band_m, count)
    vs = rng.integers(0, SPRITE_VARIANTS, count)
    keep = np.abs(ys) > rs + params.track_clearance_m
    return [
        CloudSprite(float(x), float(y), float(z), float(r), int(v))
        for x, y, z, r, v, k in zip(xs, ys, zs, rs, vs, keep)
        if k
    ]


def sprite_homography(
    sprite: CloudSprite, r_wc: np.ndarray, camera: np.ndarray, k: np.ndarray
) -> np.ndarray:
    """Homography from sprite texel coordinates (OpenCV convention) to pixel
    coordinates (corner origin) of a camera.

    The sprite lies in the plane ``x = sprite.x``; texel ``(j, i)`` is the point
    ``centre + a (0, -1, 0) + b (0, 0, -1)`` with ``a, b`` running over
    ``[-radius, radius]`` (``a`` to the right and ``b`` down for a camera looking
    along ``+x``).
    """
    r_cw = r_wc.T
    e1 = r_cw @ np.array([0.0, -1.0, 0.0])
    e2 = r_cw @ np.array([0.0, 0.0, -1.0])
    c = r_cw @ (np.array([sprite.x, sprite.y, sprite.z]) - camera)
    texel = 2.0 * sprite.radius / SPRITE_TEXELS
    # Texel index j (centre at j in OpenCV's convention) -> a = (j + 0.5) texel - r.
    a_of = np.array(
        [
            [texel, 0.0, 0.5 * texel - sprite.radius],
            [0.0, texel, 0.5 * texel - sprite.radius],
            [0.0, 0.0, 1.0],
        ]
    )
    return k @ np.column_stack([e1, e2, c]) @ a_of


class Clouds:
    """Renders the layer and the scattered clouds into a level canvas.

    Parameters
    ----------
    params : CloudParams
        Cover, sizes and visibility.
    sky : Sky
        Lighting and haze colour.
    view : LevelView
        The canvas geometry.
    camera_height : float
        Camera height above the surface (constant in level flight).
    earth_radius : float
        Radius of the earth.
    textures : CloudTextures
        The shareable random content.
    sprites : list of CloudSprite
        The scattered clouds.
    """

    def __init__(
        self,
        params: CloudParams,
        sky: Sky,
        view: LevelView,
        camera_height: float,
        earth_radius: float,
        textures: CloudTextures,
        sprites: list[CloudSprite],
    ) -> None:
        self.params = params
        self.view = view
        self.textures = textures
        self.sprites = sprites
        self._centres = np.array([[c.x, c.y, c.z] for c in sprites], float).reshape(-1, 3)
        self._radii = np.array([c.radius for c in sprites], float)
        self._horizon = sky.horizon.astype(np.float32)
        lit = sky.ambient * 1.3 + sky.sun_colour * 0.55 * max(sky.sun[2], 0.0)
        self._white = np.clip(lit, 0.0, 1.0).astype(np.float32)
        # The layer is seen by the rows above the level line; near the horizon
        # its distance makes the haze hide it, so the block stops where the
        # transmittance falls below 0.2 %.
        t = layer_distance(view.rays, camera_height, params.layer_height_m, earth_radius)
        haze = np.exp(-3.912 * np.where(np.isfinite(t), t, 1e12) / params.visibility_m)
        rows = np.flatnonzero((haze > 2e-3).any(axis=1))
        self.rows = min(2 * ((int(rows[-1]) + 2) // 2), view.height) if rows.size else 0
        self.layer_distance = np.where(np.isfinite(t[: self.rows]), t[: self.rows], np.inf).astype(
            np.float32
        )
        # The layer is soft and far: it is shaded on a half-resolution grid (the
        # centres of 2 x 2 pixel blocks) and interpolated up, a quarter of the
        # work for an image that differs by less than the optics blur.
        hw, hh = (view.width + 1) // 2, self.rows // 2
        xs = (2.0 * np.arange(hw) + 1.0 - view.cx) / view.fx
        ys = (2.0 * np.arange(hh) + 1.0 - view.cy) / view.fy
        gx, gy = np.meshgrid(xs, ys)
        cam = np.stack([gx, gy, np.ones_like(gx)], axis=-1)
        cam /= np.linalg.norm(cam, axis=-1, keepdims=True)
        d = cam @ view.r_wc.T
        th = layer_distance(d, camera_height, params.layer_height_m, earth_radius)
        th = np.where(np.isfinite(th), th, 1e12)
        footprint = 2.0 * th / view.fx / np.sqrt(np.clip(d[..., 2], 1e-3, 1.0))
        level = textures.density.level_of(footprint)
        self._plan = RowPlan.build(level.mean(axis=1) if hh else np.zeros(0))
        self._offset_x = (d[..., 0] * th).astype(np.float32)
        self._offset_y = (d[..., 1] * th).astype(np.float32)
        self._haze = transmittance(th, params.visibility_m)
        self.k = view.k

    # -- the layer -------------------------------------------------------------
    def layer(self, camera_xy: np.ndarray, heading: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Alpha (rows, W) and hazed colour (rows, W, 3) of the layer over the
        top `rows` rows of the canvas; ``heading`` (radians) turns the view the
        layer was built for about the vertical (its per-pixel distances and
        haze do not change, the hits' world offsets turn with it)."""
        tex = self.textures
        tile = tex.density.tile_m
        ox, oy = self._offset_x, self._offset_y
        if heading != 0.0:
            c, s = np.float32(math.cos(heading)), np.float32(math.sin(heading))
            ox, oy = c * ox - s * oy, s * ox + c * oy
        x = ox + np.float32(np.mod(camera_xy[0], tile))
        y = oy + np.float32(np.mod(camera_xy[1], tile))
        dens = self._plan.sample(tex.density, x, y)
        excess = (dens - np.float32(tex.threshold)) * np.float32(1.0 / tex.softness)
        half = np.empty((*dens.shape, 4), np.float32)
        half[..., 0] = _smoothstep(excess)
        shade = (1.0 - 0.35 * _smoothstep(excess * 0.5 - 0.5)).astype(np.float32)
        h = self._haze
        lit = weighted_colour(shade * h, self._white)
        half[..., 1:] = lit + weighted_colour(1.0 - h, self._horizon)
        full = cv2.resize(half, (self.view.width, self.rows), interpolation=cv2.INTER_LINEAR)
        return full[..., 0], full[..., 1:]

    def composite_layer(
        self, canvas: np.ndarray, depth: np.ndarray, camera: np.ndarray, heading: float = 0.0
    ) -> None:
        """Draw the layer over ``canvas`` (H, W, 3) where nothing nearer is drawn
        (``heading``: see `layer`)."""
        if self.rows == 0:
            return
        alpha, colour = self.layer(camera[:2], heading)
        alpha *= depth[: self.rows] > self.layer_distance
        a = alpha[..., None]
        region = canvas[: self.rows]
        region *= 1.0 - a
        region += colour * a

    # -- scattered clouds --------------------------------------------------------
    def visible_sprites(self, r_wc: np.ndarray, camera: np.ndarray) -> list[tuple[float, int]]:
        """``(distance, index)`` of the sprites that can show in the canvas, far
        first: in front of the near plane, inside the view frustum (with their
        radius), and nearer than the visibility (beyond it the haze leaves them
        less than 2 % contrast, Koschmieder's definition of visibility)."""
        if not self.sprites:
            return []
        rel = self._centres - camera
        cam = rel @ r_wc
        dist = np.linalg.norm(rel, axis=1)
        z = cam[:, 2]
        r = self._radii * 1.5  # the square's half-diagonal
        v = self.view
        ok = (z - self._radii > NEAR_M) & (dist < self.params.visibility_m)
        with np.errstate(divide="ignore", invalid="ignore"):
            x = v.fx * cam[:, 0] / z + v.cx
            y = v.fy * cam[:, 1] / z + v.cy
            rp = v.fx * r / np.maximum(z - r, NEAR_M)
        ok &= (x + rp > 0) & (x - rp < v.width) & (y + rp > 0) & (y - rp < v.height)
        idx = np.flatnonzero(ok)
        order = idx[np.argsort(-dist[idx], kind="stable")]
        return [(float(dist[i]), int(i)) for i in order]

    def homographies(
        self, indices: list[int], r_wc: np.ndarray, camera: np.ndarray, k: np.ndarray
    ) -> np.ndarray:
        """`sprite_homography` of several sprites at once: (N, 3, 3)."""
        idx = np.asarray(indices, int)
        r_cw = r_wc.T
        plane = k @ r_cw @ np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, -1.0]])  # K R [e1 e2]
        centre = (self._centres[idx] - camera) @ (k @ r_cw).T  # K R (c - camera)
        radius = self._radii[idx]
        texel = 2.0 * radius / SPRITE_TEXELS
        offset = 0.5 * texel - radius
        out = np.empty((idx.size, 3, 3))
        out[:, :, 0] = plane[:, 0] * texel[:, None]
        out[:, :, 1] = plane[:, 1] * texel[:, None]
        out[:, :, 2] = (plane[:, 0] + plane[:, 1]) * offset[:, None] + centre
        return out

    def sprite_patch(
        self,
        index: int,
        r_wc: np.ndarray,
        camera: np.ndarray,
        k: np.ndarray,
        box: tuple[int, int, int, int],
        h: np.ndarray | None = None,
    ) -> tuple[np.ndarray, tuple[int, int, int, int]] | None:
        """Alpha and brightness of sprite ``index`` where it overlaps the pixel box
        ``(x0, y0, x1, y1)`` of a camera.

        Returns
        -------
        patch : (h, w, 2) float32
            Alpha and brightness over ``sub``.
        sub : (int, int, int, int)
            The part of ``box`` the sprite's square covers.

        None if the sprite does not reach the box.
        """
        sp = self.sprites[index]
        if h is None:
            h = sprite_homography(sp, r_wc, camera, k)
        proj = _SPRITE_CORNERS @ h.T
        if np.any(proj[:, 2] <= 0):
            return None
        xy = proj[:, :2] / proj[:, 2:]
        x0 = max(box[0], int(np.floor(xy[:, 0].min())))
        y0 = max(box[1], int(np.floor(xy[:, 1].min())))
        x1 = min(box[2], int(np.ceil(xy[:, 0].max())))
        y1 = min(box[3], int(np.ceil(xy[:, 1].max())))
        if x1 <= x0 or y1 <= y0:
            return None
        # Destination pixel (column c, row r) of the sub-box has its centre at
        # (x0 + c + 0.5, y0 + r + 0.5), which OpenCV calls (c, r).
        to_sub = np.array([[1.0, 0.0, -0.5 - x0], [0.0, 1.0, -0.5 - y0], [0.0, 0.0, 1.0]])
        patch = cv2.warpPerspective(
            self.textures.sprites[sp.variant],
            to_sub @ h,
            (x1 - x0, y1 - y0),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=0,
        )
        return patch, (x0, y0, x1, y1)

    def composite_sprite(
        self,
        index: int,
        distance: float,
        canvas: np.ndarray,
        depth: np.ndarray,
        r_wc: np.ndarray,
        camera: np.ndarray,
        h: np.ndarray | None = None,
    ) -> None:
        """Draw sprite ``index`` (at ``distance``) over ``canvas`` where nothing
        nearer (``depth``) is drawn (``h``: its homography, if computed)."""
        hgt, wid = canvas.shape[:2]
        found = self.sprite_patch(index, r_wc, camera, self.k, (0, 0, wid, hgt), h)
        if found is None:
            return
        p, (x0, y0, x1, y1) = found
        region = canvas[y0:y1, x0:x1]
        alpha = p[..., 0] * (depth[y0:y1, x0:x1] > distance)
        t = math.exp(-3.912 * distance / self.params.visibility_m)
        # region += alpha (colour - region), colour = brightness * white * t + horizon * (1 - t)
        colour = p[..., 1:2] * (self._white * np.float32(t))
        colour += self._horizon * np.float32(1.0 - t)
        colour -= region
        colour *= alpha[..., None]
        region += colour

    def transmittance_over(
        self,
        box: tuple[int, int, int, int],
        nearer_than: float,
        r_wc: np.ndarray,
        camera: np.ndarray,
        k: np.ndarray,
    ) -> np.ndarray:
        """Fraction of light passing all scattered clouds nearer than
        ``nearer_than`` over the pixel box: (h, w) float32."""
        out = np.ones((box[3] - box[1], box[2] - box[0]), np.float32)
        for dist, i in self.visible_sprites(r_wc, camera):
            if dist >= nearer_than:
                continue
            found = self.sprite_patch(i, r_wc, camera, k, box)
            if found is not None:
                patch, (x0, y0, x1, y1) = found
                sub = out[y0 - box[1] : y1 - box[1], x0 - box[0] : x1 - box[0]]
                sub *= 1.0 - patch[..., 0]
        return out
