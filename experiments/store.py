"""The result store: Parquet files under ``results/<experiment>/``, written atomically.

Layout::

    manifest.json                      what ran, with which parameters, and how it went
    sequences/<sequence>/truth.parquet     ground truth of the sequence
    sequences/<sequence>/frames.parquet    sequence, frame, t: every frame decoded
    sequences/<sequence>/example-<frame>.jpg   one frame, for the report's example figures
    sequences/<sequence>/crops.parquet     a crop of each target (gallery of misses)
    crops/<detector>/<sequence>.parquet    the detector's best false-alarm crops
    detections/<detector>/<sequence>.parquet
    timings/<detector>/<sequence>.parquet
    tables/  figures/  report.pdf      derived from the above by `report`

Every Parquet file carries its cache key in the schema metadata (``airprox.key``):
for a detector's files the hash of the detector's name, parameters and code, the
dataset's config and the project's code version; for a sequence's files the
dataset's. A file whose key matches is finished work and is never redone (unless
``--force``); every write goes to a temporary file renamed into place, so a killed
run leaves either the complete old file or the complete new one.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from reports.atomic import atomic_path, write_bytes, write_json, write_text

__all__ = ["ResultStore", "atomic_path", "write_bytes", "write_json", "write_table", "write_text"]

KEY_FIELD = b"airprox.key"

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
FRAME_COLUMNS: dict[str, str] = {"sequence": "str", "frame": "int64", "t": "float64"}


def write_table(path: Path, df: pd.DataFrame, key: str) -> None:
    """Write ``df`` to Parquet at ``path`` atomically, tagged with cache ``key``."""
    table = pa.Table.from_pandas(df, preserve_index=False)
    metadata = dict(table.schema.metadata or {})
    metadata[KEY_FIELD] = key.encode()
    table = table.replace_schema_metadata(metadata)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def stored_key(path: Path) -> str | None:
    """The cache key of a stored Parquet file, or None if it is missing or unreadable."""
    try:
        metadata = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowException):
        return None
    key = metadata.get(KEY_FIELD)
    return key.decode() if key is not None else None


def read_table(path: Path, columns: dict[str, str]) -> pd.DataFrame:
    """Read a stored table with the given column dtypes."""
    df = pq.read_table(path).to_pandas()
    return df[list(columns)].astype(columns)


class ResultStore:
    """Paths and reads/writes of one experiment's results directory."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    # -- paths -------------------------------------------------------------------
    @property
    def manifest_path(self) -> Path:
        return self.root / "manifest.json"

    def truth_path(self, sequence: str) -> Path:
        return self.root / "sequences" / sequence / "truth.parquet"

    def frames_path(self, sequence: str) -> Path:
        return self.root / "sequences" / sequence / "frames.parquet"

    def example_path(self, sequence: str, frame: int) -> Path:
        return self.root / "sequences" / sequence / f"example-{frame:06d}.jpg"

    def write_example(self, sequence: str, frame: int, jpeg: bytes) -> None:
        """Store the example frame of ``sequence`` (replacing any other frame's)."""
        path = self.example_path(sequence, frame)
        write_bytes(path, jpeg)
        for old in path.parent.glob("example-*.jpg"):
            if old != path:
                old.unlink()

    def example(self, sequence: str) -> tuple[int, Path] | None:
        """The stored example frame of ``sequence``: its index and file, if any."""
        for path in sorted((self.root / "sequences" / sequence).glob("example-*.jpg")):
            return int(path.stem.split("-")[1]), path
        return None

    def outcome_entry(self, detector: str, sequence: str, key: str) -> dict | None:
        """The manifest entry of a finished (detector, sequence), rebuilt from its
        stored files; None if they are not both there with ``key``.

        The files are the record of finished work: a run killed after writing
        them but before updating the manifest loses nothing.
        """
        if not self.detector_done(detector, sequence, key):
            return None
        timings = read_table(self.timings_path(detector, sequence), TIMING_COLUMNS)
        n_detections = pq.read_metadata(self.detections_path(detector, sequence)).num_rows
        return {
            "key": key,
            "status": "ok",
            "frames": len(timings),
            "detections": n_detections,
            "seconds": round(float(timings["seconds"].sum()), 3),
        }

    def target_crops_path(self, sequence: str) -> Path:
        return self.root / "sequences" / sequence / "crops.parquet"

    def crops_path(self, detector: str, sequence: str) -> Path:
        return self.root / "crops" / detector / f"{sequence}.parquet"

    def detections_path(self, detector: str, sequence: str) -> Path:
        return self.root / "detections" / detector / f"{sequence}.parquet"

    def timings_path(self, detector: str, sequence: str) -> Path:
        return self.root / "timings" / detector / f"{sequence}.parquet"

    @property
    def tables_dir(self) -> Path:
        return self.root / "tables"

    @property
    def figures_dir(self) -> Path:
        return self.root / "figures"

    @property
    def report_path(self) -> Path:
        return self.root / "report.pdf"

    # -- state -------------------------------------------------------------------
    def check_writable(self) -> None:
        """Create the directory and prove it is writable, or raise `OSError`."""
        self.root.mkdir(parents=True, exist_ok=True)
        write_bytes(self.root / ".write-test", b"ok")
        (self.root / ".write-test").unlink()

    def sequence_done(self, sequence: str, key: str) -> bool:
        """Truth and frames of ``sequence`` are stored under ``key``."""
        return (
            stored_key(self.truth_path(sequence)) == key
            and stored_key(self.frames_path(sequence)) == key
        )

    def detector_done(self, detector: str, sequence: str, key: str) -> bool:
        """Detections and timings of ``detector`` on ``sequence`` are stored under ``key``.

        Timings are written first and detections last, so stored detections with
        the key mean the pair is complete.
        """
        return (
            stored_key(self.timings_path(detector, sequence)) == key
            and stored_key(self.detections_path(detector, sequence)) == key
        )

    def read_manifest(self) -> dict[str, Any]:
        """The stored manifest; raises `FileNotFoundError` if there is none."""
        with self.manifest_path.open(encoding="utf-8") as handle:
            return json.load(handle)
