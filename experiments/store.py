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
for a sequence's files the hash of the dataset's name, parameters, seed and code
(with the job's, `experiments.code_keys`); for a detector's files the hash of the
detector's name, parameters and own code, and the dataset key. A file whose key
matches is finished work and is never redone (unless ``--force``); every write
goes to a temporary file renamed into place, so a killed run leaves either the
complete old file or the complete new one.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from experiments.manifest import READABLE_VERSIONS, JobEntry, Manifest, ManifestError
from plumbing.atomic import TEMPORARY_NAME, atomic_path, write_bytes, write_json
from plumbing.schema import TIMING_COLUMNS

__all__ = ["ResultStore", "read_table", "stored_key", "write_table"]

KEY_FIELD = b"airprox.key"

#: What a store writes under its root, so all that `ResultStore.claim` removes.
OWNED = (
    "manifest.json",
    "sequences",
    "detections",
    "timings",
    "crops",
    "tables",
    "figures",
    "report.pdf",
    "report.html",
    "outputs.json",
)

#: One path component the store creates from a name (see `experiments.config.NAME_PATTERN`).
_PLAIN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")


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

    def inside(self, *parts: str) -> Path:
        """``root / parts...``, refused unless every part is one plain name and the
        resolved path stays inside the root (a name never writes elsewhere).

        Raises
        ------
        ValueError
            Naming the part and the root.
        """
        for part in parts:
            if not isinstance(part, str) or not _PLAIN.fullmatch(part):
                raise ValueError(
                    f"{part!r} is not a plain file name (letters, digits, '.', '_', '-', not "
                    f"starting with '.' or '-'); it would name a path outside {self.root}"
                )
        path = self.root.joinpath(*parts)
        root = self.root.resolve()
        if not path.resolve().is_relative_to(root):
            raise ValueError(f"{path} resolves outside the output directory {root}")
        return path

    def truth_path(self, sequence: str) -> Path:
        return self.inside("sequences", sequence, "truth.parquet")

    def frames_path(self, sequence: str) -> Path:
        return self.inside("sequences", sequence, "frames.parquet")

    def example_path(self, sequence: str, frame: int) -> Path:
        return self.inside("sequences", sequence, f"example-{frame:06d}.jpg")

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

    def outcome_entry(self, detector: str, sequence: str, key: str) -> JobEntry | None:
        """The manifest entry of a finished (detector, sequence), rebuilt from its
        stored files; None if they are not both there with ``key``.

        The files are the record of finished work: a run killed after writing
        them but before updating the manifest loses nothing.
        """
        if not self.detector_done(detector, sequence, key):
            return None
        timings = read_table(self.timings_path(detector, sequence), TIMING_COLUMNS)
        n_detections = pq.read_metadata(self.detections_path(detector, sequence)).num_rows
        return JobEntry(
            status="ok",
            key=key,
            frames=len(timings),
            detections=n_detections,
            seconds=round(float(timings["seconds"].sum()), 3),
        )

    def target_crops_path(self, sequence: str) -> Path:
        return self.root / "sequences" / sequence / "crops.parquet"

    def crops_path(self, detector: str, sequence: str) -> Path:
        return self.root / "crops" / detector / f"{sequence}.parquet"

    def detections_path(self, detector: str, sequence: str) -> Path:
        return self.inside("detections", detector, f"{sequence}.parquet")

    def timings_path(self, detector: str, sequence: str) -> Path:
        return self.inside("timings", detector, f"{sequence}.parquet")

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

    def remove_stale_temporaries(self) -> list[Path]:
        """Delete the temporaries a killed run left (`plumbing.atomic.TEMPORARY_NAME`:
        only files of that naming, anywhere under the root); return them.

        Call it before a run starts writing: a temporary of a run still going into
        the same directory would be taken too (one run per directory at a time).
        """
        removed = []
        if not self.root.is_dir():
            return removed
        for path in sorted(self.root.rglob("*.tmp")):
            if path.is_file() and not path.is_symlink() and TEMPORARY_NAME.fullmatch(path.name):
                path.unlink()
                removed.append(path)
        return removed

    def owner(self) -> dict[str, Any] | None:
        """The experiment whose manifest this directory holds (name, seed, config
        and dataset), or None if it holds none or an unreadable one (a run rebuilds
        the manifest from the stored files).

        Raises
        ------
        ManifestError
            The manifest is of a version this code does not read: it is not
            overwritten unnoticed.
        """
        try:
            data = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        try:
            manifest = Manifest.from_json(data, str(self.manifest_path))
        except ManifestError:
            if isinstance(data, dict) and (data.get("version") or 1) not in READABLE_VERSIONS:
                raise
            return None
        experiment = manifest.experiment
        return {
            "name": experiment.name,
            "seed": experiment.seed,
            "config": experiment.config,
            "dataset": manifest.dataset.name,
        }

    def claim(self, name: str, dataset: str, source: str, force: bool = False) -> None:
        """Make this directory the store of experiment ``name`` on ``dataset``.

        A directory that holds another experiment's results (another name or
        dataset) is refused, naming that experiment; with ``force`` its results
        are removed first (only what a store writes: `OWNED`), so no stale
        detection files stay beside the new tables.

        Raises
        ------
        ValueError
            The directory belongs to another experiment, or holds a manifest of a
            version this code does not read (`ManifestError`), and ``force`` is False.
        """
        try:
            owner = self.owner()
        except ManifestError:
            if not force:
                raise
            owner = {}  # another version's results: replaced, as --force says
        if owner is None or (owner.get("name"), owner.get("dataset")) == (name, dataset):
            return
        if not force:
            raise ValueError(
                f"output directory {self.root} holds the results of experiment "
                f"{owner.get('name')!r} (dataset {owner.get('dataset')!r}, config "
                f"{owner.get('config')}); refusing to mix experiment {name!r} (dataset "
                f"{dataset!r}, config {source}) into it: give another --out, or --force to "
                "replace its results"
            )
        for entry in OWNED:
            path = self.root / entry
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            elif path.exists() or path.is_symlink():
                path.unlink()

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

    def read_manifest(self) -> Manifest:
        """The stored manifest.

        Raises
        ------
        FileNotFoundError
            There is none.
        ManifestError
            It is not JSON, of a version this code does not read, or misses a field
            (the message names the file and the field).
        """
        text = self.manifest_path.read_text(encoding="utf-8")
        try:
            data = json.loads(text)
        except ValueError as exc:
            raise ManifestError(f"{self.manifest_path}: not JSON: {exc}") from exc
        return Manifest.from_json(data, str(self.manifest_path))

    def write_manifest(self, manifest: Manifest) -> None:
        """Write ``manifest`` atomically."""
        write_json(self.manifest_path, manifest.to_json())
