"""The metrics options of an experiment: one frozen dataclass per ``[metrics]`` table.

The scoring (`experiments.scoring`) reads them from the config and the report
(`reports`) states them in its headers; both import them from here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from metrics.aot import AotMetricsParams
from metrics.daa import DaaParams
from metrics.encounters import EncounterMetricsParams
from metrics.matching import MatchParams
from plumbing.params import param, validate


@dataclass(frozen=True)
class MetricsOptions:
    """The metrics options of an experiment (the config's ``[metrics]`` table).

    Attributes
    ----------
    match : MatchParams
        Matching rule and its parameters (``[metrics.match]``).
    encounter : EncounterMetricsParams
        Stable-detection and warning-time parameters (``[metrics.encounter]``).
    pr_points : int
        Score thresholds per precision-recall curve.
    daa : DaaParams
        The detect-and-avoid evaluation at a matched false-alarm rate
        (``[metrics.daa]``, off unless ``enabled = true``).
    aot : AotMetricsParams
        The AOT challenge's encounter scoring of the ``aot_scores`` table
        (``[metrics.aot]``). Default: the scorer's settings but ``same_track =
        false``, since most detectors report no track ids: an encounter counts
        as detected by any detections, not by one track.
    """

    match: MatchParams = field(default_factory=MatchParams)
    encounter: EncounterMetricsParams = field(default_factory=EncounterMetricsParams)
    pr_points: int = param(21, integer=True, ge=2)
    daa: DaaParams = field(default_factory=DaaParams)
    aot: AotMetricsParams = field(default_factory=lambda: AotMetricsParams(same_track=False))

    def __post_init__(self) -> None:
        validate(self)
