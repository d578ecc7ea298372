"""The detect-and-avoid part of a report: tables and figures of `metrics.daa`.

Hooked into `reports.build.write_report`, from the tables
`experiments.scoring.score` computed (`reports.results.Scored.daa`); it adds
nothing unless the experiment's ``[metrics.daa]`` table has ``enabled = true``. Every table header
states the matched false-alarm rate, what a false track is and how each
number is defined.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from metrics.daa import DaaTables
from reports.figures import PAGE, Palette, binned, colours
from reports.results import Results
from reports.table_files import Table


def _threshold_text(values: pd.Series) -> pd.Series:
    """``all kept``, ``none kept``, ``>= t``, or ``> p`` for a threshold just above
    a peak score ``p`` (`metrics.operating_point` puts it at ``nextafter(p)``)."""

    def text(v: float) -> str:
        if v == -math.inf:
            return "all kept"
        if v == math.inf:
            return "none kept"
        below = float(np.nextafter(v, -math.inf))
        if len(repr(below)) < len(repr(v)):
            return f"> {below:.6g}"
        return f">= {v:.6g}"

    return values.map(text)


def _hours(values: pd.Series) -> pd.Series:
    # Short intruder-free sets are minutes long: 2 decimals of an hour would read 0.00.
    return values.map(lambda v: f"{v:.4g}")


def tables(results: Results, daa: DaaTables | None) -> list[Table]:
    """The DAA tables (empty without DAA results)."""
    if daa is None:
        return []
    opt = results.options
    target = opt.daa.target_false_alarms_per_hour
    track_rule = opt.daa.tracks.describe()
    at = (
        f"at each detector's operating point (lowest score threshold with at most {target:g} "
        f"false tracks per hour on the intruder-free footage; {track_rule})"
    )
    out = []
    points = daa.points.assign(
        threshold=_threshold_text(daa.points["threshold"]), hours=_hours(daa.points["hours"])
    )
    out.append(
        Table(
            "daa/operating_points",
            f"Operating points at a matched false-track rate of {target:g} per hour, chosen from "
            f"the stored detections and scores ({track_rule}; keep detections with score >= "
            f"threshold); false tracks per hour with a {opt.daa.confidence:.0%} Garwood "
            "interval. A detector with one distinct score has one operating point.",
            points,
        )
    )
    fa = daa.false_alarms.drop(
        columns=[c for c in daa.false_alarms.columns if c.endswith(("_ci_low", "_ci_high"))]
    ).assign(hours=_hours(daa.false_alarms["hours"]))
    out.append(
        Table(
            "daa/false_alarms",
            f"False alarms on the intruder-free footage ({track_rule}), with every stored "
            "detection and at the operating point; 'reads' gives the rate with its "
            f"{opt.daa.confidence:.0%} Garwood interval (0 in h hours reads as < upper bound).",
            fa,
        )
    )
    enc = opt.encounter
    if len(daa.summary):
        out.append(
            Table(
                "daa/summary",
                f"Encounters {at}: how many allowed {enc.reaction_time_s:g} s of warning "
                "geometrically (the target in view and >= 1 px at least that long before closest "
                f"approach), first stable detection ({enc.m} hits in {enc.n} frames), detected "
                f"with >= {enc.reaction_time_s:g} s warning counted only over the possible ones, "
                "censored (detected at the first possible frame of a target already in view at "
                "the clip's start: the true warning could be longer), median warning and "
                "first-detection range; stable_early_rate = first stable detection at >= "
                f"{enc.edr_range_m:g} m or within {enc.edr_within_s:g} s of appearing (not the "
                "AOT EDR).",
                daa.summary.assign(threshold=_threshold_text(daa.summary["threshold"])),
                fraction_columns=frozenset({"stable_early_rate"}),
            )
        )
        cols = [
            "detector", "sequence", "target", "detected", "detect_t", "detect_range_m",
            "warning_s", "max_warning_s", "possible", "censored", "in_time_possible",
        ]  # fmt: skip
        out.append(
            Table(
                "daa/encounters",
                f"Every encounter {at}: first stable detection, its range and warning, the "
                "largest geometrically possible warning, and the possible / censored / in-time "
                "flags of daa/summary.",
                daa.encounters[cols],
            )
        )
        out.append(
            Table(
                "daa/aot_edr",
                f"AOT encounter detection rate {at}, with the challenge's published constants: "
                "encounters within 700 m, valid when closer than 330 m and >= 30 frames, "
                "detected when a 30-frame window is at least half hit, at >= 300 m or within "
                "3 s of the encounter's start; split by the intruder's side of the sea-level "
                "horizon at 500 m. aot_edr: any detection counts; aot_edr_ranked: the ranking "
                "variant, one track id in >= 15 of the 30 frames (needs track ids).",
                daa.aot_edr,
                fraction_columns=frozenset({"aot_edr", "aot_edr_ranked"}),
            )
        )
    if len(daa.pd_range):
        out.append(
            Table(
                "daa/detection_probability_range",
                f"Detection probability by range {at} (fraction of target-frames hit, "
                f"{enc.confidence:.0%} Wilson intervals).",
                daa.pd_range,
                fraction_columns=frozenset({"pd", "ci_low", "ci_high"}),
            )
        )
    if len(daa.soc):
        out.append(
            Table(
                "daa/soc",
                "System operating characteristic: AOT EDR (any detection), stable-early rate, "
                "detections in time and median warning against false tracks per hour "
                f"({track_rule}) over score thresholds at the steps of the false-track curve; "
                "'operating' marks "
                f"the point at {target:g}/h. A detector with one distinct score has one point "
                "besides 'none kept'.",
                daa.soc.assign(threshold=_threshold_text(daa.soc["threshold"])),
                fraction_columns=frozenset({"aot_edr", "stable_early_rate"}),
            )
        )
    return out


def soc_figure(
    soc: pd.DataFrame,
    hours: dict[str, float],
    target: float,
    reaction_time_s: float,
    palette: Palette | None = None,
) -> Figure:
    """Encounter detection rate and median warning against false tracks per hour.

    ``target`` (false tracks per hour) and ``reaction_time_s`` (the warning a pilot
    needs) are drawn as lines; both come from the experiment's config.

    Zero false tracks cannot sit on a log axis: such points are drawn at half of
    one track in the detector's footage (``0.5 / hours``) with an open marker.
    """
    fig = Figure(figsize=PAGE)
    ax_edr, ax_warn = fig.subplots(1, 2)
    palette = palette or colours(soc["detector"].unique())
    for name, g in soc.groupby("detector", sort=True):
        g = g.sort_values("false_tracks_per_hour")
        floor = 0.5 / hours[name]
        x = np.maximum(g["false_tracks_per_hour"].to_numpy(float), floor)
        zero = g["false_tracks"].to_numpy() == 0
        one = g["distinct_scores"].iloc[0] <= 1
        label = f"{name}{' (one point: no useful scores)' if one else ''}"
        for ax, y in ((ax_edr, 100 * g["aot_edr"]), (ax_warn, g["median_warning_s"])):
            ax.plot(x, y, "-", color=palette[name], label=label)
            ax.plot(x[~zero], y[~zero], "o", color=palette[name])
            ax.plot(x[zero], y[zero], "o", mfc="none", color=palette[name])
            op = g["operating"].to_numpy(bool)
            ax.plot(x[op], y[op], "*", ms=14, color=palette[name])
    for ax in (ax_edr, ax_warn):
        ax.set_xscale("log")
        ax.axvline(target, color="grey", ls="--", lw=1)
        ax.set_xlabel("false tracks per hour (log scale)")
    ax_warn.axhline(reaction_time_s, color="red", ls=":", lw=1)
    ax_edr.set_ylabel("AOT encounter detection rate (%)")
    ax_warn.set_ylabel("median warning time (s)")
    ax_edr.set_title("Encounter detection rate")
    ax_warn.set_title(f"Median warning (red: {reaction_time_s:g} s pilot reaction time)")
    ax_edr.legend(fontsize=7)
    fig.suptitle(
        f"System operating characteristic (star: operating point at {target:g}/h, dashed; "
        "open markers: 0 false tracks, drawn at 0.5 / hours of footage)"
    )
    return fig


def figures(
    daa: DaaTables | None,
    reaction_time_s: float,
    target: float | None = None,
    palette: Palette | None = None,
) -> list[tuple[str, Figure]]:
    """The DAA figures, named: the SOC, and detection probability by range at the
    operating point. ``reaction_time_s``: the config's ``[metrics.encounter]``
    reaction time, drawn on the warning-time panel; ``palette``: the report's
    detector colours (`reports.figures.colours`)."""
    if daa is None or not len(daa.soc):
        return []
    hours = daa.false_alarms.set_index("detector")["hours"].to_dict()
    if target is None:
        target = float(daa.points["target_per_hour"].iloc[0])
    out = [("daa_soc", soc_figure(daa.soc, hours, target, reaction_time_s, palette))]
    if len(daa.pd_range) and daa.pd_range["targets"].sum() > 0:
        title = f"Detection probability by range at the operating point ({target:g} false tracks/h)"
        out.append(
            (
                "daa_detection_probability_range",
                binned(
                    daa.pd_range,
                    "bin",
                    "pd",
                    title,
                    "range to the target (m)",
                    "detection probability (%)",
                    palette,
                ),
            )
        )
    return out
