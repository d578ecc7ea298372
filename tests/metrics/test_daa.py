"""The DAA evaluation on hand-made tables with known answers."""

import math

import numpy as np
import pandas as pd
import pytest

from metrics.daa import RANKED_NOTE, DaaParams, evaluate, warning_table
from metrics.encounters import EncounterMetricsParams
from metrics.matching import MatchParams, match

FPS = 15.0
N_ENC = 300  # 20 s encounter
N_FREE = 5400  # 0.1 h of intruder-free footage


def tables(track_ids=True):
    k = np.arange(N_ENC)
    rng = 1000 - 900 * k / (N_ENC - 1)
    truth = pd.DataFrame(
        {
            "sequence": "enc",
            "frame": k,
            "t": k / FPS,
            "target": 0,
            "x0": 100.0,
            "y0": 100.0,
            "x1": 110.0,
            "y1": 110.0,
            "range_m": rng,
            "visible": 1.0,
            "ttc_s": 20.0 - k / FPS,
            "collision": True,
        }
    )
    frames = pd.concat(
        [
            pd.DataFrame({"sequence": "enc", "frame": k, "t": k / FPS}),
            pd.DataFrame(
                {"sequence": "free", "frame": np.arange(N_FREE), "t": np.arange(N_FREE) / FPS}
            ),
        ],
        ignore_index=True,
    )
    rows = []
    # Three false tracks on the free footage, peaks 0.9, 0.6, 0.3 (3 frames each).
    for i, peak in enumerate((0.9, 0.6, 0.3)):
        for j in range(3):
            rows.append(("free", 100 * i + j, 300.0 * i, peak - 0.1 * (j != 1), 10 + i))
    # The target: a weak detection (0.5) from frame 0, a strong one (0.95) from 90.
    for f in range(N_ENC):
        rows.append(("enc", f, 100.0, 0.95 if f >= 90 else 0.5, 5))
    d = pd.DataFrame(rows, columns=["sequence", "frame", "x0", "score", "track"])
    dets = pd.DataFrame(
        {
            "detector": "a",
            "sequence": d["sequence"],
            "frame": d["frame"],
            "x0": d["x0"],
            "y0": 100.0,
            "x1": d["x0"] + 10,
            "y1": 110.0,
            "score": d["score"],
            "track": pd.array(d["track"] if track_ids else [None] * len(d), dtype="Int64"),
        }
    )
    meta = pd.DataFrame(
        {
            "sequence": ["enc", "free"],
            "scenario": ["head-on", "none"],
            "max_warning_s": ["20.000", ""],
            "horizon": ["above", ""],
        }
    )
    return truth, dets, frames, meta


def run(track_ids=True, target=10.0):
    truth, dets, frames, meta = tables(track_ids)
    return evaluate(
        truth,
        dets,
        frames,
        meta,
        {"a": ["enc", "free"]},
        MatchParams(),
        EncounterMetricsParams(),
        DaaParams(enabled=True, target_false_alarms_per_hour=target),
    )


def test_operating_point_and_figures_at_it():
    out = run()
    point = out.points.iloc[0]
    # 0.1 h at 10/h: one false track may stay (0.9); the threshold goes just above 0.6.
    assert 0.6 < point["threshold"] < 0.6 + 1e-12
    assert point["false_tracks"] == 1 and point["false_tracks_per_hour"] == pytest.approx(10.0)
    enc = out.encounters.iloc[0]
    # Only the 0.95 detections survive: stable (3 of 5) at frame 92.
    assert enc["detect_frame"] == 92
    assert enc["warning_s"] == pytest.approx(20.0 - 92 / FPS)
    assert bool(enc["possible"]) and not bool(enc["censored"]) and bool(enc["in_time_possible"])
    summary = out.summary.iloc[0]
    assert (summary["encounters"], summary["possible"], summary["in_time_of_possible"]) == (1, 1, 1)
    fa = out.false_alarms.iloc[0]
    assert fa["stored_false_tracks"] == 3 and fa["stored_false_detections"] == 9
    assert fa["operating_false_tracks"] == 1 and fa["operating_false_detections"] == 3
    assert fa["hours"] == pytest.approx(0.1)


def test_aot_edr_split_and_ranked():
    edr = run().aot_edr.set_index("horizon")
    assert edr.loc["above", "encounters"] == 1 and edr.loc["above", "aot_edr"] == 1.0
    assert edr.loc["below", "encounters"] == 0 and math.isnan(edr.loc["below", "aot_edr"])
    assert edr.loc["all", "aot_edr_ranked"] == 1.0
    no_ids = run(track_ids=False).aot_edr.set_index("horizon")
    assert math.isnan(no_ids.loc["all", "aot_edr_ranked"])
    assert no_ids.loc["all", "note"] == RANKED_NOTE
    assert no_ids.loc["all", "aot_edr"] == 1.0


def test_soc_is_monotone_and_has_the_operating_point():
    soc = run().soc
    assert soc["threshold"].is_monotonic_increasing
    assert soc["false_tracks"].is_monotonic_decreasing
    assert soc["threshold"].iloc[0] == -math.inf and soc["false_tracks"].iloc[0] == 3
    assert soc["operating"].sum() == 1
    # Above every peak nothing false is left, and the 0.95 target detections stay.
    top = soc.iloc[-1]
    assert top["false_tracks"] == 0 and top["detected"] == 1


def test_censored_when_detected_at_the_first_possible_frame():
    truth, dets, frames, meta = tables()
    enc = frames["sequence"] == "enc"
    result = match(truth, dets[dets["sequence"] == "enc"], frames[enc])
    first = warning_table(result, meta).iloc[0]
    # Hit from frame 0, where the target already was: stable at its 3rd frame.
    assert first["detect_frame"] == 2 and bool(first["censored"])


def test_impossible_encounter_is_not_counted_in_time():
    truth, dets, frames, meta = tables()
    meta.loc[0, "max_warning_s"] = "10.0"
    enc = frames["sequence"] == "enc"
    result = match(truth, dets[dets["sequence"] == "enc"], frames[enc])
    first = warning_table(result, meta).iloc[0]
    assert not bool(first["possible"]) and bool(first["in_time"])
    assert not bool(first["in_time_possible"])
    # Without the meta value the truth gives it: ttc at the first row >= 1 px (20 s).
    result2 = match(truth, dets[dets["sequence"] == "enc"], frames[enc])
    first2 = warning_table(result2, meta.drop(columns="max_warning_s")).iloc[0]
    assert first2["max_warning_s"] == pytest.approx(20.0)


def test_no_intruder_free_footage_is_an_error():
    truth, dets, frames, meta = tables()
    with pytest.raises(ValueError, match=r"intruder-free footage.*\[metrics.daa\]"):
        evaluate(
            truth,
            dets,
            frames,
            meta,
            {"a": ["enc"]},
            MatchParams(),
            EncounterMetricsParams(),
            DaaParams(enabled=True),
        )


@pytest.mark.parametrize("target", [0.0, -0.5])
def test_target_must_be_positive(target):
    with pytest.raises(
        ValueError,
        match=rf"^DaaParams\.target_false_alarms_per_hour: must be a finite number > 0, "
        rf"got {target}$",
    ):
        DaaParams(target_false_alarms_per_hour=target)
