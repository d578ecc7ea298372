"""The real-footage tables: per clip, per label class, false alarms per hour.

On footage whose sequences carry a label class (``meta["label"]``: the Halmstad
clips), `experiments.scoring.clip_scores` scores every detector again class-aware
(`metrics.classes`: airplane, helicopter and drone labels are targets, a detection
on a bird is neither hit nor false alarm, every other detection is a false alarm),
and three tables are added to the report:

- ``clips``: one row per detector and clip, P/R/F and false alarms per hour with
  its Garwood interval, so that one clip cannot hide behind the others;
- ``clip_summary``: one row per detector, the F-score of each clip with targets
  and the false alarms per hour of each clip without (bird, and every clip);
- ``false_alarms_by_class``: false alarms per hour per detector and clip class,
  pooled over the class's clips, with the interval.
"""

from __future__ import annotations

import pandas as pd

from metrics.classes import IGNORED_CLASSES
from reports.results import Results, Scored
from reports.table_files import Table


def summary_frame(clips: pd.DataFrame) -> pd.DataFrame:
    """One row per detector: ``F <clip>`` of clips with targets, ``FA/h <clip>`` of the others."""
    rows = {}
    for detector, group in clips.groupby("detector", sort=True):
        row = {}
        for r in group.itertuples():
            if r.tp + r.fn > 0:
                row[f"F {r.clip}"] = r.f_score
        for r in group.itertuples():
            if r.tp + r.fn == 0 or r.label in ("helicopter", *IGNORED_CLASSES):
                row[f"FA/h {r.clip}"] = r.false_alarms_per_hour
        rows[detector] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("detector")


def footage_tables(results: Results, scored: Scored) -> list[Table]:
    """The ``clips``, ``clip_summary`` and ``false_alarms_by_class`` tables (none on
    footage without label classes)."""
    if not len(scored.clips):
        return []
    clips, by_class = scored.clips, scored.clips_by_class
    summary = summary_frame(clips)
    rule = results.options.match.describe()
    convention = (
        "Scored by label class: airplane, helicopter and drone labels are targets, a "
        f"detection on a {' or '.join(IGNORED_CLASSES)} label is neither hit nor false alarm "
        "(AOT convention), every other detection is a false alarm"
    )
    return [
        Table(
            "clips",
            f"Per detector and clip: precision, recall, F-score and false alarms per hour with "
            f"its 95 % Garwood interval (fa_low, fa_high). {convention}. Matching: {rule}.",
            clips,
            fraction_columns=frozenset({"precision", "recall", "f_score"}),
        ),
        Table(
            "clip_summary",
            "Per detector: the F-score of every clip with targets and the false alarms per "
            f"hour of the bird and helicopter clips. {convention}. Matching: {rule}.",
            summary,
            fraction_columns=frozenset(c for c in summary.columns if c.startswith("F ")),
        ),
        Table(
            "false_alarms_by_class",
            "False alarms per hour per detector and clip class, pooled over the class's clips, "
            f"with the 95 % Garwood interval (low, high). {convention}.",
            by_class,
        ),
    ]
