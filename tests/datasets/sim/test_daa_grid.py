"""The detect-and-avoid encounter grid: start rule, constant bearing, the
geometric earliest warning against closed forms, and the paper grid unchanged."""

import hashlib
import math

import numpy as np
import pytest

from datasets.sim.dataset import SimDataset
from datasets.sim.encounter import (
    apparent_size_px,
    collision_bearing_deg,
    earliest_visible_s,
    focal_px,
    make_daa_encounter,
    make_encounter,
)
from datasets.sim.params import KT, DaaGridParams, OwnshipParams, SimParams

DAA = SimParams(encounters="daa")


def _digest(df):
    out = df.copy()
    for c in out.columns:
        if out[c].dtype.kind == "f":
            out[c] = np.round(out[c].to_numpy(), 6)
    return hashlib.sha256(out.to_csv(index=False).encode()).hexdigest()[:16]


# Digests of the truth and frame truth of paper-grid sequences, computed with the
# code before the DAA grid was added (commit 96fa180): the paper grid must not move.
PAPER_TRUTH = {
    ("paper", "ocean-clear-head-on-same"): (404, "08140dd870d3a87d", "8803d1aae6f42ca8"),
    ("paper", "mountains-clouds-crossing-lower"): (202, "63f7d9533a471b53", "032390ee53536a7a"),
    ("paper", "ocean-clouds-close-in-higher"): (183, "cee332e4239bda75", "cf332135fcbcd842"),
    ("paper", "mountains-clear-none"): (202, "3271358f27fd7fd2", "1dbf5417378a2816"),
    ("quick", "ocean-clear-head-on-same"): (50, "93e0c3875d97a000", "96077185c3d0dd5c"),
    ("quick", "mountains-clouds-crossing-lower"): (50, "0ca8232ee3fbc388", "3f78398e0dab6b2e"),
}


@pytest.mark.parametrize("profile", ["paper", "quick"])
def test_paper_grid_truth_is_unchanged(profile):
    seqs = {s.id: s for s in SimDataset(SimParams(profile=profile, include_none=True)).sequences()}
    assert len(seqs) == 40
    for (prof, sid), (n, truth, frame_truth) in PAPER_TRUTH.items():
        if prof != profile:
            continue
        s = seqs[sid]
        assert s.n_frames == n
        assert _digest(s.truth()) == truth
        assert _digest(s.frame_truth()) == frame_truth
        assert "grid" not in s.meta


def test_head_on_start_rule_and_warning_closed_form():
    enc = make_daa_encounter("head-on", "same", DAA)
    fx, _, _ = focal_px(DAA)
    closure = (DAA.ownship.speed_kt + DAA.intruder.speed_kt) * KT
    tau_2px = fx * DAA.intruder.wingspan_m / 2.0 / closure
    assert enc.t_cpa == pytest.approx(min(45.0, tau_2px), abs=1e-9)
    assert float(apparent_size_px(enc, 0.0, DAA)) == pytest.approx(2.0, rel=1e-9)
    assert enc.collision and enc.cpa_m == pytest.approx(0.0, abs=1e-9)
    # At 2 px it is long past 1 px and dead ahead: detection possible from t = 0,
    # so the largest possible warning is the whole t_cpa.
    assert earliest_visible_s(enc, DAA, 0.0, 0.0, enc.duration_s) == 0.0


def test_slow_closure_is_capped_at_max_lead():
    enc = make_daa_encounter("close-in", "same", DAA)
    assert enc.t_cpa == pytest.approx(DAA.daa.max_lead_s)
    assert float(apparent_size_px(enc, 0.0, DAA)) > 2.0


def test_paper_crossing_earliest_visible_closed_form():
    # The paper's crossing (not a collision course): the intruder enters the
    # camera's horizontal field where tan(hfov/2) (x_c - v_own t) = v (t_c - t).
    p = SimParams()
    enc = make_encounter("crossing", "same", p)
    v, v_own = p.intruder.speed_kt * KT, p.ownship.speed_kt * KT
    t_c = p.encounter.crossing_at_s
    x_c = v_own * t_c + p.encounter.crossing_ahead_m
    tan_h = math.tan(math.radians(p.camera.hfov_deg) / 2)
    t_enter = (v * t_c - tan_h * x_c) / (v - tan_h * v_own)
    seen = earliest_visible_s(enc, p, 0.0, 0.0, enc.duration_s)
    assert seen == pytest.approx(t_enter, abs=2e-3)
    assert float(apparent_size_px(enc, seen, p)) > 1.0


def test_head_on_visible_size_closed_form():
    # The paper head-on starts at 3000 m, where the intruder is 2.5 px wide: with
    # 4 px asked for, the size is the limit, reached at range f b / 4.
    p = SimParams(daa=DaaGridParams(visible_size_px=4.0))
    enc = make_encounter("head-on", "same", p)
    fx, _, _ = focal_px(p)
    closure = 2 * p.ownship.speed_kt * KT
    t_4px = (p.encounter.head_on_range_m - fx * p.intruder.wingspan_m / 4.0) / closure
    assert earliest_visible_s(enc, p, 0.0, 0.0, enc.duration_s) == pytest.approx(t_4px, abs=2e-3)


@pytest.mark.parametrize("kind", ["crossing", "converging-45", "converging-135", "climbing"])
def test_collision_courses_keep_a_constant_bearing(kind):
    enc = make_daa_encounter(kind, "same", DAA)
    t = np.linspace(0.0, enc.duration_s * 0.99, 50)
    azimuth, elevation = enc.bearing(t)
    assert np.ptp(azimuth) < 1e-9 and np.ptp(elevation) < 1e-9
    assert math.degrees(azimuth[0]) == pytest.approx(collision_bearing_deg(kind, DAA))


def test_crossing_bearing_equal_speeds_is_45_degrees_right():
    assert collision_bearing_deg("crossing", DAA) == pytest.approx(-45.0)


def test_grid_leaves_out_what_a_forward_camera_cannot_see():
    p = SimParams(
        encounters="daa",
        environments=("ocean",),
        clouds=("no",),
        scenarios=("head-on", "close-in", "converging-45"),
        altitudes=("same",),
        ownship_speeds_kt=(108.0, 38.9),
    )
    ids = [s.id for s in SimDataset(p).sequences()]
    assert ids == [
        "ocean-clear-head-on-same-108kt",
        "ocean-clear-close-in-same-108kt",
        "ocean-clear-converging-45-same-108kt",
        "ocean-clear-head-on-same-38.9kt",
    ]
    slow = SimParams(encounters="daa", ownship=OwnshipParams(speed_kt=38.9))
    with pytest.raises(ValueError, match="never overtaken"):
        make_daa_encounter("close-in", "same", slow)


def test_aimed_camera_sees_the_intruder_in_the_middle():
    p = SimParams(
        profile="quick",
        encounters="daa",
        environments=("ocean",),
        clouds=("no",),
        scenarios=("crossing",),
        altitudes=("same",),
    )
    (s,) = SimDataset(p).sequences()
    truth = s.truth()
    cx = ((truth["x0"] + truth["x1"]) / 2).to_numpy()
    # Constant bearing: the box stays in the middle until the airframe fills the view.
    assert np.abs(cx[:30] - 160).max() < 2.0
    assert float(s.meta["camera_yaw_deg"]) == pytest.approx(-45.0)
    # The quick window is the last 50 frames: 12.5 s of warning is impossible.
    assert float(s.meta["max_warning_s"]) < 12.5


def test_intruder_free_flights():
    p = SimParams(
        encounters="daa",
        environments=("ocean",),
        clouds=("no",),
        scenarios=("head-on",),
        altitudes=("same",),
        include_none=True,
        none_flights=4,
        ownship_speeds_kt=(108.0, 38.9),
        none_heights_ft=(700.0, 1500.0),
    )
    nones = [s for s in SimDataset(p).sequences() if s.scenario == "none"]
    assert [s.id for s in nones] == [f"ocean-clear-none-{i:02d}" for i in range(4)]
    assert [s.meta["ownship_speed_kt"] for s in nones] == ["108", "38.9", "108", "38.9"]
    assert [s.meta["ownship_height_ft"] for s in nones] == ["700", "700", "1500", "1500"]
    starts = [s.encounter.ownship.start[0] for s in nones]
    assert starts == [0.0, 7919.0, 15838.0, 3757.0]
    assert all(len(s.truth()) == 0 for s in nones)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        (
            {"scenarios": ("climbing",)},
            r"^SimParams\.scenarios: must be of the paper kinds .*need encounters = \"daa\", "
            r"got \('climbing',\)$",
        ),
        (
            {"ownship_speeds_kt": (40.0,)},
            r"^SimParams\.ownship_speeds_kt: must be empty unless .*got \(40\.0,\)$",
        ),
        ({"none_flights": 3}, r"^SimParams\.none_flights: must be 1 unless .*, got 3$"),
        (
            {"encounters": "airprox"},
            r"^SimParams\.encounters: must be one of 'paper', 'daa', got 'airprox'$",
        ),
        (
            {"encounters": "daa", "ownship_speeds_kt": (40.0, 40.0)},
            r"^SimParams\.ownship_speeds_kt: must be free of repeated values, "
            r"got \(40\.0, 40\.0\)$",
        ),
    ],
)
def test_bad_grid_parameters(overrides, match):
    with pytest.raises(ValueError, match=match):
        SimParams(**overrides)
