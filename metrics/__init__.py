"""airprox's metrics engine: pure functions over the truth, detection and frame tables.

Depends on numpy, pandas and scipy only (never on `datasets`, `detectors` or
`experiments`). Fractions are in [0, 1]; a zero denominator gives NaN.

Input tables (checked by `metrics.validation`; errors name table, column,
sequence and frame):

- truth: ``sequence, frame, t, target, x0, y0, x1, y1, range_m, visible, ttc_s,
  collision``;
- detections: ``detector, sequence, frame, x0, y0, x1, y1, score, track``;
- frames: ``sequence, frame, t`` — every frame a detector processed;
- meta: ``sequence`` plus meta columns (simulator: ``environment, clouds, scenario,
  altitude``).

API
---
Matching (`metrics.matching`)::

    MatchParams(rule="paper", max_area_ratio=25.0, min_area_px=100.0,
                min_size_px=2.0, min_visible=0.5, min_target_px=0.0, iou_match=0.2,
                iou_no_match=0.02)
    match(truth, detections, frames, params=None, score_threshold=None,
          detectors=None) -> MatchResult      # .targets, .detections, .frames

Counting, the paper's protocol (`metrics.counting`, `metrics.protocol`)::

    count_frames(truth, detections, frames, params=None, score_threshold=None,
                 detectors=None) -> DataFrame  # detector, sequence, frame, tp, fp, fn, tn
    count_matches(result) -> DataFrame
    scores(counts) -> dict     # tp fp fn tn frames precision recall accuracy f_score
    grouped(counts, meta, by, average="micro") -> DataFrame

The paper's tables (`metrics.paper_tables`)::

    paper_table(layout, counts, meta, detector, *, with_counts=False) -> DataFrame
    table1 ... table6(counts, meta, detector, *, with_counts=False) -> DataFrame
    paper_tables(counts, meta, detector) -> dict[str, DataFrame]
    comparison(counts, detectors=None) -> DataFrame
    load_published() -> DataFrame; published(table_id) -> DataFrame
    published_vs_reproduced(table_id, reproduced, detector=None) -> DataFrame

The paper's counting convention, from its published scores
(`metrics.convention`)::

    solve_counts(precision, recall, accuracy, tp=1.0) -> (fp, fn, tn)
    published_tn_share(table=None) -> DataFrame   # Table 1 rows: tn share, fp per frame
    no_target_share(truth, frames, params) -> DataFrame  # per sequence: frames without a
                                                         # counted target

Encounters and safety (`metrics.encounters`, `metrics.aot`)::

    EncounterMetricsParams(m=3, n=5, reaction_time_s=12.5, edr_range_m=300.0,
                    edr_within_s=3.0, confidence=0.95)
    first_detections(result, params=None) -> DataFrame
    detection_probability(result, by="range" | "size", bins=None, params=None) -> DataFrame
    false_alarms_per_hour(result, by="detector" | "sequence", fps=None) -> DataFrame
    stable_early_rate(first, params=None) -> DataFrame
    AotMetricsParams(...)
    aot.encounters(truth, frames, params=None) -> DataFrame
    aot.encounter_detections(truth, detections, frames, params=None,
                             score_threshold=None, detectors=None) -> DataFrame
    aot.scores(truth, detections, frames, params=None, score_threshold=None,
               detectors=None, fps=None) -> DataFrame   # edr hfar fppi afdr

Real footage by label class (`metrics.classes`: bird labels don't care)::

    label_classes(meta) -> dict | None   # sequence -> meta['label'], None if unlabelled
    class_counts(truth, detections, frames, classes, params=None,
                 ignored=("bird",), detectors=None) -> (counts, status)
    clip_table(counts, frames, classes, fps=None) -> DataFrame   # P/R/F, FA/h + interval
    class_false_alarms(counts, frames, classes, fps=None) -> DataFrame

Detect-and-avoid at a matched false-alarm rate (`metrics.rates`,
`metrics.false_tracks`, `metrics.operating_point`, `metrics.daa`)::

    garwood_interval(count, confidence=0.95) -> (low, high)   # exact Poisson
    rate_per_hour(count, hours, confidence=0.95) -> (rate, low, high)
    TrackParams(max_gap_frames=1, link_margin_px=2.0)
    false_tracks(detections, params=None) -> DataFrame   # one row per false track
    threshold_for_rate(peaks, hours, target_per_hour) -> float
    operating_points(tracks, detections, hours, target_per_hour) -> DataFrame
    DaaParams(enabled=False, target_false_alarms_per_hour=0.5, soc_points=12, ...)
    daa.evaluate(truth, detections, frames, meta, finished, match_params,
                 encounter_params, params) -> DaaTables

Curves (`metrics.curves`)::

    pr_curve(truth, detections, frames, params=None, thresholds=None,
             detectors=None) -> DataFrame   # threshold, precision, recall, f_score, ...
"""

from metrics.counting import count_frames, count_matches
from metrics.curves import pr_curve
from metrics.encounters import (
    EncounterMetricsParams,
    detection_probability,
    false_alarms_per_hour,
    first_detections,
    stable_early_rate,
)
from metrics.matching import MatchParams, MatchResult, match
from metrics.protocol import grouped, scores

__all__ = [
    "EncounterMetricsParams",
    "MatchParams",
    "MatchResult",
    "count_frames",
    "count_matches",
    "detection_probability",
    "false_alarms_per_hour",
    "first_detections",
    "grouped",
    "match",
    "pr_curve",
    "scores",
    "stable_early_rate",
]
