"""`Results` and `Scored`: everything a report is made from, as plain tables.

`experiments.scoring` loads `Results` from an experiment's result store and runs
the metrics engine over it (`experiments.scoring.score`) into `Scored`; the report
functions of `reports.build` present those two and compute no metric. Each
detector is scored only on the sequences it finished: a detector that failed on a
sequence is not charged misses for it (`Results.scored_frames`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from metrics.daa import DaaTables
from metrics.options import MetricsOptions


@dataclass
class Results:
    """Stored results of one experiment.

    Attributes
    ----------
    name : str
        Experiment name.
    dataset : str
        Dataset name.
    group_columns : tuple of str
        Meta columns to group by, outermost first.
    meta : DataFrame
        One row per sequence: ``sequence`` plus meta columns.
    truth, frames : DataFrame
        Every stored sequence's truth and decoded frames.
    detections, timings : DataFrame
        Every finished (detector, sequence) pair.
    detectors : dict of str to dict
        Name to ``{"params", "params_hash", "source"}``.
    finished : dict of str to list of str
        Detector name to the sequences it finished.
    failures : dict of str to str
        ``"detector/sequence"`` (or a detector name) to its error.
    warnings : dict of str to list of str
        Sequence to its data warnings.
    examples : dict of str to (int, Path)
        Sequence to its example frame index and JPEG.
    options : MetricsOptions
    info : dict
        Free-form facts for the summary page (code version, seeds, ...).
    colour_order : tuple of str
        Detector names in the order that gives each its colour in every figure
        (`reports.figures.colours`): the detector registry's names, sorted, then
        the experiment's other detectors (variants), sorted. Empty: the reported
        detectors, sorted.
    crops : DataFrame
        Image crops stored at job time (`experiments.crops.CROP_COLUMNS`): the
        best false alarms of every finished (detector, sequence) and one crop of
        each target; empty for results stored before crops were kept.
    """

    name: str
    dataset: str
    group_columns: tuple[str, ...]
    meta: pd.DataFrame
    truth: pd.DataFrame
    frames: pd.DataFrame
    detections: pd.DataFrame
    timings: pd.DataFrame
    detectors: dict[str, dict[str, Any]]
    finished: dict[str, list[str]]
    failures: dict[str, str]
    warnings: dict[str, list[str]]
    examples: dict[str, tuple[int, Path]]
    options: MetricsOptions
    info: dict[str, Any]
    crops: pd.DataFrame = field(default_factory=pd.DataFrame)
    colour_order: tuple[str, ...] = ()

    @property
    def detector_names(self) -> list[str]:
        """Detectors with at least one finished sequence, sorted."""
        return sorted(name for name, seqs in self.finished.items() if seqs)

    def scored_frames(self, detector: str) -> pd.DataFrame:
        """The frames table restricted to the sequences ``detector`` finished."""
        return self.frames[self.frames["sequence"].isin(self.finished.get(detector, []))]

    def is_paper_grid(self) -> bool:
        """Whether the meta has the simulator's grid columns (the paper's tables apply):
        not for the detect-and-avoid grid (meta ``grid = "daa"``), whose kinds the
        paper's layouts do not have."""
        if "grid" in self.meta.columns and (self.meta["grid"] == "daa").any():
            return False
        return {"environment", "clouds", "scenario", "altitude"} <= set(self.meta.columns)


@dataclass
class Scored:
    """The metrics of every detector, each on the sequences it finished, as
    computed by `experiments.scoring.score` with the config's ``[metrics]`` options.

    Attributes
    ----------
    counts : DataFrame
        Per detector and sequence: TP, FP, FN, TN of the paper's protocol
        (`metrics.counting.count_matches`).
    first : DataFrame
        Per detector and target: the first stable detection
        (`metrics.encounters.first_detections`, every target counted).
    stable_early : DataFrame
        Per detector: the stable-first-detection rate
        (`metrics.encounters.stable_early_rate`; column ``stable_early_rate``).
    pd_range, pd_size : DataFrame
        Detection probability by range and apparent-size bin.
    false_alarms : DataFrame
        Per detector: false positives per hour of processed footage.
    pr : DataFrame
        Precision-recall at the score thresholds.
    aot : DataFrame
        AOT challenge metrics (``[metrics.aot]``); empty without ranges.
    matched, targets : DataFrame
        Matched detections (``status``: tp, fp, ignored) and targets (``hit``,
        ``counted``) of every detector, for the galleries and timelines.
    clips, clips_by_class : DataFrame
        Class-aware per-clip scores and false alarms per clip class (real footage
        with label classes, `metrics.classes`); empty otherwise.
    daa : DaaTables or None
        The detect-and-avoid tables (`metrics.daa.evaluate`), None unless
        ``[metrics.daa] enabled``.
    """

    counts: pd.DataFrame
    first: pd.DataFrame
    stable_early: pd.DataFrame
    pd_range: pd.DataFrame
    pd_size: pd.DataFrame
    false_alarms: pd.DataFrame
    pr: pd.DataFrame
    aot: pd.DataFrame
    matched: pd.DataFrame
    targets: pd.DataFrame
    clips: pd.DataFrame = field(default_factory=pd.DataFrame)
    clips_by_class: pd.DataFrame = field(default_factory=pd.DataFrame)
    daa: DaaTables | None = None
    #: `reports.gallery.false_alarm_clusters` of ``matched``, computed once (`clusters`).
    cluster_cache: tuple[pd.DataFrame, pd.Series] | None = None

    def clusters(self) -> tuple[pd.DataFrame, pd.Series]:
        """The repeated false alarms and each matched detection's cluster (the
        grouping the galleries show; computed on first use)."""
        if self.cluster_cache is None:
            from reports.gallery import false_alarm_clusters  # the gallery's plotting stack

            self.cluster_cache = false_alarm_clusters(self.matched)
        return self.cluster_cache
