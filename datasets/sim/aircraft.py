"""The intruder: a low-poly Cessna 172 sized mesh, its projection and rasterisation.

The mesh (body axes: ``x`` forward, ``y`` left, ``z`` up) has a tapered fuselage
with cabin and tail cone, a high wing with slight dihedral and taper, wing
struts, horizontal stabiliser, fin and fixed tricycle gear; it is scaled to the
`IntruderParams` length (8.28 m), wingspan (11 m) and height (2.72 m) exactly,
and posed along its velocity. Faces are flat-shaded: albedo times sky ambient
plus Lambert sunlight.

Rasterisation (SIMULATOR-NOTES.md): the front-facing triangles, clipped at a near
plane, are filled into a small patch around the projection at ``ss`` x
supersampling (``cv2.fillPoly`` with sub-pixel fixed-point vertices), nearer
faces painted over farther ones, and the patch is averaged down with
``cv2.INTER_AREA``: each pixel gets the fraction of it the aircraft covers, so a
2-px aircraft is a faint 2-px smudge. The truth box is the bounding box of the
projected (clipped) vertices, i.e. of the silhouette.

An opt-in propeller (`IntruderParams.propeller_rpm` > 0): two blades at the
nose, posed at each frame's instant (`propeller_angle_deg`, a function of the
simulation time only) and rasterised with the rest of the mesh
(`propeller_mesh`, `join`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from datasets.sim.params import IntruderParams
from datasets.sim.sky import Sky

#: Near clipping plane, metres in front of the camera.
NEAR_M = 0.3
#: Fixed-point fraction bits of the vertices handed to cv2.fillPoly.
SHIFT = 8
#: Largest supersampled patch, in samples (bounds memory at close range).
MAX_SAMPLES = 6_000_000

# Part ids: paint, trim, metal.
PAINT, TRIM, METAL = 0, 1, 2


def _loft(rings: list[np.ndarray], part: int, caps: bool = True):
    """Triangles of a convex-section loft through 4-vertex rings (closed by end
    caps unless ``caps`` is false)."""
    verts = np.concatenate(rings)
    tris = []
    for r in range(len(rings) - 1):
        a, b = 4 * r, 4 * (r + 1)
        for i in range(4):
            j = (i + 1) % 4
            tris += [(a + i, a + j, b + j), (a + i, b + j, b + i)]
    if caps:
        last = 4 * (len(rings) - 1)
        tris += [(0, 1, 2), (0, 2, 3), (last, last + 1, last + 2), (last, last + 2, last + 3)]
    return verts, np.array(tris), part


def _box(p0: np.ndarray, p1: np.ndarray, width: float, height: float, part: int):
    """A slender box from ``p0`` to ``p1`` (struts, gear legs)."""
    axis = np.asarray(p1, float) - np.asarray(p0, float)
    axis /= np.linalg.norm(axis)
    side = np.cross(axis, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(axis, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    up = np.cross(side, axis)
    ring = np.array(
        [
            -side * width / 2 - up * height / 2,
            side * width / 2 - up * height / 2,
            side * width / 2 + up * height / 2,
            -side * width / 2 + up * height / 2,
        ]
    )
    return _loft([ring + p0, ring + p1], part)


def _rect(x: float, hw: float, zb: float, zt: float, y0: float = 0.0) -> np.ndarray:
    return np.array([[x, y0 - hw, zb], [x, y0 + hw, zb], [x, y0 + hw, zt], [x, y0 - hw, zt]])


def _wing_half(sign: float):
    """One wing panel from the root (y = 0) to the tip, as a loft of two
    chordwise sections (leading/trailing edge, bottom/top)."""
    root = np.array([[0.7, 0.0, 0.80], [-0.9, 0.0, 0.80], [-0.9, 0.0, 0.94], [0.7, 0.0, 0.98]])
    tip = np.array([[0.45, 5.5, 1.00], [-0.75, 5.5, 1.00], [-0.75, 5.5, 1.08], [0.45, 5.5, 1.11]])
    tip[:, 1] *= sign
    # No root cap: the two panels meet at y = 0 and close the wing together.
    return _loft([root, tip], PAINT, caps=False)


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh in body axes.

    Attributes
    ----------
    vertices : (V, 3) float
        Metres.
    triangles : (T, 3) int
        Vertex indices, counter-clockwise seen from outside.
    parts : (T,) int
        `PAINT`, `TRIM` or `METAL` per triangle.
    normals : (T, 3) float
        Outward unit normals.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    parts: np.ndarray
    normals: np.ndarray


def cessna_mesh(params: IntruderParams) -> Mesh:
    """The intruder's mesh, scaled to ``params``' length, wingspan and height."""
    fuselage = _loft(
        [
            _rect(2.60, 0.10, -0.22, 0.02),
            _rect(2.25, 0.42, -0.52, 0.22),
            _rect(1.40, 0.54, -0.64, 0.42),
            _rect(0.80, 0.57, -0.68, 0.80),
            _rect(-0.90, 0.55, -0.64, 0.80),
            _rect(-1.80, 0.45, -0.46, 0.66),
            _rect(-5.45, 0.12, 0.02, 0.46),
            _rect(-5.68, 0.07, 0.10, 0.40),
        ],
        PAINT,
    )
    stabiliser = _loft(
        [
            np.array(
                [[-4.65, -1.7, 0.20], [-5.55, -1.7, 0.20], [-5.55, -1.7, 0.27], [-4.65, -1.7, 0.27]]
            ),
            np.array(
                [[-4.55, 1.7, 0.20], [-5.55, 1.7, 0.20], [-5.55, 1.7, 0.27], [-4.55, 1.7, 0.27]]
            ),
        ],
        TRIM,
    )
    fin = _loft(
        [
            np.array(
                [
                    [-4.40, -0.06, 0.40],
                    [-5.66, -0.06, 0.40],
                    [-5.66, 0.06, 0.40],
                    [-4.40, 0.06, 0.40],
                ]
            ),
            np.array(
                [
                    [-5.15, -0.04, 1.47],
                    [-5.62, -0.04, 1.47],
                    [-5.62, 0.04, 1.47],
                    [-5.15, 0.04, 1.47],
                ]
            ),
        ],
        TRIM,
    )
    parts = [fuselage, _wing_half(1.0), _wing_half(-1.0), stabiliser, fin]
    for sign in (1.0, -1.0):
        parts.append(_box([0.0, sign * 0.5, -0.50], [-0.1, sign * 2.6, 0.84], 0.10, 0.04, METAL))
        parts.append(
            _box([-0.35, sign * 0.5, -0.62], [-0.35, sign * 1.25, -1.00], 0.12, 0.05, METAL)
        )
        parts.append(
            _loft(
                [
                    _rect(-0.10, 0.08, -1.25, -0.85, sign * 1.25),
                    _rect(-0.60, 0.08, -1.25, -0.85, sign * 1.25),
                ],
                TRIM,
            )
        )
    parts.append(_box([1.70, 0.0, -0.55], [1.80, 0.0, -1.00], 0.08, 0.08, METAL))
    parts.append(_loft([_rect(2.02, 0.06, -1.25, -0.90), _rect(1.58, 0.06, -1.25, -0.90)], TRIM))

    vertices, triangles, part_ids, _normals = [], [], [], []
    base = 0
    for verts, tris, part in parts:
        tris = _outward(verts, tris)
        vertices.append(verts)
        triangles.append(tris + base)
        part_ids.append(np.full(len(tris), part))
        base += len(verts)
    v = np.concatenate(vertices)
    t = np.concatenate(triangles)
    lo, hi = v.min(axis=0), v.max(axis=0)
    scale = np.array([params.length_m, params.wingspan_m, params.height_m]) / (hi - lo)
    v = v * scale
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    n = np.cross(b - a, c - a)
    area = np.linalg.norm(n, axis=1)
    keep = area > 1e-9
    t, n, area = t[keep], n[keep], area[keep]
    return Mesh(v, t, np.concatenate(part_ids)[keep], n / area[:, None])


def _outward(verts: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """The triangles of a convex part, each wound counter-clockwise seen from
    outside (the part's vertex centroid is inside it)."""
    centre = verts.mean(axis=0)
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    n = np.cross(b - a, c - a)
    outward = np.einsum("ij,ij->i", n, (a + b + c) / 3 - centre) >= 0
    return np.where(outward[:, None], tris, tris[:, [0, 2, 1]])


#: Blade plan of the propeller, from the hub outwards: stations as fractions of
#: the tip radius and the chord there (metres). A McCauley fixed-pitch blade of a
#: Cessna 172 is about 13-14 cm at its widest, narrowing to the shank at the
#: spinner (about 16 cm in radius on a 1.9 m disc) and to a rounded tip.
BLADE_STATIONS = np.array([0.17, 0.5, 1.0])
BLADE_CHORDS_M = np.array([0.09, 0.14, 0.08])
#: Blade thickness (metres) and blade angle from the plane of rotation (degrees;
#: the geometric pitch of a 57-58 in fixed-pitch cruise propeller gives about
#: 18 deg at three quarters of the radius: atan(1.46 m / (2 pi 0.71 m))).
BLADE_THICKNESS_M = 0.02
BLADE_ANGLE_DEG = 18.0
#: The plane of the blades, metres behind the tip of the nose (the spinner).
PROPELLER_SETBACK_M = 0.08


def propeller_angle_deg(t: float | np.ndarray, params: IntruderParams) -> float | np.ndarray:
    """Angle of the first blade at simulation time ``t`` (seconds): degrees in
    [0, 360), clockwise from straight up seen from behind (body ``+z`` towards
    ``-y``), ``phase + 360 rpm t / 60``.

    A deterministic function of the time alone: frame ``k`` at 15 frames/s and
    2,400 rpm has the blades at ``960 k`` degrees, so two frames differ by 960
    deg, seen as 60 deg for the 180-deg symmetric pair (aliased).
    """
    turns = params.propeller_rpm / 60.0 * np.asarray(t, float)
    return np.mod(params.propeller_phase_deg + 360.0 * turns, 360.0)


def propeller_hub(body: Mesh) -> np.ndarray:
    """Centre of the propeller disc, body axes (m): on the nose's axis (the
    centre of the mesh's most forward vertices, the spinner),
    `PROPELLER_SETBACK_M` behind its tip."""
    x = body.vertices[:, 0]
    nose = body.vertices[x >= x.max() - 1e-9]
    hub = nose.mean(axis=0)
    hub[0] -= PROPELLER_SETBACK_M
    return hub


def propeller_mesh(body: Mesh, params: IntruderParams, angle_deg: float) -> Mesh:
    """The two blades of the propeller of ``body`` (`cessna_mesh`) with the first
    blade at ``angle_deg`` (`propeller_angle_deg`), body axes.

    Each blade is two convex segments lofted through rectangular sections at the
    `BLADE_STATIONS` of the tip radius ``propeller_diameter_m / 2``, the chord
    turned `BLADE_ANGLE_DEG` out of the plane of rotation (leading edge forward,
    in the direction of rotation). The tip sections lie exactly at the tip
    radius from `propeller_hub`, so the disc swept by the blades has the
    diameter ``propeller_diameter_m``.
    """
    hub = propeller_hub(body)
    radius = params.propeller_diameter_m / 2
    beta = np.radians(BLADE_ANGLE_DEG)
    fwd = np.array([1.0, 0.0, 0.0])
    parts = []
    for phi in np.radians(angle_deg) + np.array([0.0, np.pi]):
        radial = np.array([0.0, -np.sin(phi), np.cos(phi)])
        along = np.array([0.0, -np.cos(phi), -np.sin(phi)])  # direction of rotation
        chord = np.cos(beta) * along + np.sin(beta) * fwd
        normal = np.sin(-beta) * along + np.cos(beta) * fwd
        rings = []
        for station, width in zip(BLADE_STATIONS, BLADE_CHORDS_M):
            c, n = chord * width / 2, normal * BLADE_THICKNESS_M / 2
            centre = hub + radial * station * radius
            rings.append(np.array([centre - c - n, centre + c - n, centre + c + n, centre - c + n]))
        parts += [_loft(rings[i : i + 2], METAL) for i in range(len(rings) - 1)]
    vertices, triangles = [], []
    for verts, tris, _part in parts:
        triangles.append(_outward(verts, tris) + sum(len(v) for v in vertices))
        vertices.append(verts)
    v, t = np.concatenate(vertices), np.concatenate(triangles)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    n = np.cross(b - a, c - a)
    return Mesh(v, t, np.full(len(t), METAL), n / np.linalg.norm(n, axis=1)[:, None])


def join(a: Mesh, b: Mesh) -> Mesh:
    """One mesh of the triangles of ``a`` then those of ``b``."""
    return Mesh(
        np.concatenate([a.vertices, b.vertices]),
        np.concatenate([a.triangles, b.triangles + len(a.vertices)]),
        np.concatenate([a.parts, b.parts]),
        np.concatenate([a.normals, b.normals]),
    )


def attitude_from_velocity(velocity: np.ndarray) -> np.ndarray:
    """World-from-body rotation of an aircraft flying along ``velocity``, wings
    level (heading and flight-path angle from the velocity)."""
    v = np.asarray(velocity, float)
    fwd = v / np.linalg.norm(v)
    left = np.cross([0.0, 0.0, 1.0], fwd)
    if np.linalg.norm(left) < 1e-9:
        left = np.array([0.0, 1.0, 0.0])
    left /= np.linalg.norm(left)
    up = np.cross(fwd, left)
    return np.column_stack([fwd, left, up])


def face_colours(mesh: Mesh, r_wb: np.ndarray, params: IntruderParams, sky: Sky) -> np.ndarray:
    """Flat-shaded BGR colour of every triangle for the pose ``r_wb``: (T, 3)."""
    albedo = np.array([params.colour, params.trim_colour, (0.45, 0.45, 0.45)])[mesh.parts]
    n = mesh.normals @ r_wb.T
    lambert = np.clip(n @ sky.sun, 0.0, None)[:, None]
    up = 0.6 + 0.4 * n[:, 2:3]
    light = sky.ambient[None, :] * 1.1 * up + sky.sun_colour[None, :] * 0.85 * lambert
    return albedo * light


@dataclass
class Projection:
    """The intruder's front-facing triangles in one camera.

    Attributes
    ----------
    polygons : list of (M, 2) ndarray
        Pixel coordinates (corner origin) of each clipped triangle (3-5 vertices).
    depths : (P,) ndarray
        Mean camera depth of each polygon (painter's order).
    colours : (P, 3) ndarray
        BGR colour of each polygon.
    """

    polygons: list[np.ndarray]
    depths: np.ndarray
    colours: np.ndarray

    def bounds(self) -> tuple[float, float, float, float] | None:
        """Unclipped bounding box of the silhouette, or None if nothing is in front."""
        if not self.polygons:
            return None
        pts = np.concatenate(self.polygons)
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
        return float(x0), float(y0), float(x1), float(y1)

    def clipped_bounds(
        self, width: float, height: float
    ) -> tuple[float, float, float, float] | None:
        """Bounding box of the part of the silhouette inside the image
        ``[0, width] x [0, height]``, or None if none is.

        Each polygon is clipped to the image rectangle first: for an aircraft
        partly out of the frame this is the box of what the image shows, not
        the clipped box of the whole silhouette.
        """
        bounds = self.bounds()
        if bounds is None or bounds[2] <= 0 or bounds[3] <= 0:
            return None
        if bounds[0] >= width or bounds[1] >= height:
            return None
        if bounds[0] >= 0 and bounds[1] >= 0 and bounds[2] <= width and bounds[3] <= height:
            return bounds
        kept = [p for p in (_clip_rect(poly, width, height) for poly in self.polygons) if len(p)]
        if not kept:
            return None
        pts = np.concatenate(kept)
        x0, y0 = np.maximum(pts.min(axis=0), 0.0)
        x1, y1 = np.minimum(pts.max(axis=0), (width, height))
        if x1 <= x0 or y1 <= y0:
            return None
        return float(x0), float(y0), float(x1), float(y1)


def _clip_rect(poly: np.ndarray, width: float, height: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a 2-D polygon to ``[0, width] x [0, height]``."""
    pts = poly
    for axis, limit, keep_below in (
        (0, 0.0, False),
        (0, width, True),
        (1, 0.0, False),
        (1, height, True),
    ):
        if len(pts) == 0:
            break
        out = []
        n = len(pts)
        for i in range(n):
            p, q = pts[i], pts[(i + 1) % n]
            pin = p[axis] <= limit if keep_below else p[axis] >= limit
            qin = q[axis] <= limit if keep_below else q[axis] >= limit
            if pin:
                out.append(p)
            if pin != qin:
                t = (limit - p[axis]) / (q[axis] - p[axis])
                out.append(p + t * (q - p))
        pts = np.array(out).reshape(-1, 2)
    return pts


def _clip_near(poly: np.ndarray, near: float) -> np.ndarray:
    """Sutherland-Hodgman clip of a camera-space polygon to ``z >= near``."""
    out = []
    n = len(poly)
    for i in range(n):
        p, q = poly[i], poly[(i + 1) % n]
        pin, qin = p[2] >= near, q[2] >= near
        if pin:
            out.append(p)
        if pin != qin:
            t = (near - p[2]) / (q[2] - p[2])
            out.append(p + t * (q - p))
    return np.array(out)


def project_mesh(
    mesh: Mesh,
    colours: np.ndarray,
    position: np.ndarray,
    r_wb: np.ndarray,
    r_wc: np.ndarray,
    camera: np.ndarray,
    k: np.ndarray,
) -> Projection:
    """Project the mesh posed at ``position`` / ``r_wb`` into a camera."""
    world = np.asarray(position, float) + mesh.vertices @ r_wb.T
    cam = (world - camera) @ r_wc
    tri = cam[mesh.triangles]  # (T, 3, 3)
    normal = mesh.normals @ r_wb.T @ r_wc  # camera-frame normals
    front = np.einsum("ij,ij->i", normal, tri[:, 0]) < 0
    z = tri[..., 2]
    keep = front & (z.max(axis=1) >= NEAR_M)
    polygons, depths, cols = [], [], []
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    inside = keep & (z.min(axis=1) >= NEAR_M)
    if np.array_equal(inside, keep):  # nothing crosses the near plane: vectorised
        t = tri[keep]
        xy = np.stack([fx * t[..., 0] / t[..., 2] + cx, fy * t[..., 1] / t[..., 2] + cy], axis=-1)
        return Projection(list(xy), t[..., 2].mean(axis=1), colours[keep].reshape(-1, 3))
    for i in np.flatnonzero(keep):
        poly = tri[i] if inside[i] else _clip_near(tri[i], NEAR_M)
        if len(poly) < 3:
            continue
        xy = np.column_stack([fx * poly[:, 0] / poly[:, 2] + cx, fy * poly[:, 1] / poly[:, 2] + cy])
        polygons.append(xy)
        depths.append(float(poly[:, 2].mean()))
        cols.append(colours[i])
    return Projection(polygons, np.array(depths), np.array(cols).reshape(-1, 3))


@dataclass
class Raster:
    """The rasterised intruder over an integer pixel box.

    Attributes
    ----------
    box : (int, int, int, int)
        ``(x0, y0, x1, y1)`` pixel bounds of the patch (inside the image).
    coverage : (h, w) float32
        Fraction of each pixel the aircraft covers.
    colour : (h, w, 3) float32
        Premultiplied colour (colour times coverage).
    """

    box: tuple[int, int, int, int]
    coverage: np.ndarray
    colour: np.ndarray


def supersampling(width: float, height: float) -> int:
    """Supersampling factor for a silhouette of ``width`` x ``height`` pixels:
    at least 16 samples across small targets, 4 in general, fewer only where
    the patch would exceed `MAX_SAMPLES`."""
    size = max(width, height, 1e-3)
    ss = int(np.clip(np.ceil(32.0 / size), 4, 16))
    limit = int(np.sqrt(MAX_SAMPLES / max((width + 2) * (height + 2), 1.0)))
    return max(1, min(ss, limit))


def rasterise(proj: Projection, size: tuple[int, int]) -> Raster | None:
    """Rasterise a projection into an image of ``size = (width, height)``.

    Returns None if the silhouette misses the image.
    """
    bounds = proj.bounds()
    if bounds is None:
        return None
    width, height = size
    x0 = max(int(np.floor(bounds[0])), 0)
    y0 = max(int(np.floor(bounds[1])), 0)
    x1 = min(int(np.ceil(bounds[2])), width)
    y1 = min(int(np.ceil(bounds[3])), height)
    if x1 <= x0 or y1 <= y0:
        return None
    ss = supersampling(x1 - x0, y1 - y0)
    w, h = x1 - x0, y1 - y0
    patch = np.zeros((h * ss, w * ss, 4), np.float32)
    scale = float(ss * (1 << SHIFT))
    for i in np.argsort(-proj.depths, kind="stable"):  # far faces first
        # Supersample j has its centre at patch coordinate (j + 0.5) / ss, which
        # is OpenCV's integer coordinate j.
        pts = (proj.polygons[i] - (x0, y0)) * scale - 0.5 * (1 << SHIFT)
        pts = np.round(pts).astype(np.int32)
        b, g, r = proj.colours[i]
        cv2.fillPoly(patch, [pts], (float(b), float(g), float(r), 1.0), cv2.LINE_8, SHIFT)
    if ss > 1:
        patch = cv2.resize(patch, (w, h), interpolation=cv2.INTER_AREA)
    coverage = np.clip(patch[..., 3], 0.0, 1.0)
    return Raster((x0, y0, x1, y1), coverage, patch[..., :3])
