"""From the result store to the report: load what finished, score it, write it.

`load_results` reads an experiment directory — its manifest and the Parquet files
whose cache keys the manifest names — into `reports.results.Results`; files with
another key (stale results of an older configuration) are ignored. `score` runs
the metrics engine over it with the config's ``[metrics]`` options (matching,
encounters and reaction time, ``[metrics.aot]``, ``[metrics.daa]``) into
`reports.results.Scored`, and `write_outputs` hands both to `reports.build`,
which only presents them. No detector is run here, so
``python -m experiments report DIR`` works from stored results alone.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from experiments.code_keys import code_hash
from experiments.config import ConfigError
from experiments.crops import crops_frame
from experiments.jobs import OK
from experiments.store import ResultStore, read_table, stored_key
from metrics import aot
from metrics import paper_tables as paper
from metrics.classes import class_counts, class_false_alarms, clip_table, label_classes
from metrics.counting import count_matches
from metrics.curves import default_thresholds, pr_curve
from metrics.daa import DaaTables
from metrics.daa import evaluate as evaluate_daa
from metrics.encounters import (
    detection_probability,
    false_alarms_per_hour,
    first_detections,
    stable_early_rate,
)
from metrics.matching import match
from metrics.options import MetricsOptions
from plumbing.atomic import write_json
from plumbing.params import ParamError, make_params
from plumbing.schema import (
    CROP_COLUMNS,
    DETECTION_COLUMNS,
    FRAME_COLUMNS,
    TIMING_COLUMNS,
    TRUTH_COLUMNS,
)
from reports.results import Results, Scored


def metrics_options(overrides: Mapping[str, Any] | None, where: str) -> MetricsOptions:
    """`MetricsOptions` from a config's ``[metrics]`` table, checked by name and type.

    Raises
    ------
    ConfigError
        For an unknown option (the message lists the valid ones) or a bad value.
    """
    try:
        return make_params(MetricsOptions, overrides, where=where)
    except ParamError as exc:
        raise ConfigError(str(exc)) from exc


def load_results(root: str | Path) -> Results:
    """Read the stored results of the experiment in ``root``.

    Raises
    ------
    FileNotFoundError
        There is no manifest in ``root``.
    """
    store = ResultStore(root)
    manifest = store.read_manifest()
    dataset = manifest.dataset
    sequences = list(dataset.sequences)
    meta = pd.DataFrame([{"sequence": s, **dataset.meta.get(s, {})} for s in sequences])
    meta = meta.fillna("").astype(str)

    stored = [s for s in sequences if store.sequence_done(s, dataset.key)]
    truth = _concat([read_table(store.truth_path(s), TRUTH_COLUMNS) for s in stored], TRUTH_COLUMNS)
    frames = _concat(
        [read_table(store.frames_path(s), FRAME_COLUMNS) for s in stored], FRAME_COLUMNS
    )
    examples = {s: example for s in stored if (example := store.example(s)) is not None}
    crops = [
        read_crops(store.target_crops_path(s))
        for s in stored
        if stored_key(store.target_crops_path(s)) == dataset.key
    ]

    detections, timings = [], []
    finished: dict[str, list[str]] = {}
    failures: dict[str, str] = {}
    for name, entry in sorted(manifest.detectors.items()):
        finished[name] = []
        for s in stored:
            job = manifest.jobs.get(f"{name}/{s}")
            status = job.status if job is not None else None
            key = entry.key
            if status == OK and stored_key(store.detections_path(name, s)) == key:
                detections.append(read_table(store.detections_path(name, s), DETECTION_COLUMNS))
                timings.append(read_table(store.timings_path(name, s), TIMING_COLUMNS))
                finished[name].append(s)
                if stored_key(store.crops_path(name, s)) == key:
                    crops.append(read_crops(store.crops_path(name, s)))
            elif job is not None and status not in ("pending", OK):
                failures[f"{name}/{s}"] = job.error or ""
    for name, error in manifest.failed_to_load.items():
        failures[f"{name} (failed to load)"] = error
    for s, error in manifest.dataset_errors.items():
        failures[f"dataset/{s}"] = error.error

    options = metrics_options(manifest.metrics, where=f"{store.manifest_path}: metrics")
    return Results(
        name=manifest.experiment.name,
        dataset=dataset.name,
        group_columns=dataset.group_columns,
        meta=meta,
        truth=truth,
        frames=frames,
        detections=_concat(detections, DETECTION_COLUMNS),
        timings=_concat(timings, TIMING_COLUMNS),
        detectors={name: entry.to_json() for name, entry in manifest.detectors.items()},
        finished=finished,
        failures=failures,
        warnings=manifest.warnings,
        examples=examples,
        options=options,
        info={"code_version": dataset.code, "seed": manifest.experiment.seed},
        crops=pd.concat(crops, ignore_index=True) if crops else crops_frame([]),
        colour_order=colour_order(manifest.detectors),
    )


def colour_order(experiment_detectors: Iterable[str]) -> tuple[str, ...]:
    """The order that fixes each detector's colour in the figures
    (`reports.results.Results.colour_order`): the registry's names (registered
    and installed plugins), sorted, then the experiment's other names, sorted; so
    a detector has the same colour in every figure and every report."""
    from detectors.registry import registry  # the builtin detectors: imported on first use

    registered = sorted(registry.available())
    others = sorted(set(experiment_detectors) - set(registered))
    return (*registered, *others)


def score(results: Results) -> Scored:
    """Run the metrics engine over ``results``, one detector at a time, with the
    options of the config (``results.options``)."""
    options = results.options
    names = ("counts", "first", "pd_range", "pd_size", "false_alarms", "pr", "aot", "matched")
    parts: dict[str, list[pd.DataFrame]] = {k: [] for k in (*names, "targets")}
    ranged = bool(np.isfinite(results.truth["range_m"].to_numpy(float)).any())
    for name in results.detector_names:
        frames = results.scored_frames(name)
        sequences = set(frames["sequence"])
        truth = results.truth[results.truth["sequence"].isin(sequences)]
        dets = results.detections[results.detections["detector"] == name]
        result = match(truth, dets, frames, options.match, detectors=[name])
        parts["counts"].append(count_matches(result))
        parts["matched"].append(result.detections)
        parts["targets"].append(
            result.targets[["detector", "sequence", "frame", "target", "counted", "hit"]]
        )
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
        if ranged:
            # The config's [metrics.aot] (default same_track = false: most detectors
            # report no track ids).
            parts["aot"].append(aot.scores(truth, dets, frames, options.aot, detectors=[name]))
    out = {k: pd.concat(v, ignore_index=k in ("matched", "targets")) if v else pd.DataFrame()
           for k, v in parts.items()}  # fmt: skip
    first = out["first"]
    stable_early = stable_early_rate(first, options.encounter) if len(first) else pd.DataFrame()
    clips, clips_by_class = clip_scores(results)
    return Scored(
        **out, stable_early=stable_early, clips=clips, clips_by_class=clips_by_class,
        daa=daa_tables(results),
    )  # fmt: skip


def jitter_level_scores(results: Results, level_px: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Scores of one level of the jitter study (`reports.jitter`).

    Returns
    -------
    summary : DataFrame
        One row per detector: ``level_px, detector, precision, recall,
        f_score, encounters, detected, warning_s`` (median over detected
        encounters, NaN when none).
    pd_range : DataFrame
        ``level_px, detector, bin, lo, hi, targets, hits, pd``.
    """
    options = results.options
    rows, pd_parts = [], []
    for name in results.detector_names:
        frames = results.scored_frames(name)
        truth = results.truth[results.truth["sequence"].isin(set(frames["sequence"]))]
        dets = results.detections[results.detections["detector"] == name]
        result = match(truth, dets, frames, options.match, detectors=[name])
        comp = paper.comparison(count_matches(result), [name]).loc[name]
        first = first_detections(result, options.encounter)
        detected = first[first["detected"]]
        rows.append(
            {
                "level_px": level_px,
                "detector": name,
                "precision": float(comp["precision"]),
                "recall": float(comp["recall"]),
                "f_score": float(comp["f_score"]),
                "encounters": len(first),
                "detected": len(detected),
                "warning_s": float(detected["warning_s"].median()) if len(detected) else np.nan,
            }
        )
        by_range = detection_probability(result, "range", params=options.encounter)
        by_range = by_range[["detector", "bin", "lo", "hi", "targets", "hits", "pd"]]
        pd_parts.append(by_range.assign(level_px=level_px))
    summary = pd.DataFrame(rows)
    pd_range = pd.concat(pd_parts, ignore_index=True) if pd_parts else pd.DataFrame()
    return summary, pd_range


def jitter_scores(
    levels: Sequence[tuple[float, Results]],
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """`jitter_level_scores` of every ``(level_px, results)``, concatenated."""
    parts = [jitter_level_scores(results, level) for level, results in levels]
    summary = pd.concat([p[0] for p in parts], ignore_index=True)
    pd_range = pd.concat([p[1] for p in parts], ignore_index=True)
    return summary, pd_range


def clip_classes(results: Results) -> dict[str, str] | None:
    """Sequence id to label class (``meta["label"]``: the Halmstad clips), or None
    when the footage has no label classes."""
    return None if results.is_paper_grid() else label_classes(results.meta)


def clip_scores(results: Results) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Class-aware scores of every detector on footage with label classes: per clip
    (`metrics.classes.clip_table`) and false alarms per class
    (`metrics.classes.class_false_alarms`); two empty tables on other footage."""
    classes = clip_classes(results)
    if classes is None or not results.detector_names:
        return pd.DataFrame(), pd.DataFrame()
    clips, by_class = [], []
    for name in results.detector_names:
        frames = results.scored_frames(name)
        truth = results.truth[results.truth["sequence"].isin(set(frames["sequence"]))]
        dets = results.detections[results.detections["detector"] == name]
        counts, _ = class_counts(
            truth, dets, frames, classes, results.options.match, detectors=[name]
        )
        clips.append(clip_table(counts, frames, classes))
        by_class.append(class_false_alarms(counts, frames, classes))
    return pd.concat(clips, ignore_index=True), pd.concat(by_class, ignore_index=True)


def daa_tables(results: Results) -> DaaTables | None:
    """The detect-and-avoid tables of ``results`` (`metrics.daa.evaluate`), or None
    when ``[metrics.daa]`` is off."""
    options = results.options
    if not options.daa.enabled:
        return None
    return evaluate_daa(
        results.truth,
        results.detections,
        results.frames,
        results.meta,
        results.finished,
        options.match,
        options.encounter,
        options.daa,
    )


def read_crops(path: Path) -> pd.DataFrame:
    """A stored crops table (`plumbing.schema.CROP_COLUMNS`)."""
    frame = pq.read_table(path).to_pandas()[list(CROP_COLUMNS)]
    return frame.astype({c: t for c, t in CROP_COLUMNS.items() if t != "bytes"})


def _concat(frames: list[pd.DataFrame], columns: dict[str, str]) -> pd.DataFrame:
    if not frames:
        return pd.DataFrame({c: pd.Series(dtype=t) for c, t in columns.items()})
    return pd.concat(frames, ignore_index=True).astype(columns)


#: The code that turns stored results into tables and the report (with all it imports).
REPORT_MODULES = ("experiments.scoring",)
#: Where `write_outputs` records the key of the inputs it last built from.
OUTPUTS_STAMP = "outputs.json"
#: The store's directories of results (what `load_results` reads).
_RESULT_DIRS = ("sequences", "detections", "timings", "crops")


def outputs_key(root: str | Path, pdf: bool) -> str:
    """Hash of everything the tables and the report are made from: the manifest,
    the stored result files (path, size, modification time: a rewritten file
    counts as changed, a kept one as unchanged), the code of `REPORT_MODULES` and
    whether the PDF is wanted."""
    store = ResultStore(root)
    digest = hashlib.sha256()
    # Canonical JSON: the order in which jobs finished does not matter.
    manifest = json.loads(store.manifest_path.read_text(encoding="utf-8"))
    digest.update(json.dumps(manifest, sort_keys=True).encode())
    for directory in _RESULT_DIRS:
        for path in sorted((store.root / directory).rglob("*")):
            if path.is_file():
                stat = path.stat()
                rel = path.relative_to(store.root).as_posix()
                digest.update(f"{rel}\0{stat.st_size}\0{stat.st_mtime_ns}\n".encode())
    digest.update(code_hash(REPORT_MODULES).encode())
    digest.update(b"pdf" if pdf else b"tables")
    return digest.hexdigest()[:24]


def current_outputs(root: str | Path, pdf: bool = True) -> list[Path] | None:
    """The outputs of ``root`` if they were built from its present inputs
    (`outputs_key`) and are all still there; None if they must be rebuilt."""
    root = Path(root)
    try:
        stamp = json.loads((root / OUTPUTS_STAMP).read_text(encoding="utf-8"))
        outputs = [root / rel for rel in stamp["outputs"]]
        key = stamp["key"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if key != outputs_key(root, pdf) or not all(p.is_file() for p in outputs):
        return None
    return outputs


def write_outputs(root: str | Path, pdf: bool = True) -> list[Path]:
    """Load the stored results of ``root``, write its tables and report, and record
    the key of their inputs (`OUTPUTS_STAMP`, read by `current_outputs`)."""
    # Imported here: the report's plotting stack takes seconds to import, and a
    # run whose outputs are current (`current_outputs`) never needs it.
    from reports.build import write_report

    root = Path(root)
    key = outputs_key(root, pdf)  # before building: the inputs it is built from
    results = load_results(root)
    outputs = write_report(results, score(results), root, pdf=pdf)
    stamp = {"key": key, "outputs": [p.relative_to(root).as_posix() for p in outputs]}
    write_json(root / OUTPUTS_STAMP, stamp)
    return outputs
