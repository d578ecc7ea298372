"""Hand-made `Results` with known counts, for the report tests.

One sequence ``s`` of four frames 0.1 s apart, one 20 x 20 px target in each;
detector ``a`` hits it in frames 0 and 1, raises a false alarm in frame 2 and
reports nothing in frame 3: TP = 2, FP = 1, FN = 2. Detector ``b`` finished
nothing (it failed on ``s``).
"""

from dataclasses import replace

import numpy as np
import pandas as pd

from metrics.options import MetricsOptions
from plumbing.schema import DETECTION_COLUMNS, FRAME_COLUMNS, TIMING_COLUMNS, TRUTH_COLUMNS
from reports.results import Results


def results(**changes) -> Results:
    """The four-frame experiment; ``changes`` replace its fields."""
    frames = pd.DataFrame({"sequence": ["s"] * 4, "frame": range(4), "t": 0.1 * np.arange(4)})
    truth = pd.DataFrame(
        [
            ("s", f, 0.1 * f, 0, 20.0, 20.0, 40.0, 40.0, np.nan, 1.0, np.nan, False)
            for f in range(4)
        ],
        columns=list(TRUTH_COLUMNS),
    )
    detections = pd.DataFrame(
        [
            ("a", "s", 0, 20.0, 20.0, 40.0, 40.0, 0.9, pd.NA),
            ("a", "s", 1, 21.0, 20.0, 41.0, 40.0, 0.8, pd.NA),
            ("a", "s", 2, 100.0, 100.0, 110.0, 110.0, 0.5, pd.NA),  # nowhere near the target
        ],
        columns=list(DETECTION_COLUMNS),
    )
    timings = pd.DataFrame(
        [("a", "s", f, s) for f, s in zip(range(4), [0.01, 0.02, 0.03, 0.04])],
        columns=list(TIMING_COLUMNS),
    )
    fields = dict(
        name="tiny",
        dataset="synthetic",
        group_columns=("motion",),
        meta=pd.DataFrame({"sequence": ["s"], "motion": ["diagonal"]}),
        truth=truth.astype(TRUTH_COLUMNS),
        frames=frames.astype(FRAME_COLUMNS),
        detections=detections.astype(DETECTION_COLUMNS),
        timings=timings.astype(TIMING_COLUMNS),
        detectors={
            "a": {"source": "builtin", "params_hash": "abc123"},
            "b": {"source": "plugin b-pkg", "params_hash": "def456"},
        },
        finished={"a": ["s"], "b": []},
        failures={"b/s": "ValueError: boom\nTraceback line"},
        warnings={"s": ["first warning", "second warning"]},
        examples={},
        options=MetricsOptions(),
        info={"seed": 3, "code_version": "c0ffee"},
    )
    fields.update(changes)
    return Results(**fields)


def approaching(**options) -> Results:
    """`results`, the target now closing (range 1000 m falling 50 m a frame, closest
    approach at t = 10 s) and hit in every frame: stably detected (3 hits in 5
    frames) at its third hit, frame 2, t = 0.2 s, 900 m, 9.8 s before closest approach."""
    base = results(options=MetricsOptions(**options))
    truth = base.truth.assign(
        ttc_s=10.0 - base.truth["t"], range_m=1000.0 - 50.0 * base.truth["frame"]
    )
    hit = base.detections.iloc[0]
    detections = pd.DataFrame([hit.to_dict() | {"frame": f} for f in range(4)])
    return replace(base, truth=truth, detections=detections.astype(DETECTION_COLUMNS))
