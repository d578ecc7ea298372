"""`SimSequence`: one rendered airprox encounter with its exact truth.

A sequence object is cheap and picklable: it stores its parameters, names and
seed, and builds the scene (textures, per-pixel geometry) on first use in the
process that renders it. Frames are rendered one at a time in `frames`; the
truth tables come from geometry alone and render nothing.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from datasets.model import Frame, Ownship, Sequence, validate_sequence_id
from datasets.sim.blur import (
    camera_rays,
    displacement,
    displacement_rows,
    intruder_displacement,
    intruder_patch,
    row_offsets,
    sample_offsets,
)
from datasets.sim.camera import CameraProfile, camera_profile
from datasets.sim.encounter import (
    Encounter,
    Track,
    camera_yaw_deg,
    earliest_visible_s,
    frame_count,
    horizon_side,
    make_daa_encounter,
    make_encounter,
)
from datasets.sim.exposure import ae_gain, ae_weights, develop, meter
from datasets.sim.geometry import body_rotation, focus_of_expansion
from datasets.sim.imu import gyro_rates
from datasets.sim.jitter import AttitudeJitter, make_jitter
from datasets.sim.params import (
    ALTITUDES,
    CLOUDS,
    DAA_SCENARIOS,
    ENVIRONMENTS,
    FT,
    KT,
    NONE_SCENARIO,
    OVERTAKING_SCENARIO,
    SCENARIOS,
    SimParams,
)
from datasets.sim.scene import (
    IntruderState,
    Pose,
    Scene,
    camera_pose,
    derive_rng,
    derive_seed,
    scene_for,
    sim_camera,
)
from datasets.sim.sensor import expose, jitter_series
from datasets.truth import truth_frame
from plumbing.pixels import project_to_opencv

#: Poses per frame between which a rolling shutter's row poses are interpolated.
RS_KNOTS = 17

#: Columns of `SimSequence.frame_truth`.
FRAME_TRUTH_COLUMNS = (
    "sequence",
    "frame",
    "t",
    "foe_x",
    "foe_y",
    "x",
    "y",
    "z",
    "vx",
    "vy",
    "vz",
    "roll",
    "pitch",
    "yaw",
    "jitter_roll",
    "jitter_pitch",
    "jitter_yaw",
    "intruder_range_m",
)


def sequence_id(environment: str, clouds: str, scenario: str, altitude: str) -> str:
    """The sequence id of an encounter (``ocean-clouds-head-on-same``,
    ``mountains-clear-none``)."""
    sky = "clouds" if clouds == "yes" else "clear"
    if scenario == NONE_SCENARIO:
        return f"{environment}-{sky}-none"
    return f"{environment}-{sky}-{scenario}-{altitude}"


@dataclass(frozen=True)
class Window:
    """Which part of the encounter a sequence shows: frame ``k`` is at simulation
    time ``start_s + k / fps``."""

    start_s: float
    n_frames: int


def sequence_window(enc: Encounter, params: SimParams, scene_camera_fov: float) -> Window:
    """The paper window (the whole encounter) or the quick one (see `QuickParams`)."""
    fps = params.camera.fps
    full = frame_count(enc.duration_s, fps)
    if params.profile == "paper":
        return Window(0.0, full)
    q = params.quick
    n = min(q.frames, full)
    if params.encounters == "daa":
        # The quick DAA window is the encounter's last frames (a trial of the
        # plumbing: far too short for 12.5 s of warning, and says so).
        return Window(float(max(enc.duration_s - (n - 1) / fps, 0.0)), n)
    if enc.scenario in ("head-on", "close-in"):
        before = q.head_on_end_s if enc.scenario == "head-on" else q.close_in_end_s
        end = min(enc.t_cpa - before, enc.duration_s)
        start = end - (n - 1) / fps
    elif enc.scenario == "crossing":
        start = _fov_entry(enc, scene_camera_fov, params) + q.crossing_start_s
    elif enc.scenario == OVERTAKING_SCENARIO:
        start = enc.t_cpa + q.overtaking_start_s
    else:
        start = 0.0
    start = float(np.clip(start, 0.0, max(enc.duration_s - (n - 1) / fps, 0.0)))
    return Window(start, n)


def _fov_entry(enc: Encounter, hfov_deg: float, params: SimParams) -> float:
    """First time (0.01 s resolution) the intruder's bearing is inside the
    horizontal field of view, or 0."""
    t = np.arange(0.0, enc.duration_s, 0.01)
    az, _ = enc.bearing(t)
    rel = az - math.radians(params.camera.yaw_deg)
    inside = np.abs(rel) < math.radians(hfov_deg) / 2
    return float(t[np.argmax(inside)]) if inside.any() else 0.0


def scene_params(params: SimParams) -> SimParams:
    """The parameters a scene depends on: those of the sequence without the
    ownship's manoeuvre (a manoeuvring frame builds its own view state, so the
    flights of an environment share one scene)."""
    own = params.ownship
    if not own.manoeuvring:
        return params
    level = replace(own, turn_rate_dps=0.0, weave_period_s=0.0, climb_mps=0.0, climb_period_s=0.0)
    return replace(params, ownship=level)


def manoeuvre_name(own) -> str:
    """A short name of an `OwnshipParams` manoeuvre (``level``, ``turn-left``,
    ``weave-right``, ``climb``, ``descent``, joined by ``+``)."""
    parts = []
    if own.turn_rate_dps:
        side = "left" if own.turn_rate_dps > 0 else "right"
        parts.append(f"{'weave' if own.weave_period_s else 'turn'}-{side}")
    if own.climb_mps:
        parts.append("climb" if own.climb_mps > 0 else "descent")
    return "+".join(parts) or "level"


def check_flight(
    ident: str, track: Track, params: SimParams, environment: str, clouds: str, window: Window
) -> None:
    """Refuse a manoeuvre that leaves the world the renderer models exactly:
    below 30 m above the surface datum, into the cloud layer (which must stay
    above the flight level), out of the mountain valley, or, with clouds, wider
    than the scattered clouds' clearance from the track.

    Raises
    ------
    ValueError
        Naming the sequence, the ``ownship`` fields and the limit.
    """
    t = window.start_s + np.linspace(0.0, (window.n_frames - 1) / params.camera.fps, 400)
    pos = track.position(t)
    z_lo, z_hi = float(pos[:, 2].min()), float(pos[:, 2].max())
    lateral = float(np.abs(pos[:, 1] - track.start[1]).max())
    world = params.world
    c = world.clouds
    ceiling = (
        c.layer_height_m
        - max(
            params.intruder.altitude_offset_ft * FT, c.scattered_band_m[1] + c.scattered_radius_m[1]
        )
        - 10.0
    )
    limits = [(z_lo < 30.0, f"descends to {z_lo:.0f} m, below 30 m above the surface")]
    limits.append(
        (z_hi > ceiling, f"climbs to {z_hi:.0f} m, above {ceiling:.0f} m (the cloud layer)")
    )
    if environment == "mountains":
        room = world.terrain.valley_half_width_m - 250.0
        limits.append(
            (lateral > room, f"strays {lateral:.0f} m from the valley's track (> {room:.0f} m)")
        )
    if clouds == "yes":
        room = c.track_clearance_m
        limits.append(
            (
                lateral > room,
                f"strays {lateral:.0f} m from the track, into the scattered clouds "
                f"(> {room:.0f} m)",
            )
        )
    for bad, why in limits:
        if bad:
            raise ValueError(
                f"sim sequence {ident!r}: the ownship manoeuvre (ownship.turn_rate_dps, "
                f"weave_period_s, climb_mps, climb_period_s) {why}; choose a gentler or "
                "shorter manoeuvre (S-turns: weave_period_s, a climb and return: climb_period_s)"
            )


class SimSequence(Sequence):
    """One encounter of the simulator.

    Parameters
    ----------
    params : SimParams
        All parameters (the grid fields are ignored: the encounter is named by
        the other arguments).
    environment, clouds, scenario, altitude : str
        Which encounter (``altitude`` is ignored for ``scenario = "none"``).
    seed : int
        The config seed.
    flight : int
        The intruder-free flight's number (``none`` of the ``daa`` grid): it
        starts ``(flight x none_spacing_m) mod 20 km`` along the track, and its
        id ends in ``-<flight>``.

    Raises
    ------
    ValueError
        For an unknown environment, clouds, scenario or altitude.
    """

    def __init__(
        self,
        params: SimParams,
        environment: str,
        clouds: str,
        scenario: str,
        altitude: str,
        seed: int = 0,
        *,
        flight: int = 0,
    ) -> None:
        daa = params.encounters == "daa"
        kinds = (*SCENARIOS, *DAA_SCENARIOS) if daa else SCENARIOS
        for name, value, valid in (
            ("environment", environment, ENVIRONMENTS),
            ("clouds", clouds, CLOUDS),
            ("scenario", scenario, (*kinds, NONE_SCENARIO)),
        ):
            if value not in valid:
                raise ValueError(f"sim sequence: {name} {value!r} is not one of {', '.join(valid)}")
        if scenario == NONE_SCENARIO:
            altitude = ""
        elif altitude not in ALTITUDES:
            raise ValueError(
                f"sim sequence: altitude {altitude!r} is not one of {', '.join(ALTITUDES)}"
            )
        ident = sequence_id(environment, clouds, scenario, altitude)
        if daa and scenario == NONE_SCENARIO:
            enc = make_encounter(scenario, "same", params)
            start = (flight * params.none_spacing_m) % 20000.0
            own = enc.ownship
            enc = replace(enc, ownship=replace(own, start=(start, *own.start[1:])))
            ident += f"-{flight:02d}"
        elif daa:
            enc = make_daa_encounter(scenario, altitude, params)
            yaw = camera_yaw_deg(enc, params)
            params = replace(params, camera=replace(params.camera, yaw_deg=round(yaw, 6) + 0.0))
            if params.ownship_speeds_kt:
                ident += f"-{params.ownship.speed_kt:g}kt"
            if params.ownship.manoeuvring:
                ident += "-" + manoeuvre_name(params.ownship).replace("+", "_")
        else:
            enc = make_encounter(scenario, altitude or "same", params)
        self.params = params
        self.environment, self.clouds = environment, clouds
        self.scenario, self.altitude = scenario, altitude
        self.seed = int(seed)
        self.id = validate_sequence_id(ident)
        self.camera = sim_camera(params)
        self.encounter = enc
        self.window = sequence_window(self.encounter, params, params.camera.hfov_deg)
        self.n_frames = self.window.n_frames
        if params.ownship.manoeuvring:
            check_flight(self.id, enc.ownship, params, environment, clouds, self.window)
        enc = self.encounter
        t_cpa = enc.t_cpa - self.window.start_s
        self.meta = {
            "environment": environment,
            "clouds": clouds,
            "scenario": scenario,
            "altitude": altitude,
            "collision": "yes" if enc.collision else "no",
            "cpa_m": "" if math.isnan(enc.cpa_m) else f"{enc.cpa_m:.2f}",
            "t_cpa_s": "" if math.isnan(t_cpa) else f"{t_cpa:.3f}",
            "profile": params.profile,
            "ownship_height_ft": f"{params.ownship.height_ft:g}",
            "ownship_speed_kt": f"{params.ownship.speed_kt:g}",
            "intruder_speed_kt": ""
            if enc.intruder is None
            else f"{np.linalg.norm(enc.intruder.velocity) / KT:.1f}",
            "altitude_offset_ft": ""
            if enc.intruder is None
            else f"{(enc.intruder.start[2] - enc.ownship.start[2]) / FT:+.1f}",
            "seed": str(self.seed),
        }
        if daa:
            self.meta.update(self._daa_meta(flight))

    def _daa_meta(self, flight: int) -> dict[str, str]:
        """The DAA grid's extra facts: camera aim, the earliest geometrically
        possible detection and the largest possible warning time (window time),
        the horizon side (see `datasets.sim.encounter`)."""
        enc, p = self.encounter, self.params
        end = self.window.start_s + (self.n_frames - 1) / self.camera.fps
        meta = {"grid": "daa", "camera_yaw_deg": f"{p.camera.yaw_deg:.2f}"}
        if enc.intruder is None:
            meta.update(
                flight=str(flight),
                manoeuvre=manoeuvre_name(p.ownship),
                visible_from_s="",
                max_warning_s="",
            )
            meta.update(horizon="")
            return meta
        seen = earliest_visible_s(enc, p, p.camera.yaw_deg, self.window.start_s, end)
        meta.update(
            flight="",
            manoeuvre=manoeuvre_name(p.ownship) if p.ownship.manoeuvring else "",
            visible_from_s="" if math.isnan(seen) else f"{seen - self.window.start_s:.3f}",
            max_warning_s="" if math.isnan(seen) else f"{enc.t_cpa - seen:.3f}",
            horizon=horizon_side(enc, p),
        )
        return meta

    # -- pickling: the scene stays behind ------------------------------------------
    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state.pop("_scene", None)
        state.pop("_jitter", None)
        state.pop("_rays", None)
        return state

    @property
    def scene(self) -> Scene:
        """The environment's scene (built, or taken from the process cache, on use)."""
        scene = self.__dict__.get("_scene")
        if scene is None:
            scene = scene_for(scene_params(self.params), self.environment, self.clouds, self.seed)
            self.__dict__["_scene"] = scene
        return scene

    @property
    def jitter(self) -> np.ndarray:
        """Camera jitter per frame, radians (n_frames, 3)."""
        jitter = self.__dict__.get("_jitter")
        if jitter is None:
            rng = derive_rng(self.seed, "jitter", self.id)
            jitter = jitter_series(self.params.sensor, self.n_frames, rng)
            self.__dict__["_jitter"] = jitter
        return jitter

    @property
    def attitude_jitter(self) -> AttitudeJitter | None:
        """The ownship's attitude disturbance over the sequence (None when off)."""
        if not self.params.attitude_jitter.enabled:
            return None
        found = self.__dict__.get("_attitude_jitter")
        if found is None:
            rng = derive_rng(self.seed, "attitude-jitter", self.id)
            fps = self.camera.fps
            found = make_jitter(
                self.params.attitude_jitter,
                self.window.start_s,
                (self.n_frames - 1) / fps,
                fps,
                rng,
            )
            self.__dict__["_attitude_jitter"] = found
        return found

    @property
    def gyro(self) -> np.ndarray:
        """Rate-gyro reading of every frame, body axes, rad/s: (n_frames, 3)."""
        found = self.__dict__.get("_gyro")
        if found is None:
            fps = self.camera.fps
            times = self.window.start_s + np.arange(-1, self.n_frames) / fps
            r_wb = np.stack([self.body_rotation_at(t) for t in times])
            rng = derive_rng(self.seed, "gyro", self.id)
            found = gyro_rates(self.params.gyro, r_wb, 1.0 / fps, rng)
            self.__dict__["_gyro"] = found
        return found

    # -- time and poses ----------------------------------------------------------
    def sim_time(self, k: int) -> float:
        """Simulation time of frame ``k`` (s since the encounter's start)."""
        return self.window.start_s + k / self.camera.fps

    def pose(self, k: int) -> Pose:
        """Camera pose at frame ``k`` (geometry only: builds no scene)."""
        return self.pose_at(self.sim_time(k), k)

    def pose_at(self, t: float, k: int) -> Pose:
        """Camera pose at simulation time ``t`` (s), with frame ``k``'s camera
        jitter (the `SensorParams` jitter is constant over a frame; the
        attitude jitter is continuous in time)."""
        own = self.encounter.ownship
        jitter = self.jitter[k] if self.params.sensor.jitter_deg_rms > 0 else None
        aj = self.attitude_jitter
        body = None if aj is None else aj.at(t)
        if own.straight:
            return camera_pose(self.params, t, own.position(t), own.velocity, jitter, body)
        return camera_pose(
            self.params,
            t,
            own.position(t),
            own.velocity_at(t),
            jitter,
            body,
            flight=own.attitude_at(t),
            envelope=self.envelope,
        )

    @property
    def envelope(self) -> tuple[float, float]:
        """Largest ``|roll|`` and ``|pitch|`` of a manoeuvring flight over the
        sequence (1000 samples plus its ends), rounded up to 0.5 deg."""
        found = self.__dict__.get("_envelope")
        if found is None:
            fps = self.camera.fps
            t = self.window.start_s + np.linspace(-1.0, self.n_frames, 1002) / fps
            att = np.abs(self.encounter.ownship.attitude_at(t))
            step = math.radians(0.5)
            found = tuple(float(math.ceil(a / step) * step) for a in att[:, :2].max(axis=0))
            self.__dict__["_envelope"] = found
        return found

    def attitude_at(self, t: float) -> np.ndarray:
        """The ownship's body attitude (roll, pitch, yaw radians) at time ``t``:
        its flight attitude (`Track.attitude_at`) plus the attitude jitter."""
        own = self.encounter.ownship
        if own.straight:
            vx, vy, _ = own.velocity
            attitude = np.array([0.0, 0.0, math.atan2(vy, vx)])
        else:
            attitude = own.attitude_at(t)
        aj = self.attitude_jitter
        return attitude if aj is None else attitude + aj.at(t)

    def body_rotation_at(self, t: float) -> np.ndarray:
        """World-from-body rotation of the ownship at time ``t``."""
        return body_rotation(*self.attitude_at(t))

    def ownship(self, k: int) -> Ownship:
        """Navigation data of frame ``k``: position, velocity, body attitude
        (with the attitude jitter, without the `SensorParams` camera jitter) and
        the gyro's reading."""
        p = self.pose(k)
        return Ownship(
            k / self.camera.fps,
            tuple(p.position),
            tuple(p.velocity),
            tuple(self.attitude_at(p.t)),
            tuple(self.gyro[k]),
        )

    # -- frames --------------------------------------------------------------------
    def render(self, k: int) -> Frame:
        """Render frame ``k`` alone (same bytes as in `frames`)."""
        if not 0 <= k < self.n_frames:
            raise ValueError(f"sequence {self.id!r}: frame {k} is not in [0, {self.n_frames})")
        scene = self.scene
        pose = self.pose(k)
        state = self._intruder_state(pose)
        rng = np.random.default_rng(derive_seed(self.seed, "sensor", self.id, str(k)))
        if not self.params.camera_profile:
            radiance = scene.render(pose, state)
            image = expose(radiance, self.params.sensor, rng)
        else:
            profile = camera_profile(self.params.camera_profile)
            radiance, inv_depth = scene.render_layers(
                pose, state, profile.exposure_s > 0 or profile.readout_s > 0
            )
            flows = self.exposure_flows(k, pose, inv_depth, profile)
            gain = 1.0
            if profile.ae_lag_s > 0:
                self.__dict__.setdefault("_meters", {})[k] = meter(radiance)
                gain = self.exposure_gain(k, profile)
            hfov = self.params.camera.hfov_deg
            image = develop(radiance, profile, rng, hfov, flows, gain)
        return Frame(index=k, t=k / self.camera.fps, image=image, ownship=self.ownship(k))

    def radiance(self, k: int) -> np.ndarray:
        """Scene radiance of frame ``k`` in the real camera, (H, W, 3) float32."""
        pose = self.pose(k)
        return self.scene.render(pose, self._intruder_state(pose))

    def _intruder_state(self, pose: Pose) -> IntruderState | None:
        """The scene's intruder state at the time of ``pose`` (None without one)."""
        intruder = self.encounter.intruder
        if intruder is None:
            return None
        return self.scene.intruder_state(intruder.position(pose.t), intruder.velocity, pose.t)

    def exposure_gain(self, k: int, profile: CameraProfile) -> float:
        """Auto-exposure gain of frame ``k`` (`datasets.sim.exposure.ae_gain`):
        from the meters of frame ``k`` and the frames of its lag's history
        (before the first frame: the first frame's), rendering those not yet
        metered (none when the frames are rendered in order)."""
        weights = ae_weights(profile.ae_lag_s, self.camera.fps)
        meters = self.__dict__.setdefault("_meters", {})
        history = []
        for j in range(k, k - len(weights), -1):
            j = max(j, 0)
            if j not in meters:
                meters[j] = meter(self.radiance(j))
            history.append(meters[j])
        return ae_gain(np.array(history), weights, profile.ae_target)

    def exposure_flows(
        self, k: int, pose: Pose, inv_depth: np.ndarray | None, profile: CameraProfile
    ) -> list[np.ndarray]:
        """Displacement of every pixel at each sub-exposure instant of frame ``k``
        (`datasets.sim.blur`): (2, H, W) float32 each; empty when the image moves
        less than a quarter pixel during the exposure and there is no rolling
        shutter.

        The number of instants is the motion's largest extent in pixels plus one
        (so consecutive samples are at most about a pixel apart), at most
        ``profile.blur_samples``; the extent is measured on a coarse grid at the
        exposure's ends and middle.

        With a rolling shutter (``profile.readout_s > 0``) every row's
        instants are shifted by its readout time (`datasets.sim.blur.row_offsets`):
        its displacement is to the poses of its own exposure, interpolated per
        row between `RS_KNOTS` poses spread over the readout (the relative
        rotation over 25 ms is a small angle; the knots follow a vibration of
        up to ~300 Hz). Without an exposure time that is the rolling-shutter warp alone.
        The intruder's pixels take its own displacement at its box's centre row.
        """
        readout = profile.readout_s
        if inv_depth is None or (profile.exposure_s <= 0 and readout <= 0):
            return []
        rays = self.__dict__.get("_rays")
        if rays is None:
            rays = camera_rays(self.camera.K, self.camera.width, self.camera.height)
            self.__dict__["_rays"] = rays
        k_mat = self.camera.K
        height = self.camera.height
        enc = self.encounter
        state_box = None
        tau_intruder = 0.0
        if enc.intruder is not None:
            # The box of the projected mesh only (occlusion does not matter here).
            state = self.scene.intruder_state(
                enc.intruder.position(pose.t), enc.intruder.velocity, pose.t
            )
            proj = self.scene.project(state, pose.r_wc, pose.position, k_mat)
            state_box = proj.clipped_bounds(float(self.camera.width), float(self.camera.height))
            if state_box is not None and readout > 0:
                centre = _centre_row(state_box)
                tau_intruder = float(row_offsets(readout, np.array([centre]), height)[0])

        def intruder_d(s: float) -> np.ndarray | None:
            if state_box is None:
                return None
            b = self.pose_at(pose.t + s + tau_intruder, k)
            pts = (enc.intruder.position(pose.t), enc.intruder.position(b.t))
            return intruder_displacement(
                pts, k_mat, ((pose.r_wc, pose.position), (b.r_wc, b.position))
            )

        def relative(times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """``R_b^T R_a`` and ``R_b^T (p_a - p_b)`` of the poses at ``times``."""
            m, c = [], []
            for t in times:
                b = self.pose_at(float(t), k)
                m.append(b.r_wc.T @ pose.r_wc)
                c.append(b.r_wc.T @ (pose.position - b.position))
            return np.stack(m), np.stack(c)

        def flow_at(s: float, stride: int = 1) -> np.ndarray:
            r, inv = rays[:, ::stride, ::stride], inv_depth[::stride, ::stride]
            if readout <= 0:
                b = self.pose_at(pose.t + s, k)
                d = displacement(r, inv, k_mat, pose.r_wc, pose.position, b.r_wc, b.position)
            else:
                tau = row_offsets(readout, np.arange(0, height, stride), height)
                knots = np.linspace(-readout / 2, readout / 2, RS_KNOTS)
                m, c = relative(pose.t + s + knots)
                m_rows = np.stack(
                    [np.interp(tau, knots, m[:, i, j]) for i in range(3) for j in range(3)], axis=1
                ).reshape(-1, 3, 3)
                c_rows = np.stack([np.interp(tau, knots, c[:, i]) for i in range(3)], axis=1)
                d = displacement_rows(r, inv, k_mat, m_rows, c_rows)
            if stride == 1:  # the coarse extent takes the intruder's track apart
                di = intruder_d(s)
                if di is not None:
                    intruder_patch(d, state_box, di)
            return d

        if profile.exposure_s <= 0:
            return [flow_at(0.0)]
        # The motion's extent over the exposure, from its ends and middle on a
        # coarse grid (a vibration can turn back within the exposure).
        probes = np.linspace(-profile.exposure_s / 2, profile.exposure_s / 2, 3)
        coarse = np.stack([flow_at(float(s), 8) for s in probes])
        extent = float((coarse.max(axis=0) - coarse.min(axis=0)).max())
        tracks = [intruder_d(float(s)) for s in probes]
        if all(d is not None for d in tracks):
            tracks = np.stack(tracks)
            extent = max(extent, float((tracks.max(axis=0) - tracks.min(axis=0)).max()))
        if extent < 0.25:
            return [flow_at(0.0)] if readout > 0 else []
        n = int(min(profile.blur_samples, max(2, math.ceil(extent) + 1)))
        return [flow_at(float(s)) for s in sample_offsets(profile.exposure_s, n)]

    def frames(self) -> Iterator[Frame]:
        for k in range(self.n_frames):
            yield self.render(k)

    # -- truth -------------------------------------------------------------------
    def truth_rows(self, k: int) -> list[dict]:
        """Truth rows of frame ``k`` (zero or one: one target)."""
        enc = self.encounter
        if enc.intruder is None:
            return []
        pose = self.pose(k)
        scene = self.scene
        state = scene.intruder_state(enc.intruder.position(pose.t), enc.intruder.velocity, pose.t)
        found = scene.intruder_truth(pose, state)
        readout = (
            camera_profile(self.params.camera_profile).readout_s
            if self.params.camera_profile
            else 0.0
        )
        for _ in range(2 if readout > 0 and found is not None else 0):
            # A rolling shutter shows the intruder at the readout time of its
            # rows: the box of the pose and intruder at its centre row's instant
            # (twice: the row moves with the box; a box spans a few rows, whose
            # times differ by readout / height each).
            centre = _centre_row(found.box)
            tau = float(row_offsets(readout, np.array([centre]), self.camera.height)[0])
            at = self.pose_at(pose.t + tau, k)
            state = scene.intruder_state(enc.intruder.position(at.t), enc.intruder.velocity, at.t)
            found = scene.intruder_truth(at, state)
            if found is None:
                break
        if found is None or found.visible <= 0:
            return []
        x0, y0, x1, y1 = found.box
        return [
            {
                "sequence": self.id,
                "frame": k,
                "t": k / self.camera.fps,
                "target": 0,
                "x0": x0,
                "y0": y0,
                "x1": x1,
                "y1": y1,
                "range_m": found.range_m,
                "visible": found.visible,
                "ttc_s": enc.t_cpa - pose.t,
                "collision": enc.collision,
            }
        ]

    def truth(self) -> pd.DataFrame:
        rows = [row for k in range(self.n_frames) for row in self.truth_rows(k)]
        return truth_frame(rows, f"sim sequence {self.id!r}")

    def frame_truth(self) -> pd.DataFrame:
        """Per-frame truth: the exact focus of expansion (pixels, corner origin) and
        the ownship state (world frame, SI units) and camera jitter of every frame.

        The focus of expansion is the projection of the ownship velocity in the
        real camera (`datasets.sim.geometry.focus_of_expansion`).
        """
        rows = []
        k_mat = self.camera.K
        enc = self.encounter
        for k in range(self.n_frames):
            p = self.pose(k)
            foe = focus_of_expansion(p.velocity, p.r_wc, k_mat)
            rng_m = (
                float(np.linalg.norm(enc.intruder.position(p.t) - p.position))
                if enc.intruder is not None
                else math.nan
            )
            rows.append(
                (
                    self.id,
                    k,
                    k / self.camera.fps,
                    float(foe[0]),
                    float(foe[1]),
                    *map(float, p.position),
                    *map(float, p.velocity),
                    *map(float, self.attitude_at(p.t)),
                    *map(float, self.jitter[k]),
                    rng_m,
                )
            )
        df = pd.DataFrame(rows, columns=list(FRAME_TRUTH_COLUMNS))
        return df.astype({"sequence": "object", "frame": "int64"})


def _centre_row(box: tuple[float, float, float, float]) -> float:
    """The row of the centre of ``box`` (project pixel coordinates, pixel centres at
    half-integers) as an image row index (pixel centres at integers, as the
    rolling shutter's row times count them; `plumbing.pixels`)."""
    return float(project_to_opencv(np.array([0.0, 0.5 * (box[1] + box[3])]))[1])
