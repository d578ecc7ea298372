"""The table layouts: column names and pandas dtypes of every table the packages
exchange, defined once.

- frames: every frame a detector processed; the authority on which (sequence,
  frame) pairs exist (frames with neither truth nor detections are the true
  negatives and the hours of footage)::

      sequence  str    sequence id
      frame     int    frame index
      t         float  seconds since the start of the sequence

- truth: one row per visible or partly visible target per frame::

      sequence, frame, t   as in frames
      target    int    target id, stable over the sequence
      x0, y0, x1, y1   float  box in pixels, clipped to the image (x1 > x0, y1 > y0)
      range_m   float  distance camera-target in metres (NaN where unknown)
      visible   float  fraction of the target not hidden by cloud or terrain, [0, 1]
      ttc_s     float  time to closest approach in seconds (NaN where unknown)
      collision bool   whether the encounter's closest approach is a collision

- detections: one row per box a detector returned::

      detector  str    name of the detector (or config variant)
      sequence, frame  as in frames
      x0, y0, x1, y1   float  box in pixels
      score     float  the detector's confidence (higher is surer)
      track     Int64  the detector's track id, <NA> when it does not track

- timings: ``detector, sequence, frame, seconds`` (wall-clock seconds of the
  detector's ``process`` on that frame).
- crops: image crops cut at job time for the report's galleries (`CROP_COLUMNS`).

Producers build their tables with these dtypes (`empty`), `metrics.validation`
checks and normalises them on the way in, the result store reads them back with
them.

>>> frames = empty(FRAME_COLUMNS)
>>> list(frames.columns), str(frames["frame"].dtype), len(frames)
(['sequence', 'frame', 't'], 'int64', 0)
"""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd

FRAME_COLUMNS: dict[str, str] = {"sequence": "str", "frame": "int64", "t": "float64"}
TRUTH_COLUMNS: dict[str, str] = {
    "sequence": "str",
    "frame": "int64",
    "t": "float64",
    "target": "int64",
    "x0": "float64",
    "y0": "float64",
    "x1": "float64",
    "y1": "float64",
    "range_m": "float64",
    "visible": "float64",
    "ttc_s": "float64",
    "collision": "bool",
}
DETECTION_COLUMNS: dict[str, str] = {
    "detector": "str",
    "sequence": "str",
    "frame": "int64",
    "x0": "float64",
    "y0": "float64",
    "x1": "float64",
    "y1": "float64",
    "score": "float64",
    "track": "Int64",
}
TIMING_COLUMNS: dict[str, str] = {
    "detector": "str",
    "sequence": "str",
    "frame": "int64",
    "seconds": "float64",
}
#: Columns of a crops table: whose crop, of what, where, and the JPEG bytes.
CROP_COLUMNS: dict[str, str] = {
    "detector": "str",  # "" for target crops
    "sequence": "str",
    "frame": "int64",
    "kind": "str",  # "false_alarm" or "target"
    "target": "Int64",
    "score": "float64",
    "x0": "float64",
    "y0": "float64",
    "x1": "float64",
    "y1": "float64",
    "window_x": "int64",  # the crop's top-left pixel in the frame
    "window_y": "int64",
    "window_px": "int64",  # the crop's side in the frame, before any shrinking
    "jpeg": "bytes",
}
#: The box columns shared by truth, detections and crops.
BOX_COLUMNS: tuple[str, ...] = ("x0", "y0", "x1", "y1")


def empty(columns: Mapping[str, str]) -> pd.DataFrame:
    """A table of layout ``columns`` with no rows (``bytes`` columns as objects)."""
    return pd.DataFrame(
        {c: pd.Series(dtype=object if t == "bytes" else t) for c, t in columns.items()}
    )
