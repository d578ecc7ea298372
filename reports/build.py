"""Build the report of an experiment: its tables, its figures and the PDF.

From `reports.results.Results` (stored results) and `reports.results.Scored` (their
metrics, computed by `experiments.scoring.score` with the config's options); no
detector and no metric is run here:

- ``comparison``: every detector side by side (paper protocol scores, false alarms
  per hour, encounter detection, warning time, speed);
- per detector, the paper's Tables 1-6 layouts (on the simulator's grid) or its
  scores grouped by the dataset's group columns (real footage);
- the paper's published numbers beside ours, for the paper's own detector
  (``of-foe-dbscan`` against Tables 1-6) and for ``pf-saa`` (against Table 7 and
  A1-A5);
- encounter tables (first stable detection, its range, the warning time against
  the config's pilot reaction time, 12.5 s by default), detection probability against range and
  apparent size, false alarms per hour, AOT challenge metrics where ranges are
  known, precision-recall sweeps, and timing;
- figures of the same, and example frames with truth and detections drawn;
- page 1, the verdict (`reports.verdict`); per detector a false-alarm and a miss
  gallery (`reports.gallery`, from the crops stored at job time); a detection
  timeline of every sequence (`reports.timeline`).

The lists of what the report holds are assembled in one place each: `all_tables`
(every table, in PDF order) and `report_figures` (every figure page after the
verdict); add a new table or figure there. `write_report` writes them as CSV /
Markdown / LaTeX, PNGs, ``report.pdf`` and ``report.html`` (`reports.html`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from metrics import paper_tables as paper
from metrics.aot import AotMetricsParams
from metrics.footage import footage_hours
from metrics.protocol import grouped
from plumbing.atomic import atomic_path, write_text
from reports import daa_report, figures
from reports.gallery import (
    ClusterParams,
    cluster_name,
    false_alarm_gallery,
    gallery_figure,
    miss_gallery,
)
from reports.html import report_html
from reports.pdf import table_pages, text_pages, write_pdf
from reports.real_footage import footage_tables
from reports.results import Results, Scored
from reports.table_files import Table, write_tables
from reports.timeline import timeline_pages
from reports.verdict import NO_RANGE, verdict_frame, verdict_lines, verdict_page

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


def has_ttc(results: Results) -> bool:
    """Whether the truth knows the time to closest approach (simulator: yes)."""
    return bool(np.isfinite(results.truth["ttc_s"].to_numpy(float)).any())


def has_range(results: Results) -> bool:
    """Whether the truth knows the range to the targets."""
    return bool(np.isfinite(results.truth["range_m"].to_numpy(float)).any())


def _rule(results: Results) -> str:
    return results.options.match.describe()


def comparison_table(results: Results, scored: Scored) -> Table:
    """Every detector side by side."""
    comp = paper.comparison(scored.counts, results.detector_names)
    comp["sequences"] = [len(results.finished[d]) for d in comp.index]
    fa = scored.false_alarms.set_index("detector")["per_hour"]
    comp["false_alarms_per_hour"] = fa.reindex(comp.index)
    if len(scored.first):
        rate = scored.stable_early["stable_early_rate"]
        comp["stable_early_rate"] = rate.reindex(comp.index)
        warn = scored.first.groupby("detector")["warning_s"].median()
        comp["median_warning_s"] = warn.reindex(comp.index)
    return Table(
        "comparison",
        "All detectors side by side: the paper's protocol (Eqs. 5-8, counts pooled over "
        "every finished sequence), false alarms per hour, "
        f"{_stable_early_definition(results)} and median warning time (speed: see the timing "
        f"table). Matching: {_rule(results)}.",
        comp,
    )


def _stable_early_definition(results: Results) -> str:
    enc = results.options.encounter
    return (
        "stable_early_rate (share of targets with a known range whose first stable detection, "
        f"{enc.m} hits in {enc.n} frames, came at >= {enc.edr_range_m:g} m or within "
        f"{enc.edr_within_s:g} s of the target appearing; not the AOT EDR of aot_scores)"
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
        timed = has_ttc(results)
        if not timed:
            # Without ranges (and so times to closest approach) "in time" is unknown,
            # not "no".
            first["in_time"] = NO_RANGE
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
            in_time=(
                "in_time",
                (lambda s: int(s.fillna(False).astype(bool).sum())) if timed else "first",
            ),
            median_warning_s=("warning_s", "median"),
            median_detect_range_m=("detect_range_m", "median"),
        )
        summary["stable_early_rate"] = scored.stable_early["stable_early_rate"].reindex(
            summary.index
        )
        tables.append(
            Table(
                "encounter_summary",
                f"Per detector: encounters, stably detected, detected with at least "
                f"{options.reaction_time_s:g} s warning, median warning time and first-detection "
                f"range, and the {_stable_early_definition(results)}.",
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
                _aot_caption(results.options.aot),
                scored.aot,
                fraction_columns=frozenset({"edr", "afdr"}),
            )
        )
    return tables


def _aot_caption(aot: AotMetricsParams) -> str:
    """The ``aot_scores`` header: the AOT EDR's definition with the config's
    ``[metrics.aot]`` constants."""
    counted = (
        "only the rows of the window's most frequent track count (the challenge's ranking)"
        if aot.same_track
        else "any detections count, not one track"
    )
    return (
        f"Airborne Object Tracking challenge metrics: EDR = share of encounters (targets within "
        f"{aot.max_range_m:g} m, valid when at least {aot.min_frames} frames long and closer "
        f"than {aot.min_closest_m:g} m) detected in {aot.min_window_rate:.0%} of a "
        f"{aot.window_frames}-frame window at >= {aot.detect_range_m:g} m or within "
        f"{aot.fast_s:g} s of the encounter's start ({counted}); HFAR, FPPI, AFDR."
    )


def all_tables(results: Results, scored: Scored) -> list[Table]:
    """Every table of the report, in the order the PDF shows them."""
    tables = [comparison_table(results, scored)]
    tables += detector_tables(results, scored)
    tables += published_tables(results, scored)
    tables += encounter_tables(results, scored)
    tables += footage_tables(results, scored)
    tables.append(
        Table(
            "pr_curves",
            "Precision and recall at score thresholds (detections with score >= threshold).",
            scored.pr.reset_index(drop=True),
        )
    )
    clusters = cluster_table(scored)
    if clusters is not None:
        tables.append(clusters)
    tables.append(
        Table(
            "timing",
            "Processing time per frame of each detector, as measured by the runner "
            "(one core per worker).",
            timing_frame(results),
        )
    )
    return tables


def palette(results: Results) -> dict[str, tuple]:
    """The report's detector colours, the same in every figure (`reports.figures.colours`
    in the order of `Results.colour_order`)."""
    return figures.colours(results.detector_names, results.colour_order)


def all_figures(results: Results, scored: Scored) -> list[tuple[str, Figure]]:
    """Every figure of the report, named (the names are the PNG file stems)."""
    out: list[tuple[str, Figure]] = []
    colours = palette(results)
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
                            colours,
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
                            frame, column, "f_score", f"F-score by {column}", "F-score (%)", colours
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
                        colours,
                    ),
                )
            )
    if len(scored.first) and np.isfinite(scored.first["warning_s"].to_numpy(float)).any():
        reaction = results.options.encounter.reaction_time_s
        out.append(("warning_times", figures.warning_times(scored.first, reaction, colours)))
    if len(scored.pr):
        out.append(("precision_recall", figures.precision_recall(scored.pr, colours)))
    examples = example_panels(results)
    if examples:
        out.append(("examples", figures.example_frames(examples, colours)))
    return out


#: Most example frames shown (two pages' worth on real footage with many clips).
MAX_EXAMPLES = 8


def example_panels(results: Results) -> list[tuple]:
    """One example frame per environment on the simulator (a head-on sequence where
    there is one), one per clip (sequence) on other data, at most `MAX_EXAMPLES`."""
    if results.is_paper_grid():
        keys = [
            paper.environment_label(r.environment, r.clouds)
            for r in results.meta.itertuples(index=False)
        ]
        preferred = (results.meta["scenario"] == "head-on").to_numpy()
    else:
        keys = results.meta["sequence"].astype(str).tolist()
        preferred = np.zeros(len(keys), dtype=bool)
    chosen: dict[str, str] = {}
    order = np.lexsort((results.meta["sequence"].to_numpy(str), ~preferred))
    for i in order:
        seq = str(results.meta["sequence"].iloc[i])
        if seq in results.examples:
            chosen.setdefault(keys[i], seq)
    panels = []
    for key, seq in sorted(chosen.items())[:MAX_EXAMPLES]:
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
        title = f"{seq}, frame {frame_index}"
        if key != seq:
            title = f"{key}: {title}"
        panels.append((title, image, truth, dets))
    return panels


def facts(results: Results) -> list[str]:
    """What was run on what, and how it was counted (page 1, above the verdict)."""
    info, enc = results.info, results.options.encounter
    n_frames = len(results.frames)
    hours = n_frames and float(footage_hours(results.frames))
    return [
        f"Experiment {results.name}: {len(results.detector_names)} detectors on dataset "
        f"{results.dataset}, {len(results.meta)} sequences, {n_frames:,} frames "
        f"({60 * hours:.1f} min of footage); seed {info.get('seed', '?')}, code "
        f"{info.get('code_version', '?')}.",
        f"Matching: {_rule(results)}.",
        f"Encounters: a target is stably detected at the first {enc.m} hits in {enc.n} frames; "
        f"warned in time if then at least {enc.reaction_time_s:g} s (the config's "
        "reaction_time_s) remain before closest approach."
        + ("" if has_ttc(results) else " This footage has no range data, so no warning times."),
    ]


def verdict(results: Results, scored: Scored) -> tuple[pd.DataFrame, dict[str, str]]:
    """The verdict table and its generated sentences (`reports.verdict`)."""
    comp = paper.comparison(scored.counts, results.detector_names)
    fa = scored.false_alarms.set_index("detector")["per_hour"]
    comp["false_alarms_per_hour"] = fa.reindex(comp.index)
    frame = verdict_frame(comp, scored.first, has_range(results), has_ttc(results))
    return frame, verdict_lines(frame, results.options.encounter.reaction_time_s)


def details_lines(results: Results) -> list[str]:
    """The text of the run-details page: detectors, failures, data warnings."""
    lines = ["Detectors (source, parameters hash, sequences finished):"]
    for name, entry in sorted(results.detectors.items()):
        lines.append(
            f"    {name}: {entry.get('source', '?')}, parameters {entry.get('params_hash', '?')}, "
            f"{len(results.finished.get(name, []))} of {len(results.meta)} sequences"
        )
    if results.failures:
        lines += ["", f"Failures ({len(results.failures)}; tracebacks in manifest.json):"]
        for key, error in sorted(results.failures.items()):
            lines.append(f"    {key}: {error.splitlines()[0] if error else ''}")
    n_warn = sum(len(v) for v in results.warnings.values())
    if n_warn:
        lines += ["", f"Data warnings: {n_warn} (listed in manifest.json)"]
    return lines


def gallery_figures(results: Results, scored: Scored) -> list[tuple[str, Figure]]:
    """Per detector, its false-alarm gallery and its gallery of misses."""
    if not len(results.crops) or not len(scored.matched):
        return []
    out = []
    clusters, labels = scored.clusters()
    for name in results.detector_names:
        fa = false_alarm_gallery(results.crops, scored.matched, labels, clusters, name)
        n_fp = int((scored.matched["detector"].eq(name) & scored.matched["status"].eq("fp")).sum())
        mine = clusters[clusters["detector"] == name]
        note = (
            f"{n_fp:,} false alarms in all; the highest-scoring crops stored at job time (at "
            f"most one per place and a few per sequence). {len(mine)} repeated "
            "false alarms at one place"
            + (f", the largest {cluster_name(mine.iloc[0])} of {mine.iloc[0]['sequence']}."
               if len(mine) else ".")
        )  # fmt: skip
        out.append(
            (
                f"gallery/{name}-false-alarms",
                gallery_figure(fa, f"{name}: highest-scoring false alarms", "red", note),
            )
        )
        if len(scored.first):
            misses, total = miss_gallery(results.crops, scored.first, results.truth, name)
            note = (
                f"{total} of {int((scored.first['detector'] == name).sum())} targets never "
                "stably detected; each shown where it looks largest (truth box in white)."
            )
            out.append(
                (
                    f"gallery/{name}-misses",
                    gallery_figure(misses, f"{name}: targets missed", "white", note),
                )
            )
    return out


def timeline_figures(results: Results, scored: Scored) -> list[tuple[str, Figure]]:
    """Detection timelines of every sequence (`reports.timeline`)."""
    if not len(scored.targets) or not len(results.frames):
        return []
    sequences = [s for s in results.meta["sequence"] if s in set(results.frames["sequence"])]
    pages = timeline_pages(sequences, results.frames, results.truth, scored.targets,
                           scored.matched, results.detector_names)  # fmt: skip
    return [(f"timelines/page-{k + 1:02d}", fig) for k, fig in enumerate(pages)]


def cluster_table(scored: Scored) -> Table | None:
    """The repeated false alarms of every detector, most frames first."""
    if not len(scored.matched):
        return None
    clusters, _ = scored.clusters()
    return Table(
        "false_alarm_clusters",
        "Repeated false alarms at one place: DBSCAN clusters of false-alarm box centres "
        f"within {ClusterParams().radius_px:g} px over at least {ClusterParams().min_frames} "
        "frames of one sequence; x, y: median centre (px); share: of the detector's false "
        "alarms.",
        clusters,
        fraction_columns=frozenset({"share"}),
    )


def report_figures(results: Results, scored: Scored) -> list[tuple[str, Figure]]:
    """Every figure page after the verdict, in the order the PDF and the web page show
    them: the comparison figures, the galleries, the timelines."""
    return (
        all_figures(results, scored)
        + gallery_figures(results, scored)
        + timeline_figures(results, scored)
    )


def write_report(results: Results, scored: Scored, root: Path, pdf: bool = True) -> list[Path]:
    """Write the tables (CSV, Markdown, LaTeX) of ``results`` and their metrics
    ``scored`` under ``root``, and with ``pdf`` the figure PNGs, ``report.pdf`` and
    its web version ``report.html``."""
    tables = all_tables(results, scored)
    tables += daa_report.tables(results, scored.daa)  # none unless [metrics.daa] enabled
    written = write_tables(tables, root / "tables")
    if pdf:
        frame, lines = verdict(results, scored)
        first = verdict_page(
            f"airprox report: {results.name}",
            facts(results),
            frame,
            lines,
            palette(results),
        )
        details = text_pages("Run details", details_lines(results))
        named = [
            ("verdict", first),
            *report_figures(results, scored),
            *daa_report.figures(
                scored.daa, results.options.encounter.reaction_time_s, palette=palette(results)
            ),
        ]
        pngs = _write_pngs(named, root / "figures")
        written += pngs
        pages = [first, *details] + [fig for name, fig in named[1:]]
        shown = [t for t in tables if t.name != "pr_curves"]  # pr_curves: drawn as a figure
        for table in shown:
            pages += table_pages(table)
        write_pdf(root / "report.pdf", pages)
        written.append(root / "report.pdf")
        html_page = report_html(
            f"airprox report: {results.name}",
            facts(results),
            list(lines.values()),
            details_lines(results),
            [(name, path.read_bytes()) for (name, _), path in zip(named, pngs)],
            tables,
            Table(
                "verdict",
                "Per detector: F-score, false alarms per hour, encounters, encounters warned "
                f"at least {results.options.encounter.reaction_time_s:g} s before closest "
                "approach, median warning time and median first-detection range (empty: no "
                "range data).",
                frame,
                fraction_columns=frozenset({"f_score"}),
            ),
        )
        write_text(root / "report.html", html_page)
        written.append(root / "report.html")
    return written


def _write_pngs(named: Iterable[tuple[str, Figure]], directory: Path) -> list[Path]:
    paths = []
    for name, fig in named:
        path = directory / f"{name}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})
        paths.append(path)
    return paths
