"""Builders of small truth / detection / frame tables for the metrics tests."""

from __future__ import annotations

import numpy as np
import pandas as pd

from plumbing.schema import DETECTION_COLUMNS, TRUTH_COLUMNS

FPS = 10.0


def frames_table(**sequences: int) -> pd.DataFrame:
    """``frames_table(a=3, b=2)``: frames 0..n-1 of each sequence at `FPS`."""
    rows = [
        {"sequence": s, "frame": i, "t": i / FPS} for s, n in sequences.items() for i in range(n)
    ]
    return pd.DataFrame(rows, columns=["sequence", "frame", "t"])


def target(
    sequence: str,
    frame: int,
    box: tuple[float, float, float, float],
    target: int = 1,
    *,
    range_m: float = np.nan,
    visible: float = 1.0,
    ttc_s: float = np.nan,
    collision: bool = False,
) -> dict:
    x0, y0, x1, y1 = box
    return {
        "sequence": sequence,
        "frame": frame,
        "t": frame / FPS,
        "target": target,
        "x0": x0,
        "y0": y0,
        "x1": x1,
        "y1": y1,
        "range_m": range_m,
        "visible": visible,
        "ttc_s": ttc_s,
        "collision": collision,
    }


def detection(
    sequence: str,
    frame: int,
    box: tuple[float, float, float, float],
    *,
    detector: str = "d",
    score: float = 1.0,
    track: int | None = None,
) -> dict:
    x0, y0, x1, y1 = box
    return {
        "detector": detector,
        "sequence": sequence,
        "frame": frame,
        "x0": x0,
        "y0": y0,
        "x1": x1,
        "y1": y1,
        "score": score,
        "track": track,
    }


def truth_table(rows: list[dict]) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=list(TRUTH_COLUMNS)).astype({"collision": bool})


def detections_table(rows: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(rows, columns=list(DETECTION_COLUMNS))
    return df.astype({"track": "Int64"})


def totals(counts: pd.DataFrame, detector: str = "d") -> tuple[int, int, int, int]:
    """(TP, FP, FN, TN) summed over a detector's rows."""
    c = counts[counts["detector"] == detector]
    return tuple(int(c[k].sum()) for k in ("tp", "fp", "fn", "tn"))
