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
from dataclasses import dataclass

import numpy as np

from datasets.sim.params import FT, KT, NONE_SCENARIO, OVERTAKING_SCENARIO, SimParams


@dataclass(frozen=True)
class Track:
    """A straight, constant-speed flight path: ``position(t) = start + velocity t``.

    Attributes
    ----------
    start : (3,) tuple of float
        World position at ``t = 0``, metres.
    velocity : (3,) tuple of float
        World velocity, m/s.
    """

    start: tuple[float, float, float]
    velocity: tuple[float, float, float]

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Position at time(s) ``t`` (s): shape (3,) or (N, 3)."""
        t = np.asarray(t, float)
        return np.asarray(self.start) + np.multiply.outer(t, np.asarray(self.velocity))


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


def make_encounter(scenario: str, altitude: str, params: SimParams) -> Encounter:
    """Build the encounter of ``scenario`` at ``altitude`` (see `EncounterParams`).

    Raises
    ------
    ValueError
        For an unknown scenario or altitude (the message lists the valid ones).
    """
    enc = params.encounter
    v_own = params.ownship.speed_kt * KT
    z_own = params.ownship.height_ft * FT
    ownship = Track((0.0, 0.0, z_own), (v_own, 0.0, 0.0))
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
    rel0 = np.subtract(intruder.start, ownship.start)
    w = np.subtract(intruder.velocity, ownship.velocity)
    t_cpa, cpa = closest_approach(rel0, w)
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
