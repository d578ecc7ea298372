"""Sky colour, sun and aerial perspective (haze).

The sky is at infinity: for a camera that does not rotate it is a constant image,
computed once per sequence. Its colour blends a pale horizon into the zenith
blue over the first few degrees of elevation, with a forward-scattering glow
around the sun and the sun's disc.

Haze follows Koschmieder's law: a surface at distance ``d`` seen through air of
meteorological visibility ``V`` keeps ``T = exp(-3.912 d / V)`` of its own light
and takes ``1 - T`` of the horizon sky's, so a distant aircraft's contrast falls
with range as it does in reality (3.912 = -ln 0.02, the 2 % contrast threshold
that defines V).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from datasets.sim.params import SkyParams

#: Koschmieder's constant, -ln(0.02).
KOSCHMIEDER = 3.912
#: Angular radius of the sun, radians.
SUN_RADIUS = math.radians(0.27)


@dataclass(frozen=True)
class Sky:
    """The sky model of a `SkyParams`.

    Attributes
    ----------
    sun : (3,) ndarray
        Unit vector towards the sun (world).
    sun_colour : (3,) ndarray
        Direct sunlight, BGR.
    ambient : (3,) ndarray
        Light from the whole sky on an upward surface, BGR.
    """

    params: SkyParams

    @property
    def sun(self) -> np.ndarray:
        az, el = (
            math.radians(self.params.sun_azimuth_deg),
            math.radians(self.params.sun_elevation_deg),
        )
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])

    @property
    def sun_colour(self) -> np.ndarray:
        return np.array([0.90, 0.96, 1.0]) * self.params.sun_intensity

    @property
    def ambient(self) -> np.ndarray:
        return 0.5 * (
            0.5 * np.asarray(self.params.zenith_colour)
            + 0.5 * np.asarray(self.params.horizon_colour)
        )

    @property
    def horizon(self) -> np.ndarray:
        return np.asarray(self.params.horizon_colour, float)

    def colour(self, directions: np.ndarray, sun_disc: bool = True) -> np.ndarray:
        """Sky radiance along unit ``directions`` (..., 3) -> (..., 3) BGR float32."""
        d = np.asarray(directions, np.float32)
        dz = np.clip(d[..., 2], 0.0, 1.0)
        w = (1.0 - np.exp(-dz / np.float32(0.12)))[..., None]
        base = (
            self.horizon.astype(np.float32) * (1 - w)
            + np.asarray(self.params.zenith_colour, np.float32) * w
        )
        cos_sun = d @ self.sun.astype(np.float32)
        one_minus = np.maximum(1.0 - cos_sun, 0.0)
        glow = 0.30 * np.exp(-one_minus / 0.012) + 0.10 * np.exp(-one_minus / 0.2)
        out = base + glow[..., None] * self.sun_colour.astype(np.float32)
        if sun_disc:
            disc = cos_sun > math.cos(SUN_RADIUS)
            out[disc] = 4.0
        return out.astype(np.float32)

    def base(self, directions: np.ndarray) -> np.ndarray:
        """The horizon-to-zenith gradient of `colour` (no sun): (..., 3) float32."""
        return self.reflected(np.asarray(directions, np.float32)[..., 2])

    def colour_turned(self, rays: np.ndarray, base: np.ndarray, heading: float) -> np.ndarray:
        """`colour` of the float32 ``rays`` (..., 3) of a level view turned by
        ``heading`` (radians, about the vertical), from its gradient ``base``
        (`base`, which a turn does not change): the sun is turned into the
        rays' frame instead of turning every ray."""
        c, s = math.cos(heading), math.sin(heading)
        sun = self.sun
        local = np.array([c * sun[0] + s * sun[1], -s * sun[0] + c * sun[1], sun[2]], np.float32)
        cos_sun = rays @ local
        one_minus = np.maximum(np.float32(1.0) - cos_sun, np.float32(0.0))
        glow = np.float32(0.30) * np.exp(one_minus * np.float32(-1 / 0.012))
        glow += np.float32(0.10) * np.exp(one_minus * np.float32(-1 / 0.2))
        out = base + glow[..., None] * self.sun_colour.astype(np.float32)
        out[cos_sun > math.cos(SUN_RADIUS)] = 4.0
        return out

    def reflected(self, dz: np.ndarray) -> np.ndarray:
        """Sky radiance (without the sun) against the sine of elevation ``dz``,
        for reflections: (...,) -> (..., 3) float32."""
        dz = np.clip(np.asarray(dz, np.float32), 0.0, 1.0)
        w = (1.0 - np.exp(-dz / np.float32(0.12)))[..., None]
        return (
            self.horizon.astype(np.float32) * (1 - w)
            + np.asarray(self.params.zenith_colour, np.float32) * w
        )


def transmittance(distance_m: np.ndarray, visibility_m: float) -> np.ndarray:
    """Koschmieder transmittance ``exp(-3.912 d / V)`` (float32)."""
    d = np.asarray(distance_m, np.float32)
    return np.exp(d * np.float32(-KOSCHMIEDER / visibility_m)).astype(np.float32)
