"""A rendered world: sky, surface, clouds and the intruder, composited per frame.

A `Scene` holds everything of one environment that does not change during a
sequence (textures, per-pixel geometry of the level view, the sky image) and is
shared by the nine encounters of that environment (`scene_for` caches it). Per
frame, `Scene.render` composites back to front in the level canvas:

1. sky (constant image);
2. the surface (sea or terrain), with its per-pixel distance as depth buffer;
3. the cloud layer, where nothing nearer is drawn (it lies above everything
   near the flight level, so it is behind the intruder and the sprites);
4. scattered clouds and the intruder in order of distance, each hidden where the
   depth buffer is nearer (terrain in front of it);

then applies the camera's rotation relative to the level view as one homography
(only when there is one: mounting pitch/roll or jitter).

The same functions give the truth without rendering a frame
(`Scene.intruder_truth`): the box from the projected mesh in the real camera,
the visible fraction from the supersampled coverage that the terrain and the
clouds in front let through.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from datasets.model import Camera
from datasets.sim.aircraft import (
    Mesh,
    Projection,
    Raster,
    attitude_from_velocity,
    cessna_mesh,
    face_colours,
    join,
    project_mesh,
    propeller_angle_deg,
    propeller_mesh,
    rasterise,
)
from datasets.sim.clouds import Clouds, cloud_textures, scatter_clouds
from datasets.sim.geometry import BODY_FROM_CAMERA, body_rotation, rot_z
from datasets.sim.params import FT, SimParams
from datasets.sim.sea import Sea, wave_texture
from datasets.sim.sky import Sky, transmittance
from datasets.sim.terrain import Terrain, terrain_textures
from datasets.sim.view import LevelView
from plumbing.pixels import homography_to_opencv


def derive_seed(seed: int, *key: str) -> np.random.SeedSequence:
    """A seed sequence for the named stream ``key`` of a config seed.

    The key is hashed with SHA-256 (not Python's salted ``hash``), so streams are
    the same on every machine and independent of each other.
    """
    digest = hashlib.sha256("/".join(key).encode()).digest()
    words = [int.from_bytes(digest[i : i + 4], "little") for i in range(0, 16, 4)]
    return np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(seed) >> 32, *words])


def derive_rng(seed: int, *key: str) -> np.random.Generator:
    """A generator for the named stream ``key`` (see `derive_seed`)."""
    return np.random.default_rng(derive_seed(seed, *key))


def sim_camera(params: SimParams) -> Camera:
    """The camera of the resolved profile (``quick`` replaces the image size)."""
    cam = params.camera
    width, height = (cam.width, cam.height)
    if params.profile == "quick":
        width, height = params.quick.width, params.quick.height
    return Camera.from_fov(width, height, cam.hfov_deg, cam.fps)


def mount_rotation(params: SimParams, jitter: np.ndarray | None = None) -> np.ndarray:
    """Body-from-camera-mount rotation: mounting angles, then jitter (radians)."""
    cam = params.camera
    r = body_rotation(
        math.radians(cam.roll_deg), math.radians(cam.pitch_deg), math.radians(cam.yaw_deg)
    )
    if jitter is not None:
        r = r @ body_rotation(*jitter)
    return r


@dataclass(frozen=True)
class Pose:
    """The camera at one instant.

    Attributes
    ----------
    t : float
        Simulation time (s).
    position, velocity : (3,) ndarray
        Ownship (camera) position and velocity, world frame.
    attitude : (3,) ndarray
        Ownship roll, pitch, yaw (radians).
    r_wc : (3, 3) ndarray
        World-from-camera rotation of the real camera (mounting and jitter).
    bank_pitch : (float, float)
        Roll and pitch of the flight path (a manoeuvre's bank and flight-path
        angle, radians, without jitter); (0, 0) in level flight. The level view
        of the frame looks along ``attitude[2]`` from ``position``'s height.
    envelope : (float, float)
        The largest ``|roll|`` and ``|pitch|`` of the flight over its
        sequence: the level canvas's margin covers them, so it keeps its size
        (and per-pixel geometry) through the manoeuvre.
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    r_wc: np.ndarray
    bank_pitch: tuple[float, float] = (0.0, 0.0)
    envelope: tuple[float, float] = (0.0, 0.0)


def camera_pose(
    params: SimParams,
    t: float,
    position,
    velocity,
    jitter: np.ndarray | None = None,
    body: np.ndarray | None = None,
    flight: np.ndarray | None = None,
    envelope: tuple[float, float] = (0.0, 0.0),
) -> Pose:
    """The camera pose in straight and level flight along ``velocity``, with the
    camera mounting of ``params``, optional camera jitter angles (radians,
    relative to the mount) and optional body attitude offsets ``body`` (roll,
    pitch, yaw radians, `datasets.sim.jitter`: the airframe's own motion).
    ``Pose.attitude`` stays the level track attitude (the level view's
    reference); the body attitude is ``attitude + body``. ``flight`` (roll,
    pitch, yaw radians, `datasets.sim.encounter.Track.attitude_at`) is a
    manoeuvring flight's attitude: the body attitude is then ``flight + body``
    and ``Pose.attitude`` its heading ``(0, 0, flight yaw)``."""
    velocity = np.asarray(velocity, float)
    if flight is not None:
        roll, pitch, yaw = (float(a) for a in flight)
        b = np.zeros(3) if body is None else np.asarray(body, float)
        r_wb = body_rotation(roll + b[0], pitch + b[1], yaw + b[2])
        r_wc = r_wb @ mount_rotation(params, jitter) @ BODY_FROM_CAMERA
        return Pose(
            float(t),
            np.asarray(position, float),
            velocity,
            np.array([0.0, 0.0, yaw]),
            r_wc,
            (roll, pitch),
            envelope,
        )
    yaw = math.atan2(velocity[1], velocity[0])
    if body is None:
        r_wb = body_rotation(0.0, 0.0, yaw)
    else:
        r_wb = body_rotation(float(body[0]), float(body[1]), yaw + float(body[2]))
    r_wc = r_wb @ mount_rotation(params, jitter) @ BODY_FROM_CAMERA
    return Pose(float(t), np.asarray(position, float), velocity, np.array([0.0, 0.0, yaw]), r_wc)


@dataclass(frozen=True)
class IntruderState:
    """The intruder at one instant: position (world), world-from-body rotation
    and, with a propeller (`IntruderParams.propeller_rpm` > 0), the angle of its
    first blade in degrees (`datasets.sim.aircraft.propeller_angle_deg`; None:
    no propeller)."""

    position: np.ndarray
    r_wb: np.ndarray
    propeller_deg: float | None = None


@dataclass(frozen=True)
class IntruderTruth:
    """Truth of the intruder in one frame (see `datasets.truth`)."""

    box: tuple[float, float, float, float]
    range_m: float
    visible: float


@dataclass
class ViewState:
    """Everything of a scene that depends on the level view: its canvas (heading,
    size), the camera height, and the per-pixel geometry built on them.

    In level flight one state serves the whole sequence (`Scene.default`); a
    manoeuvring frame gets the state of its own heading, height and bank
    (`Scene.state`), so the sky, sea, terrain and cloud layer are exact for
    every frame's pose.

    Attributes
    ----------
    view : LevelView
    margin : (int, int)
        Canvas margin around the final image, pixels.
    height : float
        Camera height above the surface datum (sea level, valley floor), m.
    needs_warp : bool
        Whether the real camera is rotated against the level view.
    sky_image : (H, W, 3) float32
    sea, terrain, clouds
        The surface and cloud renderers of this view (None where absent).
    sea_depth : (H, W) float32 or None
        Distance of the sea per canvas pixel (``inf``: sky).
    turn : float
        Heading (radians) by which the sea and the cloud layer, built for a view
        along ``+x``, are turned when shaded (0: built for `view` itself). The
        per-pixel geometry of a level view does not change with its heading
        except for a rotation about the vertical, so a turn at constant height
        reuses it.
    """

    view: LevelView
    margin: tuple[int, int]
    height: float
    needs_warp: bool
    sky_image: np.ndarray
    sea: Sea | None
    terrain: Terrain | None
    clouds: Clouds | None
    sea_depth: np.ndarray | None
    turn: float = 0.0


class Scene:
    """The static part of one environment (see the module docstring).

    Parameters
    ----------
    params : SimParams
        All parameters (only the world, camera, ownship, intruder and sensor
        parts matter here).
    environment : str
        ``ocean`` or ``mountains``.
    clouds : str
        ``no`` or ``yes``.
    seed : int
        The config seed; the scene's random content comes from streams named
        after the environment, so ``clouds = yes`` and ``no`` share the surface.
    """

    def __init__(self, params: SimParams, environment: str, clouds: str, seed: int) -> None:
        if environment not in ("ocean", "mountains"):
            raise ValueError(f"environment {environment!r} is not one of ocean, mountains")
        if clouds not in ("no", "yes"):
            raise ValueError(f"clouds {clouds!r} is not one of no, yes")
        self.params = params
        self.environment = environment
        self.cloudy = clouds == "yes"
        self.camera = sim_camera(params)
        world = params.world
        self.sky = Sky(world.sky)
        self.visibility = world.clouds.visibility_m if self.cloudy else world.visibility_m
        self.height = params.ownship.height_ft * FT
        self.k_final = self.camera.K
        self._earth_radius = world.earth_radius_m
        if environment == "ocean":
            self._waves = _wave_texture(world.sea, seed)
        else:
            self._terrain_textures = _terrain_textures(world.terrain, world.sky, seed)
        self._sprites: list = []
        if self.cloudy:
            self._cloud_textures = _cloud_textures(world.clouds, environment, seed)
            self._sprites = scatter_clouds(
                world.clouds,
                self.height,
                (-3000.0, 45000.0),
                16000.0,
                derive_rng(seed, environment, "clouds", "scatter"),
            )
        view, margin = self._level_view()
        warp = (
            margin != (0, 0) or params.sensor.jitter_deg_rms > 0 or params.attitude_jitter.enabled
        )
        #: The state of level flight along +x at the ownship's height.
        self.default = self._build_state(view, margin, self.height, warp)
        self._states: dict = {}
        self._geometries: dict = {}
        self._margins: dict = {}
        self._canvases: dict = {}
        d = self.default
        self.view, self.margin, self.needs_warp = d.view, d.margin, d.needs_warp
        self.sky_image, self.sea, self.terrain, self.clouds = (
            d.sky_image,
            d.sea,
            d.terrain,
            d.clouds,
        )
        self._sea_depth = d.sea_depth
        self.mesh: Mesh = cessna_mesh(params.intruder)
        self._colour_cache: dict = {}

    def _build_state(
        self, view: LevelView, margin: tuple[int, int], height: float, warp: bool
    ) -> ViewState:
        """The per-pixel geometry of the level ``view`` at camera ``height``."""
        world, er = self.params.world, self._earth_radius
        sky_image = self.sky.colour(view.rays)
        sea = terrain = clouds = sea_depth = None
        if self.environment == "ocean":
            sea = Sea(world.sea, self.sky, view, height, er, self.visibility, self._waves)
            g = sea.geometry
            sea_depth = np.full((view.height, view.width), np.inf, np.float32)
            sea_depth[g.row0 :] = g.distance
        else:
            terrain = Terrain(
                world.terrain,
                self.sky,
                view,
                height,
                er,
                self.visibility,
                self._terrain_textures,
            )
        if self.cloudy:
            clouds = Clouds(
                world.clouds, self.sky, view, height, er, self._cloud_textures, self._sprites
            )
        return ViewState(view, margin, height, warp, sky_image, sea, terrain, clouds, sea_depth)

    def state(self, pose: Pose) -> ViewState:
        """The view state of a pose: `default` in level flight along ``+x`` at
        the ownship's height (every frame of the paper grid), else the state of
        the pose's heading, height and bank.

        The per-pixel geometry of a manoeuvring frame (sea distances, footprints
        and mip levels, cloud-layer distances, the sky's gradient) depends on
        the camera height and the canvas size only; it is built for a view
        along ``+x`` and turned by the heading when shaded, so a turn at
        constant height builds it once. The last two of each are kept.
        """
        heading = float(pose.attitude[2])
        height = float(pose.position[2])
        if pose.bank_pitch == (0.0, 0.0) and heading == 0.0 and height == self.height:
            return self.default
        margin = self._margins.get(pose.envelope)
        if margin is None:
            margin = self._margin(*pose.envelope, quantum=8)
            _remember(self._margins, pose.envelope, margin, 16)
        turn = heading + math.radians(self.params.camera.yaw_deg)
        key = (turn, height, margin)
        found = self._states.get(key)
        if found is not None:
            return found
        base = self._geometry(height, margin)
        v0 = base.view
        view = LevelView(v0.width, v0.height, v0.fx, v0.fy, v0.cx, v0.cy, turn)
        terrain = None
        if self.environment != "ocean":
            world = self.params.world
            terrain = Terrain(
                world.terrain,
                self.sky,
                view,
                height,
                self._earth_radius,
                self.visibility,
                self._terrain_textures,
            )
        sky = self.sky.colour_turned(base.sky_image[0], base.sky_image[1], turn)
        found = ViewState(
            view, margin, height, True, sky, base.sea, terrain, base.clouds, base.sea_depth, turn
        )
        _remember(self._states, key, found)
        return found

    def _canvas(self, margin: tuple[int, int]) -> tuple[LevelView, np.ndarray, np.ndarray]:
        """A manoeuvring canvas along ``+x``: its view, float32 rays (H, W, 3)
        and sky gradient (H, W, 3), which depend on its size only."""
        found = self._canvases.get(margin)
        if found is None:
            cam = self.camera
            mx, my = margin
            view = LevelView(
                cam.width + 2 * mx, cam.height + 2 * my, cam.fx, cam.fy, cam.cx + mx, cam.cy + my
            )
            rays = view.rays.astype(np.float32)
            found = (view, rays, self.sky.base(rays))
            _remember(self._canvases, margin, found)
        return found

    def _geometry(self, height: float, margin: tuple[int, int]) -> ViewState:
        """The heading-free geometry of a manoeuvring view (a view along
        ``+x``; ``sky_image`` holds its float32 rays and sky gradient)."""
        key = (height, margin)
        found = self._geometries.get(key)
        if found is None:
            view, rays, base = self._canvas(margin)
            world, er = self.params.world, self._earth_radius
            sea = clouds = sea_depth = None
            if self.environment == "ocean":
                sea = Sea(
                    world.sea, self.sky, view, height, er, self.visibility, self._waves, fast=True
                )
                g = sea.geometry
                sea_depth = np.full((view.height, view.width), np.inf, np.float32)
                sea_depth[g.row0 :] = g.distance
            if self.cloudy:
                clouds = Clouds(
                    world.clouds, self.sky, view, height, er, self._cloud_textures, self._sprites
                )
            found = ViewState(
                view, margin, height, True, (rays, base), sea, None, clouds, sea_depth
            )
            _remember(self._geometries, key, found)
        return found

    # -- cameras ---------------------------------------------------------------
    def _level_view(self) -> tuple[LevelView, tuple[int, int]]:
        """The level canvas: the final image plus the margin that the largest
        mounting-plus-jitter rotation can bring into view."""
        cam, p = self.camera, self.params
        heading = math.radians(p.camera.yaw_deg)
        mx, my = self._margin(0.0, 0.0)
        if (mx, my) == (0, 0):
            return LevelView(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, heading), (0, 0)
        view = LevelView(
            cam.width + 2 * mx,
            cam.height + 2 * my,
            cam.fx,
            cam.fy,
            cam.cx + mx,
            cam.cy + my,
            heading,
        )
        return view, (mx, my)

    def _margin(self, roll: float, pitch: float, quantum: int = 1) -> tuple[int, int]:
        """Canvas margin (pixels) that a body ``roll`` and ``pitch`` up to
        these (either sign; a manoeuvre's bank and flight-path angle, radians) plus the mounting and
        the largest jitter can bring into view; (0, 0) when nothing rotates.
        ``quantum`` rounds it up (a turn's canvas then keeps its size)."""
        cam, p = self.camera, self.params
        heading = math.radians(p.camera.yaw_deg)
        j = 4 * math.radians(p.sensor.jitter_deg_rms) + p.attitude_jitter.bound_rad()
        if j == 0 and p.camera.roll_deg == 0 and p.camera.pitch_deg == 0 and roll == pitch == 0:
            return (0, 0)
        k = cam.K
        border = np.array(
            [
                [x, y, 1.0]
                for x in (0, cam.width / 2, cam.width)
                for y in (0, cam.height / 2, cam.height)
            ]
        )
        level = rot_z(heading) @ BODY_FROM_CAMERA
        bodies = [None]
        if roll != 0 or pitch != 0:
            bodies = [body_rotation(r, q, 0.0) for r in (-roll, roll) for q in (-pitch, pitch)]
        need_x = need_y = 0.0
        for (jr, jp, jy), body in itertools.product(
            itertools.product((-j, 0.0, j), repeat=3), bodies
        ):
            r_wc = mount_rotation(p, np.array([jr, jp, jy])) @ BODY_FROM_CAMERA
            if body is not None:
                r_wc = body @ r_wc
            r_rel = r_wc.T @ level  # level camera coords -> real camera coords
            rays = border @ np.linalg.inv(k).T @ r_rel  # real pixel -> level camera ray
            if np.any(rays[:, 2] <= 0.05):
                raise ValueError(
                    "camera mounting, manoeuvre bank and jitter rotate the view too far for "
                    "the level canvas"
                )
            x = cam.fx * rays[:, 0] / rays[:, 2]
            y = cam.fy * rays[:, 1] / rays[:, 2]
            need_x = max(need_x, float(np.abs(x).max()) - cam.width / 2)
            need_y = max(need_y, float(np.abs(y).max()) - cam.height / 2)
        mx, my = math.ceil(max(need_x, 0.0)) + 2, math.ceil(max(need_y, 0.0)) + 2
        if quantum > 1:
            mx, my = -(-mx // quantum) * quantum, -(-my // quantum) * quantum
        return mx, my

    def level_rotation(self, attitude: np.ndarray) -> np.ndarray:
        """World-from-camera rotation of the level view for an ownship attitude."""
        return (
            rot_z(float(attitude[2]) + math.radians(self.params.camera.yaw_deg)) @ BODY_FROM_CAMERA
        )

    # -- truth -----------------------------------------------------------------
    def intruder_state(
        self, position: np.ndarray, velocity: np.ndarray, t: float | None = None
    ) -> IntruderState:
        """The intruder at ``position`` flying along ``velocity`` at simulation
        time ``t`` (seconds; it poses the propeller, if there is one and ``t``
        is given)."""
        blades = None
        if t is not None and self.params.intruder.propeller_rpm > 0:
            blades = float(propeller_angle_deg(t, self.params.intruder))
        return IntruderState(np.asarray(position, float), attitude_from_velocity(velocity), blades)

    def _colours(self, state: IntruderState) -> np.ndarray:
        # Straight flight keeps the attitude, hence the face colours: cache them.
        key = state.r_wb.tobytes()
        if self._colour_cache.get("key") != key:
            self._colour_cache = {
                "key": key,
                "colours": face_colours(self.mesh, state.r_wb, self.params.intruder, self.sky),
            }
        return self._colour_cache["colours"]

    def project(self, state: IntruderState, r_wc: np.ndarray, camera: np.ndarray, k) -> Projection:
        mesh, colours = self.mesh, self._colours(state)
        if state.propeller_deg is not None:
            # The blades change every frame: their mesh and colours are not cached.
            blades = propeller_mesh(self.mesh, self.params.intruder, state.propeller_deg)
            mesh = join(mesh, blades)
            shaded = face_colours(blades, state.r_wb, self.params.intruder, self.sky)
            colours = np.concatenate([colours, shaded])
        return project_mesh(mesh, colours, state.position, state.r_wb, r_wc, camera, k)

    def level_raster(self, pose: Pose, state: IntruderState) -> tuple[Raster | None, Projection]:
        """The intruder rasterised in the level canvas."""
        r_level = self.level_rotation(pose.attitude)
        view = self.state(pose).view
        proj = self.project(state, r_level, pose.position, view.k)
        return rasterise(proj, (view.width, view.height)), proj

    def occlusion(self, pose: Pose, raster: Raster, range_m: float) -> np.ndarray:
        """Fraction of light from the intruder reaching each patch pixel: surface
        in front (0 or 1) times the transmittance of nearer clouds."""
        x0, y0, x1, y1 = raster.box
        vs = self.state(pose)
        if vs.terrain is not None:
            hits = vs.terrain.trace(pose.position, (y0, y1), (x0, x1))
            surface = hits.depth_image()
        else:
            surface = vs.sea_depth[y0:y1, x0:x1]
        through = (surface > range_m).astype(np.float32)
        if vs.clouds is not None:
            r_level = self.level_rotation(pose.attitude)
            through *= vs.clouds.transmittance_over(
                raster.box, range_m, r_level, pose.position, vs.view.k
            )
        return through

    def intruder_truth(self, pose: Pose, state: IntruderState) -> IntruderTruth | None:
        """The intruder's truth in the real camera, or None if it is not in view.

        The box is the bounding box of the projected (near-clipped) mesh's part
        inside the image. ``visible`` is the coverage-weighted fraction of
        the silhouette not hidden by terrain or cloud (measured in the level
        canvas, over the whole silhouette).
        """
        cam = self.camera
        proj = self.project(state, pose.r_wc, pose.position, self.k_final)
        box = proj.clipped_bounds(float(cam.width), float(cam.height))
        if box is None:
            return None
        x0, y0, x1, y1 = box
        range_m = float(np.linalg.norm(state.position - pose.position))
        if self.terrain is None and self.clouds is None:
            # Over a clear sea nothing can come between camera and intruder (both
            # fly above the sea, far short of the horizon).
            return IntruderTruth((x0, y0, x1, y1), range_m, 1.0)
        raster, _ = self.level_raster(pose, state)
        visible = 1.0
        if raster is not None:
            total = float(raster.coverage.sum())
            if total > 0:
                through = self.occlusion(pose, raster, range_m)
                visible = float(np.clip((raster.coverage * through).sum() / total, 0.0, 1.0))
        return IntruderTruth((x0, y0, x1, y1), range_m, visible)

    # -- rendering ---------------------------------------------------------------
    def surface(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """Sky and surface in the level canvas: radiance (H, W, 3) and distance (H, W)."""
        vs = self.state(pose)
        v = vs.view
        canvas = vs.sky_image.copy()
        flat = canvas.reshape(-1, 3)
        if vs.sea is not None:
            canvas[vs.sea.geometry.row0 :] = vs.sea.shade(pose.position[:2], pose.t, vs.turn)
            depth = vs.sea_depth.copy()
        else:
            hits = vs.terrain.trace(pose.position, (0, v.height), (0, v.width))
            order, colour = vs.terrain.shade(hits)
            put_pixels(flat, np.take(hits.flat, order), colour)
            depth = hits.depth_image()
        return canvas, depth

    def render(self, pose: Pose, state: IntruderState | None) -> np.ndarray:
        """Radiance of the real camera's image: (H, W, 3) float32."""
        return self.render_layers(pose, state, with_depth=False)[0]

    def render_layers(
        self, pose: Pose, state: IntruderState | None, with_depth: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Radiance (H, W, 3) float32 and, with ``with_depth``, the inverse
        distance of every pixel's surface or cloud (H, W) float32, 1/m, 0 for
        the sky (the intruder is not in it), both in the real camera."""
        canvas, depth = self.surface(pose)
        vs = self.state(pose)
        clouds = vs.clouds
        r_level = self.level_rotation(pose.attitude)
        sprites = []
        if clouds is not None:
            clouds.composite_layer(canvas, depth, pose.position, vs.turn)
            sprites = clouds.visible_sprites(r_level, pose.position)
        intruder_range = math.inf
        if state is not None:
            intruder_range = float(np.linalg.norm(state.position - pose.position))
        drawn = state is None
        if sprites:
            hs = clouds.homographies([i for _, i in sprites], r_level, pose.position, vs.view.k)
        for (dist, index), h in zip(sprites, hs if sprites else ()):  # far first
            if not drawn and dist < intruder_range:
                self.composite_intruder(canvas, depth, pose, state)
                drawn = True
            clouds.composite_sprite(index, dist, canvas, depth, r_level, pose.position, h)
        if not drawn:
            self.composite_intruder(canvas, depth, pose, state)
        image = self.warp(canvas, pose)
        if not with_depth:
            return image, None
        with np.errstate(divide="ignore"):
            inv_depth = (1.0 / np.asarray(depth, np.float32)).astype(np.float32)
        return image, self.warp(inv_depth, pose, cv2.INTER_NEAREST)

    def warp(self, canvas: np.ndarray, pose: Pose, flags: int = cv2.INTER_LINEAR) -> np.ndarray:
        """The level canvas seen by the real camera: the homography
        ``K R K_level^-1`` of the camera's rotation relative to the level view
        (exact for a rotation at every depth); the canvas itself when there is
        no rotation."""
        vs = self.state(pose)
        if not vs.needs_warp:
            return canvas
        r_rel = pose.r_wc.T @ self.level_rotation(pose.attitude)
        h = self.k_final @ r_rel @ np.linalg.inv(vs.view.k)
        return cv2.warpPerspective(
            canvas,
            homography_to_opencv(h),
            self.camera.size,
            flags=flags,
            borderMode=cv2.BORDER_REPLICATE,
        )

    def composite_intruder(
        self, canvas: np.ndarray, depth: np.ndarray, pose: Pose, state: IntruderState
    ) -> None:
        """Draw the intruder over the level ``canvas`` with its supersampled
        coverage as alpha, hazed for its range, hidden where ``depth`` (the
        surface) is nearer."""
        range_m = float(np.linalg.norm(state.position - pose.position))
        raster, _ = self.level_raster(pose, state)
        if raster is None:
            return
        x0, y0, x1, y1 = raster.box
        mask = (depth[y0:y1, x0:x1] > range_m).astype(np.float32)[..., None]
        t = float(transmittance(range_m, self.visibility))
        cover = raster.coverage[..., None]
        alpha = cover * mask
        colour = (raster.colour * t + self.sky.horizon.astype(np.float32) * (1 - t) * cover) * mask
        region = canvas[y0:y1, x0:x1]
        region *= 1.0 - alpha
        region += colour


def put_pixels(flat: np.ndarray, index: np.ndarray, colour: np.ndarray) -> None:
    """``flat[index] = colour`` for (N, C) pixel rows, in place: each row moved
    as one C-float item (numpy's row-wise fancy assignment is about three
    times slower; same bytes)."""
    item = np.dtype((np.void, flat.itemsize * flat.shape[1]))
    if flat.flags.c_contiguous and colour.dtype == flat.dtype:
        rows = np.ascontiguousarray(colour)
        flat.view(item).reshape(-1)[index] = rows.view(item).reshape(-1)
    else:
        flat[index] = colour


def _remember(cache: dict, key, value, size: int = 2) -> None:
    """Keep ``value`` under ``key`` in a small cache of the last ``size`` entries
    (entries are immutable once built; a race between threads can only build
    one twice)."""
    while len(cache) >= size:
        try:
            cache.pop(next(iter(cache)), None)
        except (RuntimeError, StopIteration):
            break
    cache[key] = value


# -- caches: textures are the slow part, shared by the sequences of a process ----
@lru_cache(maxsize=2)
def _wave_texture(params, seed: int):
    return wave_texture(params, derive_rng(seed, "ocean", "waves"))


@lru_cache(maxsize=2)
def _terrain_textures(params, sky_params, seed: int):
    return terrain_textures(params, Sky(sky_params), derive_rng(seed, "mountains", "terrain"))


@lru_cache(maxsize=4)
def _cloud_textures(params, environment: str, seed: int):
    return cloud_textures(params, derive_rng(seed, environment, "clouds", "textures"))


@lru_cache(maxsize=2)
def scene_for(params: SimParams, environment: str, clouds: str, seed: int) -> Scene:
    """The (cached) scene of an environment; ``params`` must be hashable."""
    return Scene(params, environment, clouds, seed)
