import pytest

from datasets.registry import create
from datasets.sim import CameraParams, SimParams
from plumbing.params import ParamError, make_params


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (
            {"environments": ["desert"]},
            r"SimParams\.environments: must be .*one of 'ocean', 'mountains', got \('desert',\)",
        ),
        (
            {"scenarios": ["loop"]},
            r"SimParams\.scenarios: must be .*one of 'head-on', 'crossing', .*got \('loop',\)",
        ),
        (
            {"altitudes": ["above"]},
            r"SimParams\.altitudes: must be .*'higher', 'same', 'lower', got \('above',\)",
        ),
        ({"clouds": ["maybe"]}, r"SimParams\.clouds: must be .*'no', 'yes', got \('maybe',\)"),
        ({"environments": []}, r"SimParams\.environments: must be non-empty, got \(\)"),
        ({"clouds": ["no", "no"]}, r"SimParams\.clouds: must be free of repeated values"),
        ({"profile": "fast"}, r"profile.*'fast' is not one of 'paper', 'quick'"),
        (
            {"ownship": {"speed_kt": -10.0}},
            r"dataset 'sim'\.ownship: OwnshipParams\.speed_kt: must be in \[1, 1000\], got -10\.0",
        ),
        ({"intruder": {"speed_kt": 0.0}}, r"IntruderParams\.speed_kt: must be in \[1, 1000\]"),
        (
            {"camera": {"hfov_deg": 180.0}},
            r"CameraParams\.hfov_deg: must be in \(0, 180\), got 180",
        ),
        ({"camera": {"hfov_deg": 0.0}}, r"CameraParams\.hfov_deg: must be in \(0, 180\), got 0\.0"),
        (
            {"camera": {"width": 0}},
            r"camera: CameraParams\.width: must be an integer in \[16, 8192\], got 0",
        ),
        ({"camera": {"zoom": 2}}, r"unknown parameter 'zoom'; valid names: fps, height, hfov_deg"),
        ({"sensor": {"jpeg_quality": 101}}, r"SensorParams\.jpeg_quality: .*\[0, 100\], got 101"),
        (
            {"world": {"terrain": {"detail_texel_m": 3.0}}},
            r"TerrainParams\.detail_texel_m: must be texel_m / 2\^k .*got 3\.0",
        ),
        (
            {"intruder": {"overtaken_speed_kt": 120.0}},
            r"SimParams\.intruder\.overtaken_speed_kt: must be below ownship\.speed_kt \(108\)"
            r".*got 120\.0",
        ),
        (
            {"world": {"clouds": {"layer_height_m": 400.0}}},
            r"SimParams\.world\.clouds\.layer_height_m: must be above the ownship.*got 400\.0",
        ),
        (
            {"world": {"clouds": {"scattered_radius_m": [300.0, 100.0]}}},
            r"CloudParams\.scattered_radius_m: must be \(low, high\), got \(300\.0, 100\.0\)",
        ),
        (
            {"intruder": {"colour": [0.5, 0.5, 1.5]}},
            r"IntruderParams\.colour: must be a tuple whose elements are each in \[0, 1\]",
        ),
    ],
)
def test_bad_parameters_name_the_field_and_the_valid_values(overrides, message):
    with pytest.raises(ParamError, match=message):
        create("sim", **overrides)


def test_defaults_are_the_paper_setup():
    p = SimParams()
    assert (p.ownship.height_ft, p.ownship.speed_kt, p.intruder.speed_kt) == (1000, 108, 108)
    assert (p.intruder.length_m, p.intruder.wingspan_m, p.intruder.altitude_offset_ft) == (
        8.28,
        11.0,
        65.0,
    )
    assert (p.camera.width, p.camera.height, p.camera.hfov_deg, p.camera.fps) == (640, 480, 50, 15)
    assert p.sensor.jitter_deg_rms == 0 and p.sensor.jpeg_quality == 0


def test_nested_overrides_from_a_config_table():
    table = {"camera": {"width": 1280, "height": 720}, "world": {"sea": {"wind_deg": 10}}}
    p = make_params(SimParams, table, "x")
    assert (p.camera.width, p.camera.height, p.world.sea.wind_deg) == (1280, 720, 10.0)
    assert p.camera == CameraParams(width=1280, height=720)
