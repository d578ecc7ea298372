"""Build the report of an experiment: its tables, its figures and the PDF.

From `reports.results.Results` only (stored results; nothing is run):

- ``comparison``: every detector side by side (paper protocol scores, false alarms
  per hour, encounter detection, warning time, speed);
- per detector, the paper's Tables 1-6 layouts (on the simulator's grid) or its
  scores grouped by the dataset's group columns (real footage);
- the paper's published numbers beside ours, for the paper's own detector
  (``of-foe-dbscan`` against Tables 1-6) and for ``pf-saa`` (against Table 7 and
  A1-A5);
- encounter tables (first stable detection, its range, the warning time against
  the 12.5 s pilot reaction time), detection probability against range and
  apparent size, false alarms per hour, AOT challenge metrics where ranges are
  known, precision-recall sweeps, and timing;
- figures of the same, and example frames with truth and detections drawn.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from metrics import aot
from metrics import tables as paper
from metrics.counting import count_matches
from metrics.curves import default_thresholds, pr_curve
from metrics.encounters import (
    detection_probability,
    encounter_detection_rate,
    false_alarms_per_hour,
    first_detections,
)
from metrics.matching import match
from metrics.protocol import grouped
from reports import figures
from reports.pdf import table_pages, text_page, write_pdf
from reports.results import Results
from reports.tables import Table, write_tables

#: Our detectors that re-implement a published one: name -> published detector id.
PUBLISHED_COUNTERPARTS: dict[str, str] = {"of-foe-dbscan": "vera2024", "pf-saa": "ref54"}
LAYOUT_TITLES: dict[str, str] = {
    "1": "environment x scenario x altitude",
    "2": "by obstacle altitude",
    "3": "by environment and scenario",
    "4": "by terrain, with the total",
    "5": "by environment and cloud cover",
    "6": "by airprox scenario",
}


@dataclass
class Scored:
    """Metrics of every detector, each on the sequences it finished."""

    counts: pd.DataFrame
    first: pd.DataFrame
    pd_range: pd.DataFrame
    pd_size: pd.DataFrame
    false_alarms: pd.DataFrame
    pr: pd.DataFrame
    aot: pd.DataFrame


def score(results: Results) -> Scored:
    """Run the metrics engine over ``results``, one detector at a time."""
    options = results.options
    parts: dict[str, list[pd.DataFrame]] = {k: [] for k in Scored.__dataclass_fields__}
    has_range = bool(np.isfinite(results.truth["range_m"].to_numpy(float)).any())
    for name in results.detector_names:
        frames = results.scored_frames(name)
        sequences = set(frames["sequence"])
        truth = results.truth[results.truth["sequence"].isin(sequences)]
        dets = results.detections[results.detections["detector"] == name]
        result = match(truth, dets, frames, options.match, detectors=[name])
        parts["counts"].append(count_matches(result))
        # The encounter (DAA) metrics count every target, also under the paper's
        # counting convention (min_target_px), which excuses distant ones.
        daa = result
        if options.match.min_target_px > 0:
            every = replace(options.match, min_target_px=0.0)
            daa = match(truth, dets, frames, every, detectors=[name])
        parts["first"].append(first_detections(daa, options.encounter))
        parts["pd_range"].append(detection_probability(daa, "range", params=options.encounter))
        parts["pd_size"].append(detection_probability(daa, "size", params=options.encounter))
        parts["false_alarms"].append(false_alarms_per_hour(daa))
        thresholds = default_thresholds(dets["score"].to_numpy(float), options.pr_points)
        parts["pr"].append(
            pr_curve(truth, dets, frames, options.match, thresholds=thresholds, detectors=[name])
        )
        if has_range:
            # Most detectors report no track ids, so the encounter counts as detected
            # by any detections (same_track=False), not by one track.
            params = aot.AotParams(same_track=False)
            parts["aot"].append(aot.scores(truth, dets, frames, params, detectors=[name]))
    return Scored(**{k: pd.concat(v) if v else pd.DataFrame() for k, v in parts.items()})


def _rule(results: Results) -> str:
    return results.options.match.describe()


def comparison_table(results: Results, scored: Scored) -> Table:
    """Every detector side by side."""
    comp = paper.comparison(scored.counts, results.detector_names)
    comp["sequences"] = [len(results.finished[d]) for d in comp.index]
    fa = scored.false_alarms.set_index("detector")["per_hour"]
    comp["false_alarms_per_hour"] = fa.reindex(comp.index)
    if len(scored.first):
        edr = encounter_detection_rate(scored.first, results.options.encounter)["edr"]
        comp["edr"] = edr.reindex(comp.index)
        warn = scored.first.groupby("detector")["warning_s"].median()
        comp["median_warning_s"] = warn.reindex(comp.index)
    return Table(
        "comparison",
        "All detectors side by side: the paper's protocol (Eqs. 5-8, counts pooled over "
        "every finished sequence), false alarms per hour, encounter detection rate (EDR) "
        f"and median warning time (speed: see the timing table). Matching: {_rule(results)}.",
        comp,
    )


def timing_frame(results: Results) -> pd.DataFrame:
    """Per detector: frames timed, mean/median/95th percentile ms per frame, frames/s."""
    rows = []
    for name in results.detector_names:
        seconds = results.timings.loc[results.timings["detector"] == name, "seconds"]
        seconds = seconds.to_numpy(float)
        mean = float(seconds.mean()) if len(seconds) else np.nan
        rows.append(
            {
                "detector": name,
                "frames": len(seconds),
                "ms_per_frame": 1e3 * mean,
                "median_ms": 1e3 * float(np.median(seconds)) if len(seconds) else np.nan,
                "p95_ms": 1e3 * float(np.percentile(seconds, 95)) if len(seconds) else np.nan,
                "frames_per_s": 1.0 / mean if mean > 0 else np.nan,
            }
        )
    return pd.DataFrame(
        rows, columns=["detector", "frames", "ms_per_frame", "median_ms", "p95_ms", "frames_per_s"]
    )


def detector_tables(results: Results, scored: Scored) -> list[Table]:
    """The paper's layouts (simulator grid) or group tables (other data) per detector."""
    out = []
    for name in results.detector_names:
        if results.is_paper_grid():
            for layout in paper.LAYOUTS:
                frame = paper.paper_table(
                    layout, scored.counts, results.meta, name, with_counts=True
                )
                out.append(
                    Table(
                        f"{name}/table{layout}",
                        f"{name}: scores {LAYOUT_TITLES[layout]} (the layout of the paper's "
                        f"Table {layout}). Matching: {_rule(results)}.",
                        frame,
                    )
                )
        else:
            for column in results.group_columns:
                frame = grouped(
                    scored.counts[scored.counts["detector"] == name], results.meta, [column]
                ).droplevel("detector")
                out.append(
                    Table(
                        f"{name}/by_{column}",
                        f"{name}: scores by {column} (counts pooled). Matching: {_rule(results)}.",
                        frame,
                    )
                )
    return out


def published_tables(results: Results, scored: Scored) -> list[Table]:
    """Published numbers beside ours, for our re-implementations of published detectors."""
    if not results.is_paper_grid():
        return []
    out = []
    for name, published in PUBLISHED_COUNTERPARTS.items():
        if name not in results.detector_names:
            continue
        for layout, table_id in paper.PUBLISHED_IDS[published].items():
            ours = paper.paper_table(layout, scored.counts, results.meta, name)
            frame = paper.published_vs_reproduced(table_id, ours, detector=name)
            out.append(
                Table(
                    f"published/{name}-table{table_id}",
                    f"The paper's Table {table_id} ({published}) beside {name} on our simulator, "
                    "in percent; difference = ours - published, percentage points. "
                    f"Matching: {_rule(results)}.",
                    frame,
                    fraction_columns=frozenset(),
                )
            )
    return out


def encounter_tables(results: Results, scored: Scored) -> list[Table]:
    """First stable detections, their summary, detection probability and false alarms."""
    options = results.options.encounter
    tables = []
    if len(scored.first):
        first = scored.first[
            [
                "detector",
                "sequence",
                "target",
                "collision",
                "detected",
                "detect_t",
                "detect_range_m",
                "detect_size_px",
                "warning_s",
                "in_time",
                "latency_s",
                "min_range_m",
            ]
        ].reset_index(drop=True)
        tables.append(
            Table(
                "encounters",
                f"First stable detection ({options.m} hits in {options.n} frames) of every target: "
                "time, range and apparent size at that moment, and the warning time (time to "
                f"closest approach left), in time if >= {options.reaction_time_s:g} s.",
                first,
            )
        )
        summary = first.groupby("detector").agg(
            encounters=("target", "size"),
            detected=("detected", "sum"),
            in_time=("in_time", lambda s: int(s.fillna(False).astype(bool).sum())),
            median_warning_s=("warning_s", "median"),
            median_detect_range_m=("detect_range_m", "median"),
        )
        edr = encounter_detection_rate(scored.first, options)
        summary["edr"] = edr["edr"].reindex(summary.index)
        tables.append(
            Table(
                "encounter_summary",
                f"Per detector: encounters, stably detected, detected with at least "
                f"{options.reaction_time_s:g} s warning, median warning time and first-detection "
                "range, and the AOT-style encounter detection rate (detected at >= "
                f"{options.edr_range_m:g} m or within {options.edr_within_s:g} s).",
                summary,
            )
        )
    for by, frame, unit in (
        ("range", scored.pd_range, "metres"),
        ("size", scored.pd_size, "pixels, longer side"),
    ):
        if len(frame) and frame["targets"].sum() > 0:
            tables.append(
                Table(
                    f"detection_probability_{by}",
                    f"Detection probability (fraction of target-frames hit) by {by} bin "
                    f"({unit}), with {options.confidence:.0%} Wilson intervals.",
                    frame.reset_index(drop=True),
                    fraction_columns=frozenset({"pd", "ci_low", "ci_high"}),
                )
            )
    tables.append(
        Table(
            "false_alarms",
            "False positives of the paper's protocol per hour of processed footage.",
            scored.false_alarms.reset_index(drop=True),
        )
    )
    if len(scored.aot):
        tables.append(
            Table(
                "aot_scores",
                "Airborne Object Tracking challenge metrics (encounters within 700 m, EDR, HFAR, "
                "FPPI, AFDR); an encounter counts as detected by any detections, not one track.",
                scored.aot,
                fraction_columns=frozenset({"edr", "afdr"}),
            )
        )
    return tables


def all_tables(results: Results, scored: Scored) -> list[Table]:
    """Every table of the report, in the order the PDF shows them."""
    tables = [comparison_table(results, scored)]
    tables += detector_tables(results, scored)
    tables += published_tables(results, scored)
    tables += encounter_tables(results, scored)
    tables.append(
        Table(
            "pr_curves",
            "Precision and recall at score thresholds (detections with score >= threshold).",
            scored.pr.reset_index(drop=True),
        )
    )
    tables.append(
        Table(
            "timing",
            "Processing time per frame of each detector, as measured by the runner "
            "(one core per worker).",
            timing_frame(results),
        )
    )
    return tables


def all_figures(results: Results, scored: Scored) -> list[tuple[str, Figure]]:
    """Every figure of the report, named (the names are the PNG file stems)."""
    out: list[tuple[str, Figure]] = []
    if len(scored.counts):
        if results.is_paper_grid():
            for layout, column, title in (
                ("5", "env", "environment"),
                ("6", "scenario", "airprox scenario"),
            ):
                rows = []
                for name in results.detector_names:
                    frame = paper.paper_table(layout, scored.counts, results.meta, name)
                    for label, f_score in frame["F-Score"].items():
                        rows.append({"detector": name, column: label, "f_score": f_score})
                out.append(
                    (
                        f"f_score_by_{column}",
                        figures.grouped_bars(
                            pd.DataFrame(rows),
                            column,
                            "f_score",
                            f"F-score by {title}",
                            "F-score (%)",
                        ),
                    )
                )
        else:
            for column in results.group_columns[:1]:
                frame = grouped(scored.counts, results.meta, [column]).reset_index()
                out.append(
                    (
                        f"f_score_by_{column}",
                        figures.grouped_bars(
                            frame, column, "f_score", f"F-score by {column}", "F-score (%)"
                        ),
                    )
                )
    for by, frame, label in (
        ("range", scored.pd_range, "range to the target (m)"),
        ("size", scored.pd_size, "apparent size, longer side (px)"),
    ):
        if len(frame) and frame["targets"].sum() > 0:
            out.append(
                (
                    f"detection_probability_{by}",
                    figures.binned(
                        frame,
                        "bin",
                        "pd",
                        f"Detection probability by {by}",
                        label,
                        "detection probability (%)",
                    ),
                )
            )
    if len(scored.first) and np.isfinite(scored.first["warning_s"].to_numpy(float)).any():
        out.append(("warning_times", figures.warning_times(scored.first)))
    if len(scored.pr):
        out.append(("precision_recall", figures.precision_recall(scored.pr)))
    examples = example_panels(results)
    if examples:
        out.append(
            ("examples", figures.example_frames(examples, figures.colours(results.detector_names)))
        )
    return out


def example_panels(results: Results) -> list[tuple]:
    """One example frame per environment (simulator; a head-on sequence where there
    is one) or per value of the first group column (other datasets)."""
    if results.is_paper_grid():
        keys = [
            paper.environment_label(r.environment, r.clouds)
            for r in results.meta.itertuples(index=False)
        ]
        preferred = (results.meta["scenario"] == "head-on").to_numpy()
    else:
        column = results.group_columns[0] if results.group_columns else "sequence"
        keys = results.meta[column].astype(str).tolist()
        preferred = np.zeros(len(keys), dtype=bool)
    chosen: dict[str, str] = {}
    order = np.lexsort((results.meta["sequence"].to_numpy(str), ~preferred))
    for i in order:
        seq = str(results.meta["sequence"].iloc[i])
        if seq in results.examples:
            chosen.setdefault(keys[i], seq)
    panels = []
    for key, seq in sorted(chosen.items()):
        frame_index, path = results.examples[seq]
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            continue
        truth = results.truth[
            (results.truth["sequence"] == seq) & (results.truth["frame"] == frame_index)
        ]
        dets = results.detections[
            (results.detections["sequence"] == seq) & (results.detections["frame"] == frame_index)
        ]
        panels.append((f"{key}: {seq}, frame {frame_index}", image, truth, dets))
    return panels


def summary_lines(results: Results, scored: Scored) -> list[str]:
    """The text of the report's first page."""
    info = results.info
    lines = [
        f"experiment   {results.name}",
        f"dataset      {results.dataset}: {len(results.meta)} sequences, "
        f"{len(results.frames)} frames stored",
        f"code         {info.get('code_version', '?')}    seed {info.get('seed', '?')}",
        f"matching     {_rule(results)}",
        "",
        "detectors (source, parameters hash, sequences finished):",
    ]
    for name, entry in sorted(results.detectors.items()):
        lines.append(
            f"  {name:<22} {entry.get('source', '?'):<18} "
            f"{entry.get('params_hash', '?')}  {len(results.finished.get(name, []))}"
            f"/{len(results.meta)}"
        )
    if len(scored.counts):
        lines += ["", "comparison (paper protocol, counts pooled over finished sequences):"]
        comp = paper.comparison(scored.counts, results.detector_names)
        lines.append(
            f"  {'detector':<22} {'precision':>9} {'recall':>9} {'accuracy':>9} {'F-score':>9}"
        )
        for name, row in comp.iterrows():
            cells = " ".join(_pct(row[c]) for c in ("precision", "recall", "accuracy", "f_score"))
            lines.append(f"  {name:<22} {cells}")
    if results.failures:
        lines += ["", f"failures ({len(results.failures)}; tracebacks in manifest.json):"]
        lines += [
            f"  {k}: {v.splitlines()[0] if v else ''}"[:150]
            for k, v in sorted(results.failures.items())
        ]
    n_warn = sum(len(v) for v in results.warnings.values())
    if n_warn:
        lines += ["", f"data warnings: {n_warn} (listed in manifest.json)"]
    return lines


def _pct(value: float) -> str:
    return f"{100 * value:8.2f}%" if np.isfinite(value) else f"{'-':>9}"


def write_report(results: Results, root: Path, pdf: bool = True) -> list[Path]:
    """Write tables (CSV, Markdown, LaTeX), figure PNGs and ``report.pdf`` under ``root``."""
    scored = score(results)
    tables = all_tables(results, scored)
    written = write_tables(tables, root / "tables")
    if pdf:
        named = all_figures(results, scored)
        written += _write_pngs(named, root / "figures")
        pages = [text_page(f"airprox report: {results.name}", summary_lines(results, scored))]
        pages += [fig for _, fig in named]
        for table in tables:
            if table.name != "pr_curves":  # drawn as a figure; the table is in tables/
                pages += table_pages(table)
        write_pdf(root / "report.pdf", pages)
        written.append(root / "report.pdf")
    return written


def _write_pngs(named: Iterable[tuple[str, Figure]], directory: Path) -> list[Path]:
    from reports.atomic import atomic_path

    paths = []
    for name, fig in named:
        path = directory / f"{name}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})
        paths.append(path)
    return paths
