"""`Results`: everything a report is made from, as plain tables.

`experiments.scoring` loads it from an experiment's result store; the report
functions of `reports.build` read nothing else. Each detector is scored only on
the sequences it finished: a detector that failed on a sequence is not charged
misses for it (`scored_frames`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from metrics.aot import AotParams
from metrics.daa import DaaParams
from metrics.encounters import EncounterParams
from metrics.matching import MatchParams
from plumbing.params import param, validate


@dataclass(frozen=True)
class MetricsOptions:
    """The metrics options of an experiment (the config's ``[metrics]`` table).

    Attributes
    ----------
    match : MatchParams
        Matching rule and its parameters (``[metrics.match]``).
    encounter : EncounterParams
        Stable-detection and warning-time parameters (``[metrics.encounter]``).
    pr_points : int
        Score thresholds per precision-recall curve.
    daa : DaaParams
        The detect-and-avoid evaluation at a matched false-alarm rate
        (``[metrics.daa]``, off unless ``enabled = true``).
    aot : AotParams
        The AOT challenge's encounter scoring of the ``aot_scores`` table
        (``[metrics.aot]``). Default: the scorer's settings but ``same_track =
        false``, since most detectors report no track ids: an encounter counts
        as detected by any detections, not by one track.
    """

    match: MatchParams = field(default_factory=MatchParams)
    encounter: EncounterParams = field(default_factory=EncounterParams)
    pr_points: int = param(21, integer=True, ge=2)
    daa: DaaParams = field(default_factory=DaaParams)
    aot: AotParams = field(default_factory=lambda: AotParams(same_track=False))

    def __post_init__(self) -> None:
        validate(self)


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
