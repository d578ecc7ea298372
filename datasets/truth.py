"""The ground-truth table every dataset produces: one row per visible or partly
visible target per frame, in the layout `plumbing.schema.TRUTH_COLUMNS` (whose
docstring says what each column holds). `metrics` validates the table again on
its side: the two packages do not import each other.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from plumbing.schema import TRUTH_COLUMNS, empty

__all__ = ["TRUTH_COLUMNS", "empty_truth", "truth_frame", "validate_truth"]


def empty_truth() -> pd.DataFrame:
    """A truth table with the right columns and dtypes and no rows."""
    return empty(TRUTH_COLUMNS)


def truth_frame(rows: list[dict], where: str) -> pd.DataFrame:
    """Build a validated truth table from a list of row dicts.

    Parameters
    ----------
    rows : list of dict
        One dict per target and frame, with the keys of `TRUTH_COLUMNS`.
    where : str
        Names the source (file, sequence) in error messages.
    """
    if not rows:
        return empty_truth()
    df = pd.DataFrame(rows)
    missing = [c for c in TRUTH_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{where}: truth rows miss the columns {missing}")
    df = df[list(TRUTH_COLUMNS)].astype(TRUTH_COLUMNS)
    validate_truth(df, where)
    return df.sort_values(["frame", "target"], kind="stable").reset_index(drop=True)


def validate_truth(df: pd.DataFrame, where: str) -> None:
    """Raise `ValueError` naming the column and row of the first problem found."""
    missing = [c for c in TRUTH_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{where}: truth table misses the columns {missing}")
    boxes = df[["x0", "y0", "x1", "y1"]].to_numpy(dtype=float)
    bad = ~np.isfinite(boxes).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{where}: truth row {i} (frame {df['frame'].iloc[i]}) has a NaN box")
    inverted = (boxes[:, 2] <= boxes[:, 0]) | (boxes[:, 3] <= boxes[:, 1])
    if inverted.any():
        i = int(np.flatnonzero(inverted)[0])
        raise ValueError(
            f"{where}: truth row {i} (frame {df['frame'].iloc[i]}) has an empty or inverted "
            f"box {tuple(boxes[i])}: need x1 > x0 and y1 > y0"
        )
    vis = df["visible"].to_numpy(dtype=float)
    if ((vis < 0) | (vis > 1) | ~np.isfinite(vis)).any():
        i = int(np.flatnonzero((vis < 0) | (vis > 1) | ~np.isfinite(vis))[0])
        raise ValueError(f"{where}: truth row {i}: 'visible' must be in [0, 1], got {vis[i]}")
