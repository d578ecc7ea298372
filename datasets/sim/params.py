"""Parameters of the flight simulator, as frozen dataclasses.

Every field has a default (the paper's set-up, section 4.1, where the paper gives
one) and is overridable by name from a config table, nested tables for the nested
dataclasses (``[params.camera] width = 1280``). Each field declares its valid
values beside its default (`plumbing.params.param`); ``__post_init__`` checks them
and the rules across fields with `plumbing.params.validate`, whose messages name
the class and the field (``CameraParams.fps: must be in [1, 1000], got 0``);
`plumbing.params.make_params` adds the path (``dataset 'sim'.camera: ...``).

Units: SI inside the simulator. The few fields the paper states in aviation units
keep them and say so in their name (``_ft``, ``_kt``); `FT` and `KT` convert them
once, in `datasets.sim.encounter`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Literal

from datasets.sim.camera import PROFILES
from datasets.sim.imu import GyroParams
from datasets.sim.jitter import JitterParams
from plumbing.params import param, validate

#: 1 ft and 1 kt in SI units.
FT = 0.3048
KT = 0.514444

ENVIRONMENTS: tuple[str, ...] = ("ocean", "mountains")
CLOUDS: tuple[str, ...] = ("no", "yes")
#: The paper's three airprox scenarios: the default grid.
PAPER_SCENARIOS: tuple[str, ...] = ("head-on", "crossing", "close-in")
#: The second reading of the paper's "one aircraft approaching another from
#: behind": the faster intruder overtakes the ownship (``close-in`` is the first
#: reading, the ownship overtaking the slower intruder). Issue 14.
OVERTAKING_SCENARIO = "close-in-overtaking"
#: Every scenario a grid may name.
SCENARIOS: tuple[str, ...] = (*PAPER_SCENARIOS, OVERTAKING_SCENARIO)
ALTITUDES: tuple[str, ...] = ("higher", "same", "lower")
#: The extra scenario without an intruder (for false-alarm rates).
NONE_SCENARIO = "none"
#: Encounter kinds of the detect-and-avoid grid only (``encounters = "daa"``).
DAA_SCENARIOS: tuple[str, ...] = ("converging-45", "converging-135", "climbing", "descending")
#: Which encounter construction a grid uses.
ENCOUNTER_GRIDS: tuple[str, ...] = ("paper", "daa")
#: The named cameras (`datasets.sim.camera.PROFILES`) `SimParams.camera_profile` may name.
CAMERA_PROFILES: tuple[str, ...] = tuple(PROFILES)


#: A colour: blue, green, red in [0, 1].
_COLOUR = {"ge": 0.0, "le": 1.0, "each": True}


def _colour_checks(params: object, *names: str) -> list[tuple[str, bool, str]]:
    return [(n, len(getattr(params, n)) == 3, "3 numbers (blue, green, red)") for n in names]


def _distinct(params: object, *names: str) -> list[tuple[str, bool, str]]:
    return [
        (n, len(set(getattr(params, n))) == len(getattr(params, n)), "free of repeated values")
        for n in names
    ]


def _non_empty(params: object, *names: str) -> list[tuple[str, bool, str]]:
    return [(n, len(getattr(params, n)) > 0, "non-empty") for n in names]


@dataclass(frozen=True)
class CameraParams:
    """The forward camera of the ownship.

    Attributes
    ----------
    width, height : int
        Image size in pixels, default 640 x 480 (the paper does not state its
        resolution). The ``quick`` profile replaces them by
        `QuickParams.width` / `QuickParams.height`.
    hfov_deg : float
        Horizontal field of view in degrees, open interval (0, 180); default 50.
    fps : float
        Frame rate, default 15 frames/s.
    roll_deg, pitch_deg, yaw_deg : float
        Mounting angles of the camera relative to the aircraft body, degrees
        (pitch positive up, yaw positive left, roll positive right wing down).
        Default 0: the camera looks along the flight path, as the paper's does.
        Roll and pitch are limited to +-20 deg (they are rendered as a homography
        of a level view, whose margin grows with them); yaw to +-90 deg.
    """

    width: int = param(640, integer=True, ge=16, le=8192)
    height: int = param(480, integer=True, ge=16, le=8192)
    hfov_deg: float = param(50.0, gt=0.0, lt=180.0)
    fps: float = param(15.0, ge=1.0, le=1000.0)
    roll_deg: float = param(0.0, ge=-20.0, le=20.0)
    pitch_deg: float = param(0.0, ge=-20.0, le=20.0)
    yaw_deg: float = param(0.0, ge=-90.0, le=90.0)

    def __post_init__(self) -> None:
        validate(self)


#: Largest bank of an ownship manoeuvre, degrees (gentle turns: the rendering
#: margin of the level canvas grows with it).
MAX_BANK_DEG = 30.0


#: Ownship manoeuvres of the ``daa`` grid's intruder-free flights, by name:
#: `OwnshipParams` overrides. S-turns (``weave``) at the standard rate of
#: 3 deg/s with a 20 s period stay within 37 m of the track at 136 kt (inside
#: the scattered clouds' 40 m clearance); climbs and descents are a smooth
#: climb and return of 2.5-3 m/s peak over 120 s (95-115 m).
NONE_MANOEUVRES: dict[str, dict[str, float]] = {
    "level": {},
    "weave-left": {"turn_rate_dps": 3.0, "weave_period_s": 20.0},
    "weave-right": {"turn_rate_dps": -3.0, "weave_period_s": 20.0},
    "climb": {"climb_mps": 3.0, "climb_period_s": 120.0},
    "descent": {"climb_mps": -2.5, "climb_period_s": 120.0},
    "weave-left+climb": {
        "turn_rate_dps": 3.0,
        "weave_period_s": 20.0,
        "climb_mps": 3.0,
        "climb_period_s": 120.0,
    },
    "weave-right+descent": {
        "turn_rate_dps": -3.0,
        "weave_period_s": 20.0,
        "climb_mps": -2.5,
        "climb_period_s": 120.0,
    },
    "turn-left": {"turn_rate_dps": 3.0},
    "turn-right": {"turn_rate_dps": -3.0},
}
#: The default mix, flight ``i`` taking entry ``i mod 6``.
NONE_MANOEUVRE_MIX: tuple[str, ...] = (
    "level",
    "weave-left",
    "climb",
    "weave-right+descent",
    "turn-left",
    "descent",
)


@dataclass(frozen=True)
class OwnshipParams:
    """The camera-carrying aircraft: straight and level along world ``+x`` by
    default, optionally turning, climbing or descending (sim README, "Ownship manoeuvres";
    `datasets.sim.encounter.Track` has the closed forms).

    Attributes
    ----------
    height_ft : float
        Height above the surface below the track, feet; default 1000 ft (paper,
        section 4.1: "most mid-air collisions occur below 2000 feet"). Over the
        mountains it is measured from the valley floor the track follows.
    speed_kt : float
        True airspeed in knots, default 108 kt (the Cessna 172's cruise, paper).
    turn_rate_dps : float
        Heading rate of a coordinated turn, deg/s, positive to the left; default
        0 (straight). 3 deg/s is the standard rate (a 2-minute full circle),
        banked ``atan(V rate / g)``: 16.6 deg at 108 kt. At most 6 deg/s and a
        bank of `MAX_BANK_DEG`.
    weave_period_s : float
        0 (default): a constant turn at `turn_rate_dps`. ``T > 0``: S-turns about
        the initial track of period ``T`` (10-600 s) whose heading rate peaks at
        `turn_rate_dps`, so the flight stays within ``rate V / (2 pi / T)^2`` of
        its track (118 m for 3 deg/s, 40 s, 108 kt).
    climb_mps : float
        Vertical speed, m/s, positive up, at most 10; default 0 (level). With
        `climb_period_s` the peak of a smooth climb and return.
    climb_period_s : float
        0 (default): a constant climb or descent rate. ``T > 0`` (10-3600 s):
        ``vz = climb_mps sin(2 pi t / T)``, which starts and ends level.
    """

    height_ft: float = param(1000.0, ge=50.0, le=20000.0)
    speed_kt: float = param(108.0, ge=1.0, le=1000.0)
    turn_rate_dps: float = param(0.0, ge=-6.0, le=6.0)
    weave_period_s: float = param(0.0, ge=0.0, le=600.0)
    climb_mps: float = param(0.0, ge=-10.0, le=10.0)
    climb_period_s: float = param(0.0, ge=0.0, le=3600.0)

    def __post_init__(self) -> None:
        validate(self, self._checks())

    def _checks(self) -> Iterator[tuple[str, bool, str]]:
        # A generator: the bank is computed only once the fields are numbers.
        for name, hi in (("weave_period_s", 600.0), ("climb_period_s", 3600.0)):
            value = getattr(self, name)
            yield name, value == 0.0 or value >= 10.0, f"0 (constant rate) or in [10, {hi:g}] s"
        bank = math.degrees(
            math.atan(self.speed_kt * KT * math.radians(self.turn_rate_dps) / 9.80665)
        )
        yield (
            "turn_rate_dps",
            abs(bank) <= MAX_BANK_DEG,
            f"a gentle turn, banking at most {MAX_BANK_DEG:g} deg (at speed_kt "
            f"{self.speed_kt:g} it banks {abs(bank):.1f} deg: lower the rate)",
        )

    @property
    def manoeuvring(self) -> bool:
        """True when the ownship turns, climbs or descends."""
        return self.turn_rate_dps != 0.0 or self.climb_mps != 0.0


@dataclass(frozen=True)
class IntruderParams:
    """The other aircraft: a Cessna 172 sized low-poly mesh.

    Attributes
    ----------
    speed_kt : float
        Its speed in the head-on and crossing scenarios, default 108 kt (paper).
    overtaken_speed_kt : float
        Its speed in ``close-in``, where the ownship overtakes it from behind;
        default 60 kt (a Cessna in slow flight), so the closure is 48 kt. Must be
        below the ownship's speed.
    overtaking_speed_kt : float
        Its speed in ``close-in-overtaking``, where it overtakes the ownship from
        behind; default 156 kt, the same 48 kt closure as ``close-in``. Must be
        above the ownship's speed.
    altitude_offset_ft : float
        Height above (``higher``) or below (``lower``) the ownship, feet; default
        65 ft (paper: "approximately 65 feet").
    length_m, wingspan_m, height_m : float
        Overall size of the mesh, default 8.28 m, 11.0 m (paper) and 2.72 m
        (Cessna 172 overall height); the mesh is scaled to them.
    colour : tuple of float
        Paint, blue-green-red in [0, 1]; default off-white.
    trim_colour : tuple of float
        Colour of the fin, the stabiliser and the wing tips; default dark red.
    propeller_rpm : float
        Speed of a two-bladed propeller at the nose, revolutions per minute;
        default 0: no propeller (the paper's description has none, and frames
        keep their bytes). 2,400 rpm is a Cessna 172's cruise (its tachometer's
        green arc ends at 2,700): 40 rev/s, 960 deg a frame at 15 frames/s, so
        the image of the two blades (symmetric under 180 deg) steps by an
        aliased 60 deg a frame. The blades are rendered at each frame's instant
        (no rotational smear, as in a Unity render without motion blur; the
        camera profiles' exposure blur moves them as a rigid part of the
        aircraft). The angle is `datasets.sim.aircraft.propeller_angle_deg`.
    propeller_diameter_m : float
        Diameter of the propeller disc, default 1.9 m (the Cessna 172R/S
        pilot's operating handbooks give a 75-76 in, 1.91-1.93 m, McCauley
        fixed-pitch propeller).
    propeller_phase_deg : float
        Blade angle at ``t = 0``, degrees clockwise from straight up seen from
        behind (the direction a Lycoming engine turns); default 0.
    """

    speed_kt: float = param(108.0, ge=1.0, le=1000.0)
    overtaken_speed_kt: float = param(60.0, ge=1.0, le=1000.0)
    overtaking_speed_kt: float = param(156.0, ge=1.0, le=1000.0)
    altitude_offset_ft: float = param(65.0, ge=0.0, le=5000.0)
    length_m: float = param(8.28, ge=0.5, le=100.0)
    wingspan_m: float = param(11.0, ge=0.5, le=100.0)
    height_m: float = param(2.72, ge=0.5, le=100.0)
    colour: tuple[float, float, float] = param((0.86, 0.88, 0.9), **_COLOUR)
    trim_colour: tuple[float, float, float] = param((0.15, 0.15, 0.6), **_COLOUR)
    propeller_rpm: float = param(0.0, ge=0.0, le=10000.0)
    propeller_diameter_m: float = param(1.9, gt=0.3, le=10.0)
    propeller_phase_deg: float = param(0.0, ge=-360.0, le=360.0)

    def __post_init__(self) -> None:
        checks = list(_colour_checks(self, "colour", "trim_colour"))
        checks.append(
            (
                "propeller_diameter_m",
                lambda: self.propeller_diameter_m < self.height_m,
                "below height_m (the disc must fit the airframe's height)",
            )
        )
        validate(self, checks)


@dataclass(frozen=True)
class EncounterGeometryParams:
    """Geometry and timing of the three airprox scenarios (paper, section 4.1).

    Every scenario starts with the ownship at the world origin flying along
    ``+x``; ``t`` is seconds since the first frame.

    Attributes
    ----------
    head_on_range_m : float
        ``head-on``: the intruder starts this far ahead on the reciprocal track,
        default 3000 m; the sequence ends at the closest approach (27 s, 405
        frames at 108 kt each), or at first contact on a collision course
        (range `collision_distance_m`).
    crossing_ahead_m : float
        ``crossing``: the intruder, flying at 90 deg from the right, crosses the
        ownship's track this far ahead of the ownship; default 250 m, so they pass
        177 m apart (the paper's "few hundred metres ahead"). 0 is a collision
        course.
    crossing_at_s : float
        Time at which the intruder crosses the track, default 9.0 s: it enters the
        50 deg field of view at 5.1 s (517 m away), so the first 75 frames have no
        target (true negatives).
    crossing_duration_s : float
        Length of the crossing sequence, default 13.4 s (202 frames); the
        intruder leaves the field of view at 10.4 s, 0.8 s before the closest
        approach (177 m, at 45 deg).
    close_in_range_m : float
        ``close-in``: the slower intruder starts this far ahead on the same
        track, default 300 m; the sequence ends at the closest approach (12.1 s,
        183 frames at 48 kt closure), or at first contact (11.7 s, 176 frames).
        ``close-in-overtaking`` ends when the faster intruder is this far ahead.
    overtaking_lateral_m : float
        ``close-in-overtaking``: the intruder passes this far to the right of the
        ownship's track (default 15 m; at the same altitude it would otherwise
        fly through the camera). The sequence starts at the closest approach,
        the intruder alongside (a forward camera cannot see it behind), and
        shows it pulling ahead: 12.1 s, 183 frames at the default speeds.
    none_duration_s : float
        Length of a ``none`` sequence (no intruder), default 13.4 s.
    collision_distance_m : float
        An encounter is a collision when the closest approach of the two
        aircraft's reference points is below this, default 11 m (two half
        wingspans of 5.5 m: the aircraft touch).
    track_angle_deg : float
        ``head-on`` and ``close-in``: the intruder's track turned by this angle
        (degrees, positive to the left, in the horizontal plane) from the
        ownship's (reciprocal or same) track, about the point where the two
        meet; default 0, parallel tracks as in the paper's description. The
        intruder still meets the ownship at the same time and place, so the
        encounter stays a collision course at constant bearing, but that bearing
        is no longer the ownship's direction of flight: the intruder sits off the
        focus of expansion (a test of the parallel-track recall ceiling).
    """

    head_on_range_m: float = param(3000.0, ge=50.0, le=50000.0)
    crossing_ahead_m: float = param(250.0, ge=-5000.0, le=5000.0)
    crossing_at_s: float = param(9.0, ge=0.0, le=600.0)
    crossing_duration_s: float = param(13.4, ge=0.1, le=600.0)
    close_in_range_m: float = param(300.0, ge=20.0, le=50000.0)
    overtaking_lateral_m: float = param(15.0, ge=-5000.0, le=5000.0)
    none_duration_s: float = param(13.4, ge=0.1, le=600.0)
    collision_distance_m: float = param(11.0, ge=0.0, le=1000.0)
    track_angle_deg: float = param(0.0, ge=-60.0, le=60.0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class DaaGridParams:
    """The detect-and-avoid encounter grid (``SimParams.encounters = "daa"``; sim README).

    Every DAA encounter is a collision course at constant bearing, offset only by
    the altitude (``higher`` / ``lower``: the intruder passes
    `IntruderParams.altitude_offset_ft` above or below): the intruder's track
    meets the ownship's at the closest approach. ``t = 0`` is the sequence's first
    frame; it starts when the intruder is `start_size_px` wide or `max_lead_s`
    before the closest approach, whichever is later (the nearer to the closest
    approach: so it is never more than `max_lead_s` long), and ends at the
    closest approach, at first contact on a collision course, or when the
    intruder leaves the view.

    Attributes
    ----------
    start_size_px : float
        Apparent size (wingspan over range, times the focal length in pixels) of
        the intruder at the first frame, default 2 px.
    max_lead_s : float
        No sequence starts more than this before the closest approach, default
        45 s.
    visible_size_px : float
        The smallest apparent size at which a detection is counted as
        geometrically possible (for the sequence's ``max_warning_s``), default 1 px.
    climb_mps : float
        Vertical speed of the ``climbing`` / ``descending`` intruder, default
        5 m/s (about 1000 ft/min); it flies head-on and passes through the
        ownship's level (plus the altitude offset) at the closest approach.
    aim_camera : bool
        Yaw the camera towards the encounter's constant bearing (default True):
        the camera of a multi-camera ring that sees that sector. Without it a
        90-degree crossing collision course at equal speeds (bearing 45 deg) is
        outside a 50 deg camera. Kinds whose bearing is more than 90 deg off
        the nose (behind the wing) are left out of the grid.
    manoeuvres : tuple of str
        Opt-in (default none, the grid unchanged): every collision course is
        also flown with the ownship flying each of these `NONE_MANOEUVRES`
        (not ``level``; a constant turn away from the clear ocean becomes
        S-turns with a climb or descent, as for the intruder-free flights), id
        suffix ``-<manoeuvre>`` (``+`` written ``_``). The intruder flies
        straight to where the manoeuvring ownship will be at the meeting
        (`datasets.sim.encounter.make_daa_encounter`); the camera, aimed at
        the intruder's bearing at the first frame, stays fixed to the airframe.
    """

    start_size_px: float = param(2.0, ge=0.1, le=1000.0)
    max_lead_s: float = param(45.0, ge=1.0, le=600.0)
    visible_size_px: float = param(1.0, ge=0.01, le=1000.0)
    climb_mps: float = param(5.0, ge=0.0, le=100.0)
    aim_camera: bool = True
    manoeuvres: tuple[str, ...] = param(
        (), each=True, choices=tuple(n for n in NONE_MANOEUVRES if n != "level")
    )

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class QuickParams:
    """The ``quick`` profile: the same 36-sequence grid, small and short.

    Each quick sequence is a window of the paper sequence where the intruder is
    in view and growing, so a detector has something to find.

    Attributes
    ----------
    width, height : int
        Image size, default 320 x 240.
    frames : int
        Frames per sequence, default 50 (3.3 s at 15 fps).
    head_on_end_s : float
        The ``head-on`` window ends this long before the closest approach,
        default 0.7 s: the intruder grows from about 8 to 50 px across (at 320
        px width) and is in view throughout, also 65 ft higher or lower.
    close_in_end_s : float
        The ``close-in`` window ends this long before the closest approach,
        default 2.3 s: the intruder grows from about 27 to 65 px across and,
        65 ft higher or lower, is still inside the 37 deg vertical view.
    crossing_start_s : float
        ``crossing`` window starts this long after the intruder enters the field
        of view, default 0.3 s.
    overtaking_start_s : float
        The ``close-in-overtaking`` window starts this long after the closest
        approach, default 3.0 s: the intruder, 74 m ahead, is inside the view
        also 65 ft higher or lower, and shrinks from about 50 to 25 px across.
    """

    width: int = param(320, integer=True, ge=16, le=8192)
    height: int = param(240, integer=True, ge=16, le=8192)
    frames: int = param(50, integer=True, ge=2, le=100000)
    head_on_end_s: float = param(0.7, ge=0.0, le=600.0)
    close_in_end_s: float = param(2.3, ge=0.0, le=600.0)
    crossing_start_s: float = param(0.3, ge=-600.0, le=600.0)
    overtaking_start_s: float = param(3.0, ge=0.0, le=600.0)

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class SkyParams:
    """Sky and sun.

    Attributes
    ----------
    zenith_colour, horizon_colour : tuple of float
        Sky colour (blue, green, red in [0, 1]) straight up and at the horizon;
        defaults a clear-day blue fading to a pale hazy horizon. The horizon
        colour is also the haze colour (aerial perspective).
    sun_azimuth_deg : float
        Sun direction, degrees counter-clockwise from the flight direction
        (+x) about +z; default -35 (ahead, to the right).
    sun_elevation_deg : float
        Sun elevation, default 32 deg: just above the top of the 50 deg view, so
        it lights the scene and its glint appears in the lower sea.
    sun_intensity : float
        Brightness of the direct sun relative to the sky ambient, default 1.0.
    """

    zenith_colour: tuple[float, float, float] = param((0.78, 0.52, 0.28), **_COLOUR)
    horizon_colour: tuple[float, float, float] = param((0.93, 0.86, 0.80), **_COLOUR)
    sun_azimuth_deg: float = param(-35.0, ge=-360.0, le=360.0)
    sun_elevation_deg: float = param(32.0, ge=1.0, le=90.0)
    sun_intensity: float = param(1.0, ge=0.0, le=10.0)

    def __post_init__(self) -> None:
        validate(self, _colour_checks(self, "zenith_colour", "horizon_colour"))


@dataclass(frozen=True)
class SeaParams:
    """The ocean: a sea-level sphere with procedural waves.

    Attributes
    ----------
    texel_m : float
        Size of one texel of the finest wave texture, default 0.25 m.
    tile_texels : int
        The wave texture is a tileable square of this many texels, default 1024
        (a 256 m tile; haze and mip-mapping hide the repetition).
    wavelength_m : float
        Dominant wavelength of the waves, default 30 m (a wind sea of a
        moderate breeze, about 7 m/s).
    slope_rms : float
        RMS wave slope, default 0.18 (Cox and Munk's value for a 7 m/s wind).
    wind_deg : float
        Direction the waves travel, degrees from +x about +z, default 60.
    drift_mps : float
        Speed at which the wave pattern travels, default 0 (a still sea, as the
        paper's "calm ocean"): every surface is then fixed in the world, so the
        background's image motion is exactly the ego-motion field radiating from
        the focus of expansion. 6.8 m/s is the phase speed of 30 m waves
        (``sqrt(g L / 2 pi)``): a moving sea, whose own motion pulls the flow's
        focus of expansion tens of pixels off the ownship's (a robustness test).
    water_colour : tuple of float
        Body colour of the water (blue, green, red), default deep blue-green.
    glint_sharpness : float
        Exponent of the sun's specular lobe, default 400.
    whitecaps : bool
        Scattered whitecaps on the highest crests (a moderate breeze, 7 m/s);
        default False: the paper's "calm ocean".
    mip_footprint : {"larger", "mean"}
        Which pixel footprint picks the wave texture's mip level: ``larger``
        (default), the footprint along the view, ``t / (fx cos(incidence))``,
        as a GPU's trilinear filter (and so Unity) does; ``mean``, the geometric
        mean of the two axes (the old default), which under-filters the waves
        along the view: they alias, and their optical flow in the lower half of
        the image points away from the scene's.
    """

    texel_m: float = param(0.25, ge=0.01, le=10.0)
    tile_texels: int = param(1024, choices=(128, 256, 512, 1024, 2048))
    wavelength_m: float = param(30.0, ge=0.5, le=500.0)
    slope_rms: float = param(0.18, ge=0.0, le=0.5)
    wind_deg: float = param(60.0, ge=-360.0, le=360.0)
    drift_mps: float = param(0.0, ge=0.0, le=50.0)
    water_colour: tuple[float, float, float] = param((0.32, 0.22, 0.06), **_COLOUR)
    glint_sharpness: float = param(400.0, ge=1.0, le=1e5)
    whitecaps: bool = False
    mip_footprint: Literal["larger", "mean"] = param("larger", choices=("larger", "mean"))

    def __post_init__(self) -> None:
        validate(self, _colour_checks(self, "water_colour"))


@dataclass(frozen=True)
class TerrainParams:
    """The mountains: a procedural height field around a valley.

    The ownship follows the valley (along +x) so that it can fly straight and
    level at its height above the valley floor while ridges on both sides rise
    above the horizon.

    Attributes
    ----------
    texel_m : float
        Grid spacing of the height field, default 16 m.
    tile_texels : int
        The height field is a tileable square of this many texels, default 2048
        (a 32.8 km tile).
    peak_m : float
        Height of the highest ridges above the valley floor, default 1500 m:
        ridges near the valley rise well above the ownship's 305 m, i.e. above
        the horizon.
    valley_half_width_m : float
        Half width of the flat-bottomed valley the track follows, default 1000 m
        (the slopes then rise over 900 m).
    floor_relief_m : float
        RMS relief of the valley floor (small hills), default 25 m.
    detail_texel_m : float
        Texel of the ground detail texture (fields, rock, forest), default 1 m.
    max_distance_m : float
        Terrain is traced out to this distance, default 32 km; beyond it the
        haze leaves nothing to see.
    step_growth : float
        Ray-march step as a fraction of the distance, default 0.016 (about 300
        samples per column).
    refine_steps : int
        Regula-falsi refinements of each near hit (where the finest height
        field is read) after the linear one between samples, default 0: at the
        default step the linear estimate already puts the ground texture where
        optical flow expects it (the flow test's error does not change).
    mip_footprint : {"across", "larger"}
        Which pixel footprint picks the ground textures' mip level: ``across``
        (default), the footprint across the view, ``distance / fx``;
        ``larger``, the larger of that and the footprint along the view (the
        ground distance between neighbouring rows' hits, long where the ground
        is seen at a grazing angle: hill crests, ridges, the far valley floor),
        a GPU's trilinear rule. Measured on seed 1 (README, "What it finds"), ``larger``
        over-blurs the grazing ground, and the paper detector's false
        positives over the mountains rose from 16 to 43 (6 sequences): the
        texture it removes is what the flow needed there.
    """

    texel_m: float = param(16.0, ge=1.0, le=200.0)
    tile_texels: int = param(2048, choices=(256, 512, 1024, 2048, 4096))
    peak_m: float = param(1500.0, ge=0.0, le=8000.0)
    valley_half_width_m: float = param(1000.0, ge=100.0, le=20000.0)
    floor_relief_m: float = param(25.0, ge=0.0, le=500.0)
    detail_texel_m: float = param(1.0, ge=0.05, le=20.0)
    max_distance_m: float = param(32000.0, ge=500.0, le=200000.0)
    step_growth: float = param(0.016, ge=0.001, le=0.1)
    refine_steps: int = param(0, integer=True, ge=0, le=5)
    mip_footprint: Literal["across", "larger"] = param("across", choices=("across", "larger"))

    def __post_init__(self) -> None:
        validate(self, [("detail_texel_m", self._power_of_two, "texel_m / 2^k (k = 0, 1, 2, ...)")])

    def _power_of_two(self) -> bool:
        ratio = self.texel_m / self.detail_texel_m
        return ratio >= 1 and abs(math.log2(ratio) - round(math.log2(ratio))) <= 1e-9


@dataclass(frozen=True)
class CloudParams:
    """Clouds of the ``clouds = "yes"`` environments.

    Two kinds: a broken layer above the ownship (a flat deck of soft-edged cloud
    at `layer_height_m`), and scattered clouds near the flight level, drawn as
    world-fixed soft sprites on vertical planes across the track, some of which
    pass between the camera and the intruder.

    Attributes
    ----------
    layer_height_m : float
        Height of the layer's base above sea level / the valley floor, default
        1100 m (about 2600 ft above the ownship).
    layer_cover : float
        Fraction of the sky the layer covers, default 0.55 (broken).
    layer_scale_m : float
        Size of the layer's cells, default 1500 m.
    scattered_per_km2 : float
        Scattered clouds per square kilometre, default 0.2.
    scattered_radius_m : tuple of float
        Range of their radii, default 60 to 220 m.
    scattered_band_m : tuple of float
        Their centres' height relative to the ownship, default -60 to +260 m.
    track_clearance_m : float
        No scattered cloud comes closer than this to the ownship's track (so it
        never flies through one), default 40 m beyond the cloud's radius.
    visibility_m : float
        Meteorological visibility under the clouds, default 18 km (the clear
        environments use `WorldParams.visibility_m`).
    """

    layer_height_m: float = param(1100.0, ge=10.0, le=20000.0)
    layer_cover: float = param(0.55, ge=0.0, le=1.0)
    layer_scale_m: float = param(1500.0, ge=50.0, le=50000.0)
    scattered_per_km2: float = param(0.2, ge=0.0, le=10.0)
    scattered_radius_m: tuple[float, float] = param((60.0, 220.0), ge=5.0, finite=True, each=True)
    scattered_band_m: tuple[float, float] = param((-60.0, 260.0), finite=True, each=True)
    track_clearance_m: float = param(40.0, ge=0.0, le=5000.0)
    visibility_m: float = param(18000.0, ge=100.0, le=500000.0)

    def __post_init__(self) -> None:
        validate(self, [(n, lambda n=n: self._ordered(n), "(low, high)") for n in self._RANGES])

    _RANGES = ("scattered_radius_m", "scattered_band_m")

    def _ordered(self, name: str) -> bool:
        value = getattr(self, name)
        return isinstance(value, tuple) and len(value) == 2 and value[0] <= value[1]


@dataclass(frozen=True)
class WorldParams:
    """Everything around the aircraft.

    Attributes
    ----------
    visibility_m : float
        Meteorological visibility of the clear environments, default 30 km; haze
        follows Koschmieder's law, transmittance ``exp(-3.912 d / V)``.
    earth_radius_m : float
        Radius of the (spherical) earth, default 6371 km: the sea horizon lies
        0.56 deg below the level line at 1000 ft, as in reality.
    sky, sea, terrain, clouds
        The parts, see their classes.
    """

    visibility_m: float = param(30000.0, ge=100.0, le=500000.0)
    earth_radius_m: float = param(6371000.0, ge=1e5, le=1e9)
    sky: SkyParams = SkyParams()
    sea: SeaParams = SeaParams()
    terrain: TerrainParams = TerrainParams()
    clouds: CloudParams = CloudParams()

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class SensorParams:
    """The camera's sensor and electronics, applied after the scene.

    The defaults are the paper's renders, Unity-like (README, "What it finds"): noise-free, not
    compressed, no jitter; only the blur of a good lens, which also
    anti-aliases edges as a game engine's multisampling does. Sensor noise is
    not neutral for the paper's detector: after its 11 px close-minus-open
    filter, 2.9 gray levels of noise are texture, and every sky cell then
    carries flow. `REALISTIC_NOISE` holds the noise of a real CMOS camera.

    Attributes
    ----------
    blur_sigma_px : float
        Gaussian optics blur, pixels; default 0.7 (a good small lens).
    read_noise : float
        Read noise, gray levels RMS; default 0 (a rendered frame). A small
        machine-vision camera: 1.5 (`REALISTIC_NOISE`).
    shot_noise : float
        Shot-noise gain: the variance grows by this many gray levels squared per
        gray level of signal; default 0. `REALISTIC_NOISE`: 0.03 (2 levels RMS
        at mid gray).
    jitter_deg_rms : float
        Camera jitter: small random rotations about the three axes, degrees RMS
        per axis; default 0 (the paper's simulator did not model it).
    jitter_correlation : float
        Frame-to-frame correlation of the jitter (AR(1) coefficient), default 0.6.
    jpeg_quality : int
        JPEG compression quality 1-100; default 0, no compression.
    """

    blur_sigma_px: float = param(0.7, ge=0.0, le=20.0)
    read_noise: float = param(0.0, ge=0.0, le=100.0)
    shot_noise: float = param(0.0, ge=0.0, le=10.0)
    jitter_deg_rms: float = param(0.0, ge=0.0, le=2.0)
    jitter_correlation: float = param(0.6, ge=0.0, le=0.99)
    jpeg_quality: int = param(0, integer=True, ge=0, le=100)

    def __post_init__(self) -> None:
        validate(self)


#: Sensor noise of a small CMOS machine-vision camera (the simulator's default
#: before it was matched to the paper's noise-free renders), as
#: ``[dataset.params.sensor]`` overrides: read noise 1.5
#: and shot-noise gain 0.03 gray levels, about 2.9 levels RMS on the sky.
REALISTIC_NOISE: dict[str, float] = {"read_noise": 1.5, "shot_noise": 0.03}


@dataclass(frozen=True)
class SimParams:
    """Parameters of the `sim` dataset: which encounters, and how they look.

    The sequences are the product of `environments` x `clouds` x `scenarios` x
    `altitudes` (the paper's 36 by default), plus one ``none`` sequence per
    environment x clouds with `include_none`.

    Attributes
    ----------
    profile : {"paper", "quick"}
        ``paper`` (default): full-size frames, whole encounters (9,448 frames in
        the default grid). ``quick``: `quick` frames and windows, for tests and
        trial runs (1,800 frames).
    environments : tuple of str
        Of ``ocean``, ``mountains``; default both.
    clouds : tuple of str
        Of ``no``, ``yes``; default both.
    scenarios : tuple of str
        Of ``head-on``, ``crossing``, ``close-in`` (the paper's three, the
        default) and ``close-in-overtaking`` (the second reading of close-in:
        the intruder overtakes the ownship).
    altitudes : tuple of str
        Of ``higher``, ``same``, ``lower`` (intruder relative to the ownship);
        default all three.
    include_none : bool
        Add a sequence without intruder per environment x clouds, default False.
    encounters : {"paper", "daa"}
        ``paper`` (default): the paper's encounters. ``daa``: the
        detect-and-avoid grid (`DaaGridParams`), which also allows the kinds of
        `DAA_SCENARIOS`.
    ownship_speeds_kt : tuple of float
        ``daa`` only: one copy of the grid per ownship speed (the sequence id
        ends in ``-<speed>kt``); default empty, the one `OwnshipParams.speed_kt`.
        Combinations the camera cannot see (a ``close-in`` intruder faster than
        the ownship, a bearing behind the wing) are left out.
    none_flights : int
        Intruder-free flights per environment x clouds with `include_none`,
        default 1 (the paper's ``<env>-none``). In the ``daa`` grid flight ``i``
        is ``<env>-none-<i>``: level flight at the speeds of `ownship_speeds_kt`
        in turn, at heights `none_heights_ft` in turn, each from its own start
        along the track (`none_spacing_m`).
    none_heights_ft : tuple of float
        Heights of the ``daa`` grid's intruder-free flights, default empty (the
        ownship's height).
    none_manoeuvres : tuple of str
        ``daa``: the ownship manoeuvre of flight ``i`` is entry ``i mod n``
        (names of `NONE_MANOEUVRES`); default `NONE_MANOEUVRE_MIX`: level,
        S-turns, a climb, S-turns descending, a standard-rate turn, a descent.
        Constant turns (``turn-*``) are flown over the clear ocean only (over the
        mountains they would leave the valley, under clouds meet the scattered
        cumulus); elsewhere the flight flies ``weave-left+climb`` /
        ``weave-right+descent`` instead. ``["level"]``: level flights only
        (the footage before manoeuvres existed).
    none_spacing_m : float
        ``daa``: flight ``i`` starts ``(i x none_spacing_m) mod 20 km`` along the
        track (the scattered clouds span the first 45 km: a 300 s flight at 70 m/s
        ends by 41 km), default 7919 m.
    camera, ownship, intruder, encounter, quick, world, sensor, daa
        See their classes.
    camera_profile : str
        A named camera (`datasets.sim.camera.PROFILES`: ``ideal``,
        ``realistic``, ``harsh``, ``realistic-rs``) that replaces `sensor`'s blur, noise and
        compression by its full pipeline (motion blur, vignetting, chroma noise,
        JPEG, auto-exposure; ``realistic-rs``: with a 25 ms rolling shutter);
        default ``""``, none (the `sensor` rendering, unchanged).
    attitude_jitter : JitterParams
        The ownship's attitude disturbance (airframe motion plus engine
        vibration, `datasets.sim.jitter`); default off.
    gyro : GyroParams
        Errors of the rate gyro logged with every frame (`datasets.sim.imu`).
    """

    profile: Literal["paper", "quick"] = param("paper", choices=("paper", "quick"))
    environments: tuple[str, ...] = param(ENVIRONMENTS, choices=ENVIRONMENTS, each=True)
    clouds: tuple[str, ...] = param(CLOUDS, choices=CLOUDS, each=True)
    scenarios: tuple[str, ...] = param(
        PAPER_SCENARIOS, choices=SCENARIOS + DAA_SCENARIOS, each=True
    )
    altitudes: tuple[str, ...] = param(ALTITUDES, choices=ALTITUDES, each=True)
    include_none: bool = False
    encounters: str = param("paper", choices=ENCOUNTER_GRIDS)
    ownship_speeds_kt: tuple[float, ...] = param((), ge=1.0, le=1000.0, each=True)
    none_flights: int = param(1, integer=True, ge=1, le=10000)
    none_heights_ft: tuple[float, ...] = param((), ge=50.0, le=20000.0, each=True)
    none_manoeuvres: tuple[str, ...] = param(
        NONE_MANOEUVRE_MIX, choices=tuple(NONE_MANOEUVRES), each=True
    )
    none_spacing_m: float = param(7919.0, ge=0.0, le=20000.0)
    camera: CameraParams = CameraParams()
    ownship: OwnshipParams = OwnshipParams()
    intruder: IntruderParams = IntruderParams()
    encounter: EncounterGeometryParams = EncounterGeometryParams()
    quick: QuickParams = QuickParams()
    world: WorldParams = WorldParams()
    sensor: SensorParams = SensorParams()
    daa: DaaGridParams = DaaGridParams()
    camera_profile: str = param("", choices=("", *CAMERA_PROFILES))
    attitude_jitter: JitterParams = field(default_factory=JitterParams)
    gyro: GyroParams = field(default_factory=GyroParams)

    def __post_init__(self) -> None:
        validate(self, self._checks())

    def _checks(self) -> Iterator[tuple[str, bool, str]]:
        # A generator: the rules below read fields the per-field constraints checked.
        yield from _non_empty(self, "environments", "clouds", "scenarios", "altitudes")
        yield from _non_empty(self, "none_manoeuvres")
        yield from _distinct(self, "environments", "clouds", "scenarios", "altitudes")
        yield from _distinct(self, "ownship_speeds_kt", "none_heights_ft")
        daa = self.encounters == "daa"
        yield (
            "scenarios",
            daa or not set(self.scenarios) & set(DAA_SCENARIOS),
            f"of the paper kinds ({', '.join(SCENARIOS)}); the detect-and-avoid kinds "
            f'({", ".join(DAA_SCENARIOS)}) need encounters = "daa"',
        )
        yield (
            "ownship_speeds_kt",
            daa or not self.ownship_speeds_kt,
            'empty unless encounters = "daa" (the paper grid has the one ownship.speed_kt)',
        )
        yield "none_flights", daa or self.none_flights == 1, '1 unless encounters = "daa"'
        yield "none_heights_ft", daa or not self.none_heights_ft, 'empty unless encounters = "daa"'
        exposure_s = PROFILES[self.camera_profile].exposure_s if self.camera_profile else 0.0
        nyquist = self.camera.fps / 2
        jitter = self.attitude_jitter
        yield (
            "attitude_jitter.vibration_hz",
            jitter.vibration_deg_rms == 0 or jitter.vibration_hz <= nyquist or exposure_s > 0,
            f"in [0.1, {nyquist:g}] Hz, below the Nyquist frequency of camera.fps "
            f"{self.camera.fps:g} frames/s, without exposure smearing (or choose a "
            "camera_profile with an exposure time > 0)",
        )
        # (In the daa grid the dataset leaves out a close-in faster than the ownship.)
        yield (
            "intruder.overtaken_speed_kt",
            daa or self.intruder.overtaken_speed_kt < self.ownship.speed_kt,
            f"below ownship.speed_kt ({self.ownship.speed_kt:g}) for the ownship to overtake",
        )
        yield (
            "intruder.overtaking_speed_kt",
            self.intruder.overtaking_speed_kt > self.ownship.speed_kt,
            f"above ownship.speed_kt ({self.ownship.speed_kt:g}) for the intruder to overtake",
        )
        own_height = max((self.ownship.height_ft, *self.none_heights_ft)) * FT
        offset = self.intruder.altitude_offset_ft * FT
        band = self.world.clouds.scattered_band_m
        radius = self.world.clouds.scattered_radius_m[1]
        lowest = own_height + max(offset, band[1] + radius) + 10
        # The renderer composites the layer behind everything near the flight
        # level; that is exact only while the layer lies above all of it.
        yield (
            "world.clouds.layer_height_m",
            self.world.clouds.layer_height_m > lowest,
            f"above the ownship, the intruder and the scattered clouds (> {lowest:.0f} m)",
        )
