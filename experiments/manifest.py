"""The manifest of an experiment directory, typed: what ran, with which parameters
and code, and how each job went.

`Manifest` is what the runner builds and updates, the store writes and reads
(``manifest.json``) and scoring turns into the report's run details. The JSON
carries a ``version`` field (`MANIFEST_VERSION`). A manifest of version 1 (the
untyped dicts before the field existed, recognised by its top-level
``code_version``) is read: it differs only in having no per-detector code hash.
Any other version, or a manifest that misses a field, is refused with
`ManifestError`, naming the file, the field and the versions that can be read.

>>> entry = JobEntry(status="pending", key="abc")
>>> entry.to_json()
{'status': 'pending', 'key': 'abc'}
>>> JobEntry.from_json({"status": "ok", "frames": 3}, "m.json: jobs['d/s']").frames
3
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

#: The version `Manifest.to_json` writes.
MANIFEST_VERSION = 2
#: The versions `Manifest.from_json` reads.
READABLE_VERSIONS = (1, 2)


class ManifestError(ValueError):
    """A manifest that cannot be read: another version, or a missing or bad field."""


def _get(data: Any, name: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(data, dict):
        raise ManifestError(f"{where}: expected a JSON object, got {type(data).__name__}")
    if name not in data:
        raise ManifestError(f"{where}: missing field {name!r}")
    value = data[name]
    if not isinstance(value, kind):
        names = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
        raise ManifestError(f"{where}.{name}: expected {names}, got {value!r}")
    return value


@dataclass(frozen=True)
class ExperimentEntry:
    """The experiment: its name, seed and the config file it came from."""

    name: str
    seed: int
    config: str

    @classmethod
    def from_json(cls, data: Any, where: str) -> ExperimentEntry:
        return cls(
            _get(data, "name", str, where),
            _get(data, "seed", int, where),
            _get(data, "config", str, where),
        )


@dataclass(frozen=True)
class DatasetEntry:
    """The dataset: name, parameters (and their hash), cache key, code hash, the
    group columns of its tables, its sequences and their meta data."""

    name: str
    params: dict[str, Any]
    params_hash: str
    key: str
    code: str
    group_columns: tuple[str, ...]
    sequences: tuple[str, ...]
    meta: dict[str, dict[str, Any]]

    def to_json(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        return {**out, "group_columns": list(self.group_columns), "sequences": list(self.sequences)}

    @classmethod
    def from_json(cls, data: Any, where: str, code: str | None = None) -> DatasetEntry:
        return cls(
            name=_get(data, "name", str, where),
            params=_get(data, "params", dict, where),
            params_hash=_get(data, "params_hash", str, where),
            key=_get(data, "key", str, where),
            code=code if code is not None else _get(data, "code", str, where),
            group_columns=tuple(_get(data, "group_columns", list, where)),
            sequences=tuple(_get(data, "sequences", list, where)),
            meta=_get(data, "meta", dict, where),
        )


@dataclass(frozen=True)
class DetectorEntry:
    """A detector of the experiment: parameters (and their hash), the registered
    detector it instantiates, where it comes from, its code hash and cache key."""

    params: dict[str, Any]
    params_hash: str
    base: str
    source: str
    code: str
    key: str

    def to_json(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_json(cls, data: Any, where: str, version: int) -> DetectorEntry:
        return cls(
            params=_get(data, "params", dict, where),
            params_hash=_get(data, "params_hash", str, where),
            base=_get(data, "base", str, where),
            source=_get(data, "source", str, where),
            code=_get(data, "code", str, where) if version >= 2 else "",
            key=_get(data, "key", str, where),
        )


@dataclass(frozen=True)
class JobEntry:
    """How one (detector, sequence) went: ``pending``, ``ok`` (with frames,
    detections and seconds), or failed/timed out (with error and traceback)."""

    status: str
    key: str | None = None
    frames: int | None = None
    detections: int | None = None
    seconds: float | None = None
    error: str | None = None
    traceback: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {f.name: v for f in fields(self) if (v := getattr(self, f.name)) is not None}

    @classmethod
    def from_json(cls, data: Any, where: str) -> JobEntry:
        _get(data, "status", str, where)
        unknown = set(data) - {f.name for f in fields(cls)}
        if unknown:
            raise ManifestError(f"{where}: unknown field(s) {sorted(unknown)}")
        return cls(**data)


@dataclass(frozen=True)
class ErrorEntry:
    """A sequence that could not be read: the error and its traceback."""

    error: str
    traceback: str = ""

    @classmethod
    def from_json(cls, data: Any, where: str) -> ErrorEntry:
        traceback = data.get("traceback", "") if isinstance(data, dict) else ""
        return cls(_get(data, "error", str, where), traceback or "")


@dataclass(frozen=True)
class Manifest:
    """Everything ``manifest.json`` holds.

    The mappings are updated in place while a run goes on (`jobs`, `warnings`,
    `dataset_errors`); the entries themselves are frozen.
    """

    experiment: ExperimentEntry
    dataset: DatasetEntry
    detectors: dict[str, DetectorEntry]
    metrics: dict[str, Any]
    jobs: dict[str, JobEntry] = field(default_factory=dict)
    failed_to_load: dict[str, str] = field(default_factory=dict)
    warnings: dict[str, list[str]] = field(default_factory=dict)
    dataset_errors: dict[str, ErrorEntry] = field(default_factory=dict)
    version: int = MANIFEST_VERSION

    def to_json(self) -> dict[str, Any]:
        return {
            "version": self.version,
            "experiment": asdict(self.experiment),
            "dataset": self.dataset.to_json(),
            "detectors": {name: entry.to_json() for name, entry in self.detectors.items()},
            "failed_to_load": dict(self.failed_to_load),
            "metrics": self.metrics,
            "jobs": {entry_id: entry.to_json() for entry_id, entry in self.jobs.items()},
            "warnings": dict(self.warnings),
            "dataset_errors": {
                s: {"error": e.error, "traceback": e.traceback}
                for s, e in self.dataset_errors.items()
            },
        }

    @classmethod
    def from_json(cls, data: Any, where: str) -> Manifest:
        """Read a parsed ``manifest.json``; ``where`` names the file in errors.

        Raises
        ------
        ManifestError
            An unreadable version (the message names it and the readable ones) or
            a missing or mistyped field (named with its path).
        """
        if not isinstance(data, dict):
            raise ManifestError(f"{where}: expected a JSON object, got {type(data).__name__}")
        # Version 1 had no version field; it is recognised by its code_version.
        version = data.get("version", 1 if "code_version" in data else None)
        if version not in READABLE_VERSIONS:
            found = "no version field" if version is None else f"version {version!r}"
            raise ManifestError(
                f"{where}: manifest has {found}; this airprox reads versions "
                f"{', '.join(map(str, READABLE_VERSIONS))}: run the experiment again into a new "
                "--out directory (or with --force to replace these results)"
            )
        dataset_code = _get(data, "code_version", str, where) if version == 1 else None
        detectors = _get(data, "detectors", dict, where)
        jobs = _get(data, "jobs", dict, where)
        return cls(
            experiment=ExperimentEntry.from_json(
                _get(data, "experiment", dict, where), f"{where}: experiment"
            ),
            dataset=DatasetEntry.from_json(
                _get(data, "dataset", dict, where), f"{where}: dataset", dataset_code
            ),
            detectors={
                name: DetectorEntry.from_json(entry, f"{where}: detectors[{name!r}]", version)
                for name, entry in detectors.items()
            },
            metrics=_get(data, "metrics", dict, where),
            jobs={
                entry_id: JobEntry.from_json(entry, f"{where}: jobs[{entry_id!r}]")
                for entry_id, entry in jobs.items()
            },
            failed_to_load=dict(data.get("failed_to_load", {})),
            warnings=dict(data.get("warnings", {})),
            dataset_errors={
                s: ErrorEntry.from_json(e, f"{where}: dataset_errors[{s!r}]")
                for s, e in data.get("dataset_errors", {}).items()
            },
            version=MANIFEST_VERSION,
        )
