import pytest

from datasets.registry import create
from datasets.sim import CameraParams, SimParams
from plumbing.params import ParamError, make_params


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"environments": ["desert"]}, r"environments.*'desert'.*valid values: ocean, mountains"),
        ({"scenarios": ["loop"]}, r"scenarios.*'loop'.*head-on, crossing, close-in"),
        ({"altitudes": ["above"]}, r"altitudes.*'above'.*higher, same, lower"),
        ({"clouds": ["maybe"]}, r"clouds.*'maybe'.*no, yes"),
        ({"environments": []}, r"environments.*must not be empty"),
        ({"profile": "fast"}, r"profile.*'fast' is not one of 'paper', 'quick'"),
        ({"ownship": {"speed_kt": -10.0}}, r"ownship.*speed_kt.*> 0"),
        ({"intruder": {"speed_kt": 0.0}}, r"intruder.*speed_kt"),
        ({"camera": {"hfov_deg": 180.0}}, r"hfov_deg.*open interval \(0, 180\)"),
        ({"camera": {"hfov_deg": 0.0}}, r"hfov_deg.*open interval \(0, 180\)"),
        ({"camera": {"width": 0}}, r"camera.*width.*integer in \[16, 8192\]"),
        ({"camera": {"zoom": 2}}, r"unknown parameter 'zoom'; valid names: fps, height, hfov_deg"),
        ({"sensor": {"jpeg_quality": 101}}, r"jpeg_quality.*\[0, 100\]"),
        ({"world": {"terrain": {"detail_texel_m": 3.0}}}, r"detail_texel_m.*power of two"),
        ({"intruder": {"overtaken_speed_kt": 120.0}}, r"overtaken_speed_kt.*below.*ownship"),
        ({"world": {"clouds": {"layer_height_m": 400.0}}}, r"layer_height_m.*above the ownship"),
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
