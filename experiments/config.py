"""Experiment configuration: a TOML file plus command-line options.

A config names the dataset, the detectors and the metrics options of an
experiment; every table and key is checked before any work starts, and an error
names the file, the key and the valid choices::

    [experiment]
    name = "halmstad"            # outputs go to results/<name>/ unless --out is given
    seed = 0

    [dataset]
    name = "halmstad"            # a registered dataset
    [dataset.params]             # overrides of the dataset's Params, by field name
    root = "datasets/data/halmstad"

    [detectors]
    names = "all"                # "all" or a list of registered detector names
    [detectors.params.frame-diff]
    threshold = 20.0             # overrides of that detector's Params
    [detectors.variants.of-ransac]   # an extra detector: a registered one, other params
    base = "of-foe-dbscan"
    params = { foe = { method = "ransac" } }

    [metrics]                    # metrics options (metrics.options.MetricsOptions)
    pr_points = 21
    [metrics.match]              # the matching rule and its parameters (MatchParams)
    rule = "paper"
    [metrics.encounter]          # stable detection m of n, reaction time (EncounterMetricsParams)
    m = 3
    [metrics.aot]                # the AOT encounter scoring (AotMetricsParams; same_track = false)
    same_track = false
    [metrics.daa]                # detect-and-avoid at a matched false-alarm rate (DaaParams)
    enabled = true
    target_false_alarms_per_hour = 0.5

    [run]
    job_timeout_s = 3600.0       # per detector and sequence

    [splits]                     # what `tune` may see (validation) and scores once (test)
    validation = { seeds = [1, 2, 3] }          # simulator worlds differ by seed
    test = { seeds = [0] }                      # real footage: sequences = ["V_AIRPLANE_001", ...]

    [tune]                       # `python -m experiments tune DETECTOR` (TuneOptions)
    trials = 50
    objective = "f_score"        # or "daa": the DAA figure at the matched false-alarm rate
    [tune.space.frame-diff]      # replaces the detector's declared search space
    threshold = { low = 10.0, high = 40.0 }
    merge_px = { choices = [1, 2, 4] }

Without a config the experiment is the paper's: dataset ``sim`` (the 36-sequence
paper grid), every registered detector, named ``paper`` (``paper-quick`` with
``--quick``); ``run all`` then runs ``experiments/configs/daa.toml`` as well.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from plumbing.params import ParamError, make_params, param, validate

DEFAULT_DATASET = "sim"
DEFAULT_NAME = "paper"
#: Metrics options of the default (paper) experiment, as written out in
#: ``experiments/configs/paper.toml``: the paper's counting convention, targets
#: narrower than 8 px "don't care" (`metrics.matching.MatchParams.min_target_px`;
#: the evidence is in the README, "What it finds"). A config file states its own.
DEFAULT_METRICS: dict[str, Any] = {"match": {"min_target_px": 8.0}}

#: What a name that becomes a file or directory name may hold: no separators, no
#: ``..``, nothing a shell or another OS would treat specially.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")
#: `NAME_PATTERN` in words.
PLAIN_NAME = (
    "a plain file name: letters, digits, '.', '_' or '-', not starting with '.' or '-' "
    "(it names a directory of results)"
)


def _plain(name: object) -> bool:
    return isinstance(name, str) and NAME_PATTERN.fullmatch(name) is not None


def _distinct(values: tuple[Any, ...]) -> bool:
    return len(values) > 0 and len(set(values)) == len(values)


def _copy(table: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _copy(v) if isinstance(v, Mapping) else v for k, v in table.items()}


class ConfigError(ValueError):
    """A config file or option is invalid; the message names what and where."""


@dataclass(frozen=True)
class Split:
    """The sequences of one split: the dataset made with each seed, optionally only
    the listed sequence ids (real footage, whose clips do not change with the seed).

    Attributes
    ----------
    seeds : tuple of int
        Dataset seeds (on the simulator each seed is another world).
    sequences : tuple of str or None
        Sequence ids to keep; None keeps every sequence of the dataset.
    """

    seeds: tuple[int, ...] = param(integer=True, each=True)
    sequences: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        validate(
            self,
            [
                ("seeds", lambda: _distinct(self.seeds), "a non-empty list of distinct integers"),
                (
                    "sequences",
                    lambda: self.sequences is None or _distinct(self.sequences),
                    "a non-empty list of distinct sequence ids (or absent: every sequence)",
                ),
            ],
        )

    def describe(self) -> str:
        text = f"seed{'s' * (len(self.seeds) > 1)} {', '.join(map(str, self.seeds))}"
        if self.sequences is not None:
            text += f", sequences {', '.join(self.sequences)}"
        return text

    def overlap(self, other: Split) -> list[str]:
        """What this split shares with ``other``: ``"seed S"`` or ``"seed S sequence X"``."""
        shared = []
        for seed in sorted(set(self.seeds) & set(other.seeds)):
            if self.sequences is None or other.sequences is None:
                shared.append(f"seed {seed}")
            else:
                common = sorted(set(self.sequences) & set(other.sequences))
                shared += [f"seed {seed} sequence {s}" for s in common]
        return shared


@dataclass(frozen=True)
class Splits:
    """Validation (what `tune` sees) and test (scored once, after tuning) splits.

    Defaults: simulator seeds 1-3 for validation and seed 0 for test (README, "Tuning"). A
    ``[splits]`` table overrides them by key (``validation = { seeds = [4] }``).
    """

    validation: Split = Split((1, 2, 3))
    test: Split = Split((0,))

    def __post_init__(self) -> None:
        validate(self, self._checks())

    def _checks(self) -> Iterator[tuple[str, bool, str]]:
        # A generator: the words name what the two splits share.
        shared = self.validation.overlap(self.test)
        yield (
            "validation",
            not shared,
            f"disjoint from [splits] test ({self.test.describe()}), but both hold "
            f"{', '.join(shared)}: tuning must not see the test split",
        )


@dataclass(frozen=True)
class TuneOptions:
    """The config's ``[tune]`` table (``python -m experiments tune``).

    Attributes
    ----------
    trials : int
        Finished trials the study aims at (``--trials`` overrides), default 50.
    objective : {"f_score", "daa"}
        ``f_score``: F on the paper protocol (Eq. 8, counts pooled over the
        validation split, the config's ``[metrics.match]``); ``daa``: the
        ``daa_metric`` of the detect-and-avoid evaluation at the matched
        false-alarm rate (``[metrics.daa]``; needs intruder-free footage).
    daa_metric : {"aot_edr", "stable_early_rate"}
        The DAA figure maximised with ``objective = "daa"``.
    batch : int
        Trials asked of the sampler at once and run together (each rendered
        sequence is given to every trial of the batch), default 4. The trials of a
        study depend on the seed and on the batch. Measured on the quick profile
        (cmo-hmm, 8 trials on seed 1's 9 ocean clear-sky encounters, 2 workers,
        2026-12-18, load 19-21 on 2 shared cores): CPU per 8 trials 46.1 s at
        batch 2, 44.4 s at 4, 42.0 s at 8 (20.9, 21.6, 22.9 trials/min at two
        full cores); wall 2.09, 2.53, 2.86 trials/min. Past 4 the gain is 6 %,
        while the seeded constant-liar TPE updates its model half as often (6
        times in 50 trials at 8), so 4.
    seed : int
        Seed of the TPE sampler, default 0.
    space : dict of str to dict
        Per detector, a search space replacing the declared one
        (`plumbing.params.parse_space`).
    """

    trials: int = param(50, integer=True, ge=1)
    objective: str = param("f_score", choices=("f_score", "daa"))
    daa_metric: str = param("aot_edr", choices=("aot_edr", "stable_early_rate"))
    batch: int = param(4, integer=True, ge=1)
    seed: int = param(0, integer=True)
    space: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        validate(self)


# --- The tables of a config file ----------------------------------------------------
#
# Each table is a frozen dataclass whose fields are its keys, read with
# `plumbing.params.make_params`: an unknown key, a value of the wrong type and a
# value outside its declared range are refused with one message format, prefixed
# with the file and the table (``exp.toml: [run]: RunTable.job_timeout_s: must be
# > 0, got 0.0``). ``[splits]`` and ``[tune]`` are read into `Splits` and
# `TuneOptions` directly; ``[metrics]`` into `metrics.options.MetricsOptions` by
# `experiments.scoring.metrics_options`.


@dataclass(frozen=True)
class ExperimentTable:
    """The ``[experiment]`` table: the experiment's name (a directory name) and seed."""

    name: str = DEFAULT_NAME
    seed: int = param(0, integer=True)

    def __post_init__(self) -> None:
        validate(self, [("name", lambda: _plain(self.name), PLAIN_NAME)])


@dataclass(frozen=True)
class DatasetTable:
    """The ``[dataset]`` table: a registered dataset's name and its Params overrides."""

    name: str = DEFAULT_DATASET
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class VariantTable:
    """One ``[detectors.variants.NAME]`` table: a registered detector, other Params.

    ``base`` has no valid default (``""``: not given); `parse_config` requires it.
    """

    base: str = ""
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DetectorsTable:
    """The ``[detectors]`` table.

    Attributes
    ----------
    names : "all" or tuple of str
        The detectors to run; ``"all"``: every registered one and every variant.
    params : dict of str to dict
        Per-detector Params overrides (``[detectors.params.NAME]``).
    variants : dict of str to VariantTable
        Extra detectors (``[detectors.variants.NAME]``).
    """

    names: str | tuple[str, ...] = "all"
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    variants: dict[str, VariantTable] = field(default_factory=dict)

    def __post_init__(self) -> None:
        validate(
            self,
            [
                (
                    "names",
                    lambda: self.names == "all" or (isinstance(self.names, tuple) and self.names),
                    '"all" or a non-empty list of detector names',
                )
            ],
        )


@dataclass(frozen=True)
class RunTable:
    """The ``[run]`` table."""

    job_timeout_s: float = param(3600.0, gt=0)

    def __post_init__(self) -> None:
        validate(self)


#: The tables of a config file, by name (``metrics``: a free table, see above).
TABLES: dict[str, type | None] = {
    "experiment": ExperimentTable,
    "dataset": DatasetTable,
    "detectors": DetectorsTable,
    "metrics": None,
    "run": RunTable,
    "splits": Splits,
    "tune": TuneOptions,
}


@dataclass(frozen=True)
class ExperimentConfig:
    """What to run, before names are resolved against the registries.

    Attributes
    ----------
    name : str
        Experiment name: outputs go to ``results/<name>/`` by default.
    seed : int
        Seeds the dataset and every detector.
    dataset : str
        Registered dataset name.
    dataset_params : dict
        Overrides of the dataset's Params.
    detectors : tuple of str or None
        Detector names; None means every registered detector.
    detector_params : dict of str to dict
        Per-detector Params overrides.
    variants : dict of str to (str, dict)
        Extra detectors: name to (registered base detector, Params overrides), for
        ablations and parameter sweeps. ``names = "all"`` runs them too.
    metrics : dict
        Metrics options (matching rule, ...), checked by `experiments.scoring`;
        default `DEFAULT_METRICS` (the paper's counting).
    job_timeout_s : float
        Time limit of one detector on one sequence, seconds.
    source : str
        Where the config came from (a file name, or "defaults"), for messages.
    splits : Splits
        Validation and test splits (``[splits]``); ``run`` uses ``seed``, ``tune``
        the splits.
    tune : TuneOptions
        The ``[tune]`` table.
    """

    name: str = DEFAULT_NAME
    seed: int = param(0, integer=True)
    dataset: str = DEFAULT_DATASET
    dataset_params: dict[str, Any] = field(default_factory=dict)
    detectors: tuple[str, ...] | None = None
    detector_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    variants: dict[str, tuple[str, dict[str, Any]]] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=lambda: _copy(DEFAULT_METRICS))
    job_timeout_s: float = param(3600.0, gt=0)
    source: str = "defaults"
    splits: Splits = field(default_factory=Splits)
    tune: TuneOptions = field(default_factory=TuneOptions)

    def __post_init__(self) -> None:
        validate(self)

    def with_options(
        self,
        *,
        detectors: tuple[str, ...] | None = None,
        seed: int | None = None,
        quick: bool = False,
    ) -> ExperimentConfig:
        """Apply command-line options: detector names, ``--seed``, ``--quick``.

        ``--quick`` applies the dataset's ``quick_params`` (`quick_params`).

        Raises
        ------
        ConfigError
            With ``quick``, for an unknown dataset or one without a quick version.
        """
        config = self
        if detectors is not None:
            config = replace(config, detectors=detectors)
        if seed is not None:
            config = replace(config, seed=seed)
        if quick:
            config = replace(
                config,
                name=f"{config.name}-quick",
                dataset_params={**config.dataset_params, **quick_params(config)},
            )
        return config


def quick_params(config: ExperimentConfig) -> dict[str, Any]:
    """The ``Params`` overrides of the quick version of ``config``'s dataset: the
    class attribute ``quick_params`` a dataset declares (see `datasets.registry`).

    Raises
    ------
    ConfigError
        The dataset is unknown, or declares no quick version.
    """
    from datasets.registry import registry
    from plumbing.plugins import PluginError

    try:
        cls = registry.get(config.dataset)
    except PluginError as exc:
        raise ConfigError(f"{config.source}: {exc}") from exc
    overrides = getattr(cls, "quick_params", None)
    if not isinstance(overrides, Mapping):
        raise ConfigError(
            f"{config.source}: --quick: dataset {config.dataset!r} has no quick version (its "
            "class declares no quick_params, the Params overrides of a small, short run); "
            "run it without --quick, or make it small with [dataset.params]"
        )
    return _copy(overrides)


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and check an experiment config file.

    Raises
    ------
    ConfigError
        The file cannot be read, is not valid TOML, has an unknown table or key
        or a value of the wrong type; the message names the file and key.
    """
    path = Path(path)
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"config file {path} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"config file {path} is not valid TOML: {exc}") from None
    return parse_config(data, source=str(path))


def parse_config(data: Mapping[str, Any], source: str) -> ExperimentConfig:
    """Check a config already parsed from TOML and turn it into `ExperimentConfig`.

    Raises
    ------
    ConfigError
        An unknown table or key, a value of the wrong type or outside its range;
        the message names ``source``, the table and the key (and the valid names).
    """
    unknown = sorted(set(data) - set(TABLES))
    if unknown:
        raise ConfigError(
            f"{source}: unknown table [{unknown[0]}]; valid tables: {', '.join(sorted(TABLES))}"
        )
    for table in TABLES:
        if not isinstance(data.get(table, {}), Mapping):
            raise ConfigError(f"{source}: [{table}] must be a table, got {data[table]!r}")
    experiment = _read(ExperimentTable, data, "experiment", source)
    dataset = _read(DatasetTable, data, "dataset", source)
    detectors = _read(DetectorsTable, data, "detectors", source)
    run = _read(RunTable, data, "run", source)
    for variant, table in detectors.variants.items():
        where = f"{source}: [detectors.variants.{variant}]"
        check_name(variant, f"{where}: variant name")
        if not table.base:
            raise ConfigError(f'{where}: VariantTable.base: must be given: base = "<detector>"')
    return ExperimentConfig(
        splits=_read(Splits, data, "splits", source),
        tune=_read(TuneOptions, data, "tune", source),
        name=experiment.name,
        seed=experiment.seed,
        dataset=dataset.name,
        dataset_params=dict(dataset.params),
        detectors=None if detectors.names == "all" else detectors.names,
        detector_params={k: dict(v) for k, v in detectors.params.items()},
        variants={k: (v.base, dict(v.params)) for k, v in detectors.variants.items()},
        metrics=dict(data.get("metrics", {})),
        job_timeout_s=run.job_timeout_s,
        source=source,
    )


def _read(cls: type, data: Mapping[str, Any], table: str, source: str) -> Any:
    """The table ``table`` of ``data`` as ``cls`` (defaults for absent keys)."""
    try:
        return make_params(cls, data.get(table, {}), where=f"{source}: [{table}]")
    except ParamError as exc:
        raise ConfigError(str(exc)) from None


def check_name(name: str, what: str) -> str:
    """Check that ``name`` is safe as one file or directory name; return it.

    Experiment, variant, detector and sequence names become paths under the
    output directory, so none may hold a separator or be ``.`` / ``..``.

    Raises
    ------
    ConfigError
        Naming ``what`` and the allowed characters.
    """
    if not _plain(name):
        raise ConfigError(f"{what} {name!r} must be {PLAIN_NAME}")
    return name
