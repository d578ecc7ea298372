"""The airprox encounters: straight-line tracks of both aircraft, closest approach.

Paper, section 4.1: "two aircraft approaching head-on, one aircraft crossing the
path of the other at 90 degrees, and one aircraft approaching another from
behind", each with the intruder higher, at the same altitude or lower by about
65 ft. The ownship starts at the world origin (over the valley floor or the sea)
at its height above the surface and flies straight and level along ``+x``; the
intruder flies a straight line at constant speed. "From behind" has two
readings: ``close-in`` (the ownship overtakes the slower intruder) and
``close-in-overtaking`` (the faster intruder overtakes the ownship). Both are exact functions of
time, so the truth is exact and needs no rendering.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from datasets.sim.params import FT, KT, NONE_SCENARIO, OVERTAKING_SCENARIO, SimParams

#: Standard gravity, m/s^2 (the bank of a coordinated turn).
G = 9.80665


@dataclass(frozen=True)
class Track:
    """A flight path: straight and level by default, ``position(t) = start +
    velocity t``; optionally with a horizontal manoeuvre and a vertical one.

    Horizontal (``turn_rate`` rad/s, positive to the left, i.e. counter-clockwise
    seen from above):

    * ``weave_period_s = 0``: a constant-rate turn, a circle of radius
      ``V / turn_rate`` flown at the horizontal speed ``V = |velocity_xy|``;
    * ``weave_period_s = T > 0``: S-turns about the initial track, the lateral
      offset ``A sin(2 pi t / T)`` (to the left for ``turn_rate > 0``) with
      ``A = |turn_rate| V / w^2``, ``w = 2 pi / T``, at the along-track speed
      ``V``; the heading rate ``V y'' / (V^2 + y'^2)`` peaks at ``|turn_rate|``
      where the offset does (turning back towards the track). The flight
      starts crossing the track, heading ``atan(A w / V)`` off it.

    Vertical (``climb_mps``, positive up; the z component of ``velocity`` is
    then ignored): ``climb_period_s = 0`` a constant climb (or descent) rate;
    ``climb_period_s = T > 0`` a smooth climb and return, ``vz = climb_mps sin(2 pi t
    / T)``, height ``climb_mps T (1 - cos(2 pi t / T)) / 2 pi``.

    All are closed forms, so every frame's (and every row's) pose is exact.

    Attributes
    ----------
    start : (3,) tuple of float
        World position at ``t = 0``, metres.
    velocity : (3,) tuple of float
        World velocity at ``t = 0``, m/s (the constant velocity of a straight track).
    turn_rate : float
        Heading rate of a constant turn, or peak heading rate of the S-turns, rad/s.
    weave_period_s : float
        Period of the S-turns, s (0: a constant turn).
    climb_mps : float
        Vertical speed (constant) or its peak (sinusoidal), m/s.
    climb_period_s : float
        Period of the sinusoidal climb, s (0: constant rate).
    """

    start: tuple[float, float, float]
    velocity: tuple[float, float, float]
    turn_rate: float = 0.0
    weave_period_s: float = 0.0
    climb_mps: float = 0.0
    climb_period_s: float = 0.0

    @property
    def straight(self) -> bool:
        """True for a straight line at constant velocity (the paper's tracks)."""
        return self.turn_rate == 0.0 and self.climb_mps == 0.0

    def _horizontal(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """Horizontal offset from the start, velocity and acceleration (x, y)."""
        vx, vy = self.velocity[0], self.velocity[1]
        speed = math.hypot(vx, vy)
        psi0 = math.atan2(vy, vx)
        zero = np.zeros_like(t)
        if self.turn_rate == 0.0:
            return t * vx, t * vy, vx + zero, vy + zero, zero, zero
        w = self.turn_rate
        if self.weave_period_s == 0.0:
            psi = psi0 + w * t
            r = speed / w
            c, s = np.cos(psi), np.sin(psi)
            ox = r * (s - math.sin(psi0))
            oy = -r * (c - math.cos(psi0))
            return ox, oy, speed * c, speed * s, -speed * w * s, speed * w * c
        om = 2 * math.pi / self.weave_period_s
        amp = w * speed / om**2  # signed: positive to the left
        nx, ny = -math.sin(psi0), math.cos(psi0)  # unit left of the initial track
        lat, dlat, ddlat = (
            amp * np.sin(om * t),
            amp * om * np.cos(om * t),
            -amp * om**2 * np.sin(om * t),
        )
        return (
            t * vx + nx * lat,
            t * vy + ny * lat,
            vx + nx * dlat,
            vy + ny * dlat,
            nx * ddlat,
            ny * ddlat,
        )

    def _vertical(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Height offset from the start and vertical speed."""
        if self.climb_mps == 0.0:
            return t * self.velocity[2], self.velocity[2] + np.zeros_like(t)
        c = self.climb_mps
        if self.climb_period_s == 0.0:
            return c * t, c + np.zeros_like(t)
        om = 2 * math.pi / self.climb_period_s
        return c / om * (1.0 - np.cos(om * t)), c * np.sin(om * t)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Position at time(s) ``t`` (s): shape (3,) or (N, 3)."""
        t = np.asarray(t, float)
        if self.straight:
            return np.asarray(self.start) + np.multiply.outer(t, np.asarray(self.velocity))
        ox, oy, *_ = self._horizontal(t)
        oz, _ = self._vertical(t)
        return np.asarray(self.start) + np.stack([ox, oy, oz], axis=-1)

    def velocity_at(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity at time(s) ``t``, m/s: (3,) or (N, 3)."""
        t = np.asarray(t, float)
        if self.straight:
            return np.asarray(self.velocity, float) + np.zeros((*t.shape, 3))
        _, _, vx, vy, _, _ = self._horizontal(t)
        _, vz = self._vertical(t)
        return np.stack([vx, vy, vz], axis=-1)

    def attitude_at(self, t: float | np.ndarray) -> np.ndarray:
        """Roll, pitch, yaw (radians, `datasets.sim.geometry.body_rotation`) of an
        aircraft flying this path in coordinated flight: yaw along the
        horizontal velocity, pitch the flight-path angle ``atan2(vz, V)`` (no
        angle of attack), roll the bank of a coordinated turn, ``tan(phi) = V
        psi' / g`` (right wing down, positive, in a right turn, ``psi' < 0``).
        Shape (3,) or (N, 3)."""
        t = np.asarray(t, float)
        if self.straight:
            v = self.velocity
            yaw = math.atan2(v[1], v[0])
            pitch = math.atan2(v[2], math.hypot(v[0], v[1])) if v[2] != 0.0 else 0.0
            return np.array([0.0, pitch, yaw]) + np.zeros((*t.shape, 3))
        _, _, vx, vy, ax, ay = self._horizontal(t)
        _, vz = self._vertical(t)
        v2 = vx * vx + vy * vy
        rate = (vx * ay - vy * ax) / v2  # heading rate, rad/s (left positive)
        roll = -np.arctan(np.sqrt(v2) * rate / G)
        return np.stack([roll, np.arctan2(vz, np.sqrt(v2)), np.arctan2(vy, vx)], axis=-1)


@dataclass(frozen=True)
class Encounter:
    """One scenario's geometry and timing (times in seconds of the paper sequence).

    Attributes
    ----------
    scenario, altitude : str
        As in `SimParams` (``altitude`` is ``""`` for ``none``).
    ownship : Track
        The camera aircraft.
    intruder : Track or None
        The other aircraft (None for ``none``).
    duration_s : float
        Time of the last frame of the full (``paper``) sequence: the closest
        approach for head-on and close-in (first contact, range =
        `collision_distance_m`, on a collision course).
    t_cpa : float
        Time of closest approach (NaN without intruder).
    cpa_m : float
        Closest distance between the two reference points, metres (NaN without
        intruder).
    collision : bool
        ``cpa_m < collision_distance_m``.
    """

    scenario: str
    altitude: str
    ownship: Track
    intruder: Track | None
    duration_s: float
    t_cpa: float
    cpa_m: float
    collision: bool

    def relative(self, t: float | np.ndarray) -> np.ndarray:
        """Intruder position minus ownship position at time(s) ``t``."""
        if self.intruder is None:
            raise ValueError(f"scenario {self.scenario!r} has no intruder")
        return self.intruder.position(t) - self.ownship.position(t)

    def bearing(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Azimuth (counter-clockwise from the flight direction) and elevation of
        the intruder seen from the ownship, radians."""
        r = self.relative(t)
        azimuth = np.arctan2(r[..., 1], r[..., 0])
        elevation = np.arctan2(r[..., 2], np.hypot(r[..., 0], r[..., 1]))
        return azimuth, elevation


def closest_approach(rel_start: np.ndarray, rel_velocity: np.ndarray) -> tuple[float, float]:
    """Time and distance of closest approach of a linear relative motion.

    ``r(t) = r0 + w t`` is closest at ``t* = -r0.w / |w|^2``.

    Examples
    --------
    >>> closest_approach(np.array([100.0, 10.0, 0.0]), np.array([-10.0, 0.0, 0.0]))
    (10.0, 10.0)
    """
    w2 = float(rel_velocity @ rel_velocity)
    t = 0.0 if w2 == 0.0 else -float(rel_start @ rel_velocity) / w2
    return t, float(np.linalg.norm(rel_start + rel_velocity * t))


def altitude_offset(altitude: str, params: SimParams) -> float:
    """Intruder height minus ownship height, metres, for ``higher/same/lower``."""
    sign = {"higher": 1.0, "same": 0.0, "lower": -1.0}
    if altitude not in sign:
        raise ValueError(f"altitude {altitude!r} is not one of {', '.join(sign)}")
    return sign[altitude] * params.intruder.altitude_offset_ft * FT


def ownship_track(params: SimParams, start: tuple[float, float, float] | None = None) -> Track:
    """The ownship's path: along ``+x`` from ``start`` (default: the origin at
    its height), with the manoeuvre of `OwnshipParams` (straight and level by
    default, exactly the paper's track)."""
    own = params.ownship
    v_own = own.speed_kt * KT
    if start is None:
        start = (0.0, 0.0, own.height_ft * FT)
    if not own.manoeuvring:
        return Track(start, (v_own, 0.0, 0.0))
    return Track(
        start,
        (v_own, 0.0, 0.0),
        turn_rate=math.radians(own.turn_rate_dps),
        weave_period_s=own.weave_period_s,
        climb_mps=own.climb_mps,
        climb_period_s=own.climb_period_s,
    )


def _sampled_approach(ownship: Track, intruder: Track, t_max: float) -> tuple[float, float]:
    """Time and distance of closest approach over ``[0, t_max]`` (1 ms grid,
    refined to the parabola through the best sample and its neighbours) for
    paths that are not both straight."""
    t = np.arange(0.0, t_max + 5e-4, 1e-3)
    d = np.linalg.norm(intruder.position(t) - ownship.position(t), axis=-1)
    i = int(np.argmin(d))
    if 0 < i < len(t) - 1:
        a, b, c = d[i - 1], d[i], d[i + 1]
        den = a - 2 * b + c
        shift = 0.5 * (a - c) / den if den > 0 else 0.0
        tc = float(t[i] + shift * 1e-3)
        return tc, float(np.linalg.norm(intruder.position(tc) - ownship.position(tc)))
    return float(t[i]), float(d[i])


def _turned_track(intruder: Track, v_own: float, angle_deg: float) -> Track:
    """``intruder`` (on a track parallel to the ownship's, which starts at the
    origin flying ``+x`` at ``v_own``) turned by ``angle_deg`` about the point where
    the two meet: the same meeting time and place, another heading."""
    x0, y0, z0 = intruder.start
    vx = intruder.velocity[0]
    t_meet = x0 / (v_own - vx)  # the along-track gap closes at v_own - vx
    meet = np.array([v_own * t_meet, y0, z0])
    a = math.radians(angle_deg)
    velocity = np.array([vx * math.cos(a), vx * math.sin(a), 0.0])
    return Track(tuple(map(float, meet - velocity * t_meet)), tuple(map(float, velocity)))


def make_encounter(scenario: str, altitude: str, params: SimParams) -> Encounter:
    """Build the encounter of ``scenario`` at ``altitude`` (see `EncounterGeometryParams`).

    Raises
    ------
    ValueError
        For an unknown scenario or altitude (the message lists the valid ones).
    """
    enc = params.encounter
    v_own = params.ownship.speed_kt * KT
    z_own = params.ownship.height_ft * FT
    ownship = ownship_track(params)
    if scenario == NONE_SCENARIO:
        return Encounter(
            scenario, "", ownship, None, enc.none_duration_s, math.nan, math.nan, False
        )
    dz = altitude_offset(altitude, params)
    if scenario == "head-on":
        v = params.intruder.speed_kt * KT
        intruder = Track((enc.head_on_range_m, 0.0, z_own + dz), (-v, 0.0, 0.0))
        duration = None
    elif scenario == "close-in":
        v = params.intruder.overtaken_speed_kt * KT
        intruder = Track((enc.close_in_range_m, 0.0, z_own + dz), (v, 0.0, 0.0))
        duration = None
    elif scenario == OVERTAKING_SCENARIO:
        # The second reading of "approaching another from behind": the faster
        # intruder overtakes. It starts alongside (closest approach, t = 0; a
        # forward camera cannot see it behind) and pulls ahead until it leads
        # by close_in_range_m.
        v = params.intruder.overtaking_speed_kt * KT
        lateral = -enc.overtaking_lateral_m  # world -y is the ownship's right
        intruder = Track((0.0, lateral, z_own + dz), (v, 0.0, 0.0))
        duration = enc.close_in_range_m / (v - v_own)
    elif scenario == "crossing":
        v = params.intruder.speed_kt * KT
        # It crosses the track at x_c when the ownship is crossing_ahead_m short of
        # it, coming from the right (world -y) at 90 degrees.
        x_c = v_own * enc.crossing_at_s + enc.crossing_ahead_m
        intruder = Track((x_c, -v * enc.crossing_at_s, z_own + dz), (0.0, v, 0.0))
        duration = enc.crossing_duration_s
    else:
        raise ValueError(
            f"scenario {scenario!r} is not one of head-on, crossing, close-in, "
            f"{OVERTAKING_SCENARIO}, {NONE_SCENARIO}"
        )
    if scenario in ("head-on", "close-in") and enc.track_angle_deg != 0.0:
        intruder = _turned_track(intruder, v_own, enc.track_angle_deg)
    rel0 = np.subtract(intruder.start, ownship.start)
    w = np.subtract(intruder.velocity, ownship.velocity)
    t_cpa, cpa = closest_approach(rel0, w)
    if not ownship.straight:
        # A manoeuvring ownship: the closest approach within the straight
        # encounter's span (its window), sampled; the manoeuvre then ends the
        # sequence at that approach rather than at first contact.
        span = t_cpa if duration is None else duration
        t_cpa, cpa = _sampled_approach(ownship, intruder, max(span, 0.0) * 1.5)
        collision = bool(cpa < enc.collision_distance_m)
        return Encounter(
            scenario,
            altitude,
            ownship,
            intruder,
            float(duration if duration is not None else t_cpa),
            t_cpa,
            cpa,
            collision,
        )
    collision = bool(cpa < enc.collision_distance_m)
    if duration is None:
        # Head-on and close-in end at the closest approach; on a collision
        # course at first contact, when the range falls to collision_distance_m
        # (after that the camera would be inside the other airframe).
        duration = t_cpa
        if collision:
            speed = float(np.linalg.norm(w))
            duration = t_cpa - math.sqrt(enc.collision_distance_m**2 - cpa**2) / speed
    return Encounter(
        scenario,
        altitude,
        ownship,
        intruder,
        float(duration),
        t_cpa,
        cpa,
        collision,
    )


def frame_count(duration_s: float, fps: float) -> int:
    """Frames at ``0, 1/fps, ...`` up to and including ``duration_s``."""
    return math.floor(duration_s * fps + 1e-6) + 1


# -- the detect-and-avoid grid (sim README, "The detect-and-avoid grid") ---------------

#: Track angle (degrees between the intruder's and the ownship's headings, the
#: intruder coming from the right) and vertical direction of each DAA kind.
DAA_KINDS: dict[str, tuple[float, float]] = {
    "head-on": (180.0, 0.0),
    "crossing": (90.0, 0.0),
    "close-in": (0.0, 0.0),
    "converging-45": (45.0, 0.0),
    "converging-135": (135.0, 0.0),
    "climbing": (180.0, 1.0),
    "descending": (180.0, -1.0),
}


def focal_px(params: SimParams) -> tuple[float, int, int]:
    """Focal length (px) and image size of the profile's camera (pinhole, as
    `datasets.model.Camera.from_fov`)."""
    width, height = params.camera.width, params.camera.height
    if params.profile == "quick":
        width, height = params.quick.width, params.quick.height
    return width / 2 / math.tan(math.radians(params.camera.hfov_deg) / 2), width, height


def collision_bearing_deg(scenario: str, params: SimParams) -> float:
    """Azimuth (deg, counter-clockwise from the nose) of a DAA kind's constant
    bearing: the direction of ``v_own - v_intruder`` in the horizontal plane."""
    angle, _ = DAA_KINDS[scenario]
    v_own = params.ownship.speed_kt * KT
    v_int = _daa_intruder_speed(scenario, params)
    a = math.radians(angle)
    return math.degrees(math.atan2(-v_int * math.sin(a), v_own - v_int * math.cos(a)))


def _daa_intruder_speed(scenario: str, params: SimParams) -> float:
    speed = (
        params.intruder.overtaken_speed_kt if scenario == "close-in" else params.intruder.speed_kt
    )
    return speed * KT


def daa_visible(scenario: str, params: SimParams, altitude: str = "same") -> str | None:
    """Why a DAA kind cannot be flown at these speeds (and, for a manoeuvring
    ownship, with its manoeuvre at ``altitude``), or None when it can."""
    if scenario == "close-in" and params.intruder.overtaken_speed_kt >= params.ownship.speed_kt:
        return "a close-in intruder at least as fast as the ownship is never overtaken"
    if abs(collision_bearing_deg(scenario, params)) > 90.0:
        return "its bearing is behind the wing, outside a forward camera"
    if params.ownship.manoeuvring:
        ownship, intruder, _ = _manoeuvring_daa_tracks(scenario, altitude, params)
        rel = Encounter(scenario, altitude, ownship, intruder, 0.0, 0.0, 0.0, False)
        bearing = start_bearing_deg(rel)
        if abs(bearing) > 90.0:
            return (
                f"with the ownship's manoeuvre its bearing at the first frame ({bearing:.1f} deg) "
                "is behind the wing, outside a forward camera"
            )
    return None


def make_daa_encounter(scenario: str, altitude: str, params: SimParams) -> Encounter:
    """A DAA encounter: a collision course at constant bearing (see `DaaGridParams`).

    With ``u = v_own - v_intruder`` and ``d`` the altitude offset (vertical), the
    intruder relative to the ownship is ``r(tau) = tau u + d`` at ``tau`` seconds
    before the meeting; the first frame is at ``tau0 = min(max_lead_s, tau_2px)``,
    where ``|r(tau_2px)| = f wingspan / start_size_px`` (the wingspan subtends
    ``start_size_px`` pixels), so the meeting is at ``t = tau0``.

    Raises
    ------
    ValueError
        An unknown kind or altitude, or one the camera cannot see (`daa_visible`).
    """
    if scenario not in DAA_KINDS:
        raise ValueError(f"scenario {scenario!r} is not one of {', '.join(DAA_KINDS)}")
    why = daa_visible(scenario, params, altitude)
    if why is not None:
        raise ValueError(
            f"DAA scenario {scenario!r} at ownship speed {params.ownship.speed_kt:g} kt: {why}"
        )
    daa, enc = params.daa, params.encounter
    angle, climb = DAA_KINDS[scenario]
    v_own = params.ownship.speed_kt * KT
    v_int = _daa_intruder_speed(scenario, params)
    a = math.radians(angle)
    w_int = np.array([v_int * math.cos(a), v_int * math.sin(a), climb * daa.climb_mps])
    w_own = np.array([v_own, 0.0, 0.0])
    d = np.array([0.0, 0.0, altitude_offset(altitude, params)])
    u = w_own - w_int
    fx, _, _ = focal_px(params)
    r_start = fx * params.intruder.wingspan_m / daa.start_size_px
    # |tau u + d|^2 = r_start^2, the larger root.
    uu, ud, dd = float(u @ u), float(u @ d), float(d @ d)
    disc = max(ud * ud - uu * (dd - r_start**2), 0.0)
    tau_size = (-ud + math.sqrt(disc)) / uu
    tau0 = float(min(daa.max_lead_s, max(tau_size, 1.0)))
    if params.ownship.manoeuvring:
        return _manoeuvring_daa_encounter(scenario, altitude, params)
    z_own = params.ownship.height_ft * FT
    ownship = Track((0.0, 0.0, z_own), (v_own, 0.0, 0.0))
    meet = np.array([v_own * tau0, 0.0, z_own]) + d
    intruder = Track(tuple(map(float, meet - w_int * tau0)), tuple(map(float, w_int)))
    t_cpa, cpa = closest_approach(meet - w_int * tau0 - np.array(ownship.start), -u)
    collision = bool(cpa < enc.collision_distance_m)
    end = t_cpa
    if collision:
        end = t_cpa - math.sqrt(enc.collision_distance_m**2 - cpa**2) / math.sqrt(uu)
    yaw = collision_bearing_deg(scenario, params) if daa.aim_camera else 0.0
    out = Encounter(scenario, altitude, ownship, intruder, float(end), t_cpa, cpa, collision)
    return _ended_in_view(out, params, yaw)


def _daa_kinematics(scenario: str, altitude: str, params: SimParams):
    """Intruder velocity ``w_int`` (3,), altitude offset ``d`` (3,) and the start
    rule's range ``r_start`` (m) of a DAA kind (`make_daa_encounter`)."""
    angle, climb = DAA_KINDS[scenario]
    v_int = _daa_intruder_speed(scenario, params)
    a = math.radians(angle)
    w_int = np.array([v_int * math.cos(a), v_int * math.sin(a), climb * params.daa.climb_mps])
    d = np.array([0.0, 0.0, altitude_offset(altitude, params)])
    fx, _, _ = focal_px(params)
    return w_int, d, fx * params.intruder.wingspan_m / params.daa.start_size_px


def _manoeuvring_daa_tracks(
    scenario: str, altitude: str, params: SimParams
) -> tuple[Track, Track, float]:
    """Ownship and intruder tracks and the meeting time ``T`` of a manoeuvring
    ownship's DAA encounter (`_manoeuvring_daa_encounter`)."""
    w_int, d, r_start = _daa_kinematics(scenario, altitude, params)
    daa = params.daa
    ownship = ownship_track(params)
    origin = ownship.position(0.0)
    lead = np.arange(0.0, daa.max_lead_s + 5e-4, 1e-3)
    start_range = np.linalg.norm(
        ownship.position(lead) - origin + d - np.multiply.outer(lead, w_int), axis=-1
    )
    far = np.flatnonzero(start_range >= r_start)
    tau_size = daa.max_lead_s
    if far.size:
        i = int(far[0])
        tau_size = float(lead[i])
        if i > 0:  # the crossing of r_start between samples i - 1 and i
            a, b = start_range[i - 1], start_range[i]
            tau_size = float(lead[i - 1] + 1e-3 * (r_start - a) / (b - a))
    tau0 = float(min(daa.max_lead_s, max(tau_size, 1.0)))
    meet = ownship.position(tau0) + d
    intruder = Track(tuple(map(float, meet - w_int * tau0)), tuple(map(float, w_int)))
    return ownship, intruder, tau0


def _manoeuvring_daa_encounter(scenario: str, altitude: str, params: SimParams) -> Encounter:
    """A DAA encounter of a manoeuvring ownship (`make_daa_encounter`).

    The intruder keeps the kind's velocity ``w_int`` (its track angle and
    climb relative to the ownship's initial track, ``+x``) and flies straight
    to the point where the manoeuvring ownship will be at the meeting time
    ``T`` (plus the altitude offset ``d``): ``intruder(t) = own(T) + d + w_int
    (t - T)``. ``T`` is the start rule's: the smallest ``T`` (1 ms grid,
    linearly refined) at which the range at ``t = 0``, ``|own(T) - own(0) + d
    - w_int T|``, is the range at which the wingspan subtends `start_size_px`,
    capped to [1 s, `max_lead_s`]. The bearing is no longer constant (the
    ownship turns, climbs or descends under it), so the closest approach is
    ``T`` with range 0 on a collision course (``d = 0``), else sampled
    (`_sampled_approach`, 1 ms) and refined (`scipy.optimize.minimize_scalar`
    on the squared range), first contact is the first 1 ms sample
    within `collision_distance_m` (linearly refined), and the sequence ends
    there, at the closest approach, or when the intruder's centre leaves the
    (body-fixed) camera's image.
    """
    enc = params.encounter
    ownship, intruder, tau0 = _manoeuvring_daa_tracks(scenario, altitude, params)
    if altitude_offset(altitude, params) == 0.0:
        # A collision course: they meet at T, range 0 (to rounding).
        t_cpa = tau0
        cpa = float(np.linalg.norm(intruder.position(tau0) - ownship.position(tau0)))
    else:
        t_cpa, _ = _sampled_approach(ownship, intruder, tau0 + 5.0)
        best = minimize_scalar(  # the sampled minimum, refined on the smooth square
            lambda t: float(np.sum((intruder.position(t) - ownship.position(t)) ** 2)),
            bounds=(max(t_cpa - 2e-3, 0.0), t_cpa + 2e-3),
            method="bounded",
            options={"xatol": 1e-9},
        )
        t_cpa = float(best.x)
        cpa = float(np.linalg.norm(intruder.position(t_cpa) - ownship.position(t_cpa)))
    collision = bool(cpa < enc.collision_distance_m)
    end = t_cpa
    if collision:
        t = np.arange(0.0, t_cpa + 5e-4, 1e-3)
        rng = np.linalg.norm(intruder.position(t) - ownship.position(t), axis=-1)
        inside = np.flatnonzero(rng <= enc.collision_distance_m)
        i = int(inside[0]) if inside.size else len(t) - 1
        end = float(t[i])
        if i > 0 and rng[i] < rng[i - 1]:
            a, b = rng[i - 1], rng[i]
            end = float(t[i - 1] + 1e-3 * (a - enc.collision_distance_m) / (a - b))
    out = Encounter(scenario, altitude, ownship, intruder, float(end), t_cpa, cpa, collision)
    return _ended_in_view(out, params, camera_yaw_deg(out, params))


def start_bearing_deg(enc: Encounter) -> float:
    """Azimuth (deg, counter-clockwise from the ownship's nose, in (-180, 180])
    of the intruder at ``t = 0``: the constant bearing of a straight DAA
    encounter, where a manoeuvring ownship's body-fixed camera is aimed."""
    r = enc.relative(0.0)
    heading = float(enc.ownship.attitude_at(0.0)[2])
    a = math.atan2(float(r[1]), float(r[0])) - heading
    return math.degrees(math.atan2(math.sin(a), math.cos(a)))


def _ended_in_view(enc: Encounter, params: SimParams, yaw_deg: float) -> Encounter:
    """``enc`` ending at the last instant (1 ms steps) the intruder's centre is in
    the image, if it leaves the view after entering it; otherwise ``enc``."""
    t = np.arange(0.0, enc.duration_s, 1e-3)
    inside = in_view(enc, t, params, yaw_deg)
    if inside.any() and not inside[np.argmax(inside) :].all():
        first_in = int(np.argmax(inside))
        leave = first_in + int(np.argmin(inside[first_in:]))
        return replace(enc, duration_s=float(t[leave - 1]))
    return enc


def camera_yaw_deg(enc: Encounter, params: SimParams) -> float:
    """Camera yaw of a DAA encounter: its constant bearing when aimed (a
    manoeuvring ownship: the intruder's bearing at the first frame, the
    camera then fixed to the airframe), else the configured yaw."""
    if params.encounters != "daa" or enc.intruder is None or not params.daa.aim_camera:
        return params.camera.yaw_deg
    if not enc.ownship.straight:
        return start_bearing_deg(enc)
    return collision_bearing_deg(enc.scenario, params)


def _body_rotations(attitude: np.ndarray) -> np.ndarray:
    """`datasets.sim.geometry.body_rotation` of every row of ``attitude`` (N, 3):
    (N, 3, 3), ``Rz(yaw) Ry(-pitch) Rx(roll)``."""
    roll, pitch, yaw = attitude[:, 0], attitude[:, 1], attitude[:, 2]
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    one, zero = np.ones_like(roll), np.zeros_like(roll)
    rz = np.stack([cy, -sy, zero, sy, cy, zero, zero, zero, one], axis=-1).reshape(-1, 3, 3)
    ry = np.stack([cp, zero, -sp, zero, one, zero, sp, zero, cp], axis=-1).reshape(-1, 3, 3)
    rx = np.stack([one, zero, zero, zero, cr, -sr, zero, sr, cr], axis=-1).reshape(-1, 3, 3)
    return rz @ ry @ rx


def image_position(
    enc: Encounter, t: float | np.ndarray, params: SimParams, yaw_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel position (corner origin) of the intruder's centre and its depth (m)
    in a level camera yawed ``yaw_deg`` from the nose of a ``+x`` ownship; for
    a manoeuvring ownship, in its body-fixed camera (the path's attitude,
    `Track.attitude_at`, and the camera's mounting roll and pitch with yaw
    ``yaw_deg``; no jitter)."""
    fx, width, height = focal_px(params)
    r = enc.relative(t)
    if not enc.ownship.straight:
        tt = np.atleast_1d(np.asarray(t, float))
        cam = params.camera
        mount = _body_rotations(np.radians([[cam.roll_deg, cam.pitch_deg, yaw_deg]]))[0] @ np.array(
            [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
        )
        r_wc = _body_rotations(np.atleast_2d(enc.ownship.attitude_at(tt))) @ mount
        c = np.einsum("nji,nj->ni", r_wc, np.atleast_2d(r))  # camera coordinates
        with np.errstate(divide="ignore", invalid="ignore"):
            x = width / 2 + fx * c[:, 0] / c[:, 2]
            y = height / 2 + fx * c[:, 1] / c[:, 2]
        if np.ndim(t) == 0:
            return x[0], y[0], c[0, 2]
        return x, y, c[:, 2]
    a = math.radians(yaw_deg)
    forward = np.array([math.cos(a), math.sin(a), 0.0])
    right = np.array([math.sin(a), -math.cos(a), 0.0])
    depth = r @ forward
    with np.errstate(divide="ignore", invalid="ignore"):
        x = width / 2 + fx * (r @ right) / depth
        y = height / 2 + fx * (-r[..., 2]) / depth
    return x, y, depth


def in_view(enc: Encounter, t: float | np.ndarray, params: SimParams, yaw_deg: float) -> np.ndarray:
    """Whether the intruder's centre projects inside the image at time(s) ``t``."""
    _, width, height = focal_px(params)
    x, y, depth = image_position(enc, t, params, yaw_deg)
    return (depth > 0) & (x >= 0) & (x < width) & (y >= 0) & (y < height)


def apparent_size_px(enc: Encounter, t: float | np.ndarray, params: SimParams) -> np.ndarray:
    """Wingspan over range, in pixels (the size model of the start rule)."""
    fx, _, _ = focal_px(params)
    return fx * params.intruder.wingspan_m / np.linalg.norm(enc.relative(t), axis=-1)


def earliest_visible_s(
    enc: Encounter, params: SimParams, yaw_deg: float, start_s: float, end_s: float
) -> float:
    """First time in ``[start_s, end_s]`` (1 ms grid) at which the intruder is in
    view and at least `DaaGridParams.visible_size_px` wide: the earliest moment a
    detection was geometrically possible (NaN if never).

    Ignores occlusion by terrain and cloud: it is the geometry's bound.
    """
    if enc.intruder is None:
        return math.nan
    t = np.arange(start_s, end_s + 5e-4, 1e-3)
    ok = in_view(enc, t, params, yaw_deg) & (
        apparent_size_px(enc, t, params) >= params.daa.visible_size_px
    )
    return float(t[np.argmax(ok)]) if ok.any() else math.nan


def horizon_side(enc: Encounter, params: SimParams) -> str:
    """``below`` when the intruder, at 500 m (the middle of the AOT scorer's
    300-700 m window; at its closest if it never comes that near), appears below
    the sea-level horizon (elevation under the horizon's dip
    ``acos(R / (R + h))``), else ``above``."""
    if enc.intruder is None:
        return ""
    t = np.arange(0.0, enc.duration_s + 5e-4, 1e-2)
    rng = np.linalg.norm(enc.relative(t), axis=-1)
    i = int(np.argmax(rng <= 500.0)) if (rng <= 500.0).any() else int(np.argmin(rng))
    r = enc.relative(t[i])
    elevation = math.atan2(r[2], math.hypot(r[0], r[1]))
    radius = params.world.earth_radius_m
    # The ownship's height then (a climbing or descending ownship's changes).
    dip = math.acos(radius / (radius + float(enc.ownship.position(t[i])[2])))
    return "below" if elevation < -dip else "above"
