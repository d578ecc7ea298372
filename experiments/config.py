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

    [metrics]                    # metrics options (reports.results.MetricsOptions)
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
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

DEFAULT_DATASET = "sim"
DEFAULT_NAME = "paper"
#: Metrics options of the default (paper) experiment, as written out in
#: ``experiments/configs/paper.toml``: the paper's counting convention, targets
#: narrower than 8 px "don't care" (`metrics.matching.MatchParams.min_target_px`;
#: the evidence is in the README, "What it finds"). A config file states its own.
DEFAULT_METRICS: dict[str, Any] = {"match": {"min_target_px": 8.0}}

#: Valid keys of each table; the values say what the key holds.
SCHEMA: dict[str, dict[str, str]] = {
    "experiment": {"name": "a string", "seed": "an integer"},
    "dataset": {"name": "a string", "params": "a table"},
    "detectors": {
        "names": '"all" or a list of strings',
        "params": "a table of tables",
        "variants": "a table of tables",
    },
    "metrics": {},  # checked against the metrics options by name (see experiments.scoring)
    "run": {"job_timeout_s": "a number"},
    "splits": {"validation": "a table", "test": "a table"},
    "tune": {
        "trials": "an integer",
        "objective": '"f_score" or "daa"',
        "daa_metric": '"aot_edr" or "stable_early_rate"',
        "batch": "an integer",
        "seed": "an integer",
        "space": "a table of tables",
    },
}

#: What a name that becomes a file or directory name may hold: no separators, no
#: ``..``, nothing a shell or another OS would treat specially.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")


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

    seeds: tuple[int, ...]
    sequences: tuple[str, ...] | None = None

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

    Defaults: simulator seeds 1-3 for validation and seed 0 for test (README, "Tuning").
    """

    validation: Split = Split((1, 2, 3))
    test: Split = Split((0,))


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
        sequence is given to every trial of the batch), default 2. The trials of a
        study depend on the seed and on the batch.
    seed : int
        Seed of the TPE sampler, default 0.
    space : dict of str to dict
        Per detector, a search space replacing the declared one
        (`plumbing.params.parse_space`).
    """

    trials: int = 50
    objective: str = "f_score"
    daa_metric: str = "aot_edr"
    batch: int = 2
    seed: int = 0
    space: dict[str, dict[str, Any]] = field(default_factory=dict)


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
    seed: int = 0
    dataset: str = DEFAULT_DATASET
    dataset_params: dict[str, Any] = field(default_factory=dict)
    detectors: tuple[str, ...] | None = None
    detector_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    variants: dict[str, tuple[str, dict[str, Any]]] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=lambda: _copy(DEFAULT_METRICS))
    job_timeout_s: float = 3600.0
    source: str = "defaults"
    splits: Splits = field(default_factory=Splits)
    tune: TuneOptions = field(default_factory=TuneOptions)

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
    """Check a config already parsed from TOML and turn it into `ExperimentConfig`."""
    _check_keys(data, set(SCHEMA), source, "top level")
    for table, keys in SCHEMA.items():
        value = data.get(table, {})
        if not isinstance(value, Mapping):
            raise ConfigError(f"{source}: [{table}] must be a table, got {value!r}")
        if keys:
            _check_keys(value, set(keys), source, f"[{table}]")

    experiment = data.get("experiment", {})
    dataset = data.get("dataset", {})
    detectors = data.get("detectors", {})
    run = data.get("run", {})

    name = _typed(experiment, "name", str, DEFAULT_NAME, source, "experiment")
    check_name(name, f"{source}: [experiment] name")
    seed = _typed(experiment, "seed", int, 0, source, "experiment")
    dataset_name = _typed(dataset, "name", str, DEFAULT_DATASET, source, "dataset")
    dataset_params = dict(_typed(dataset, "params", Mapping, {}, source, "dataset"))

    names = detectors.get("names", "all")
    if names == "all":
        detector_names = None
    elif isinstance(names, list) and names and all(isinstance(n, str) for n in names):
        detector_names = tuple(names)
    else:
        raise ConfigError(
            f'{source}: [detectors] names must be "all" or a non-empty list of detector '
            f"names, got {names!r}"
        )
    detector_params = _typed(detectors, "params", Mapping, {}, source, "detectors")
    for det, overrides in detector_params.items():
        if not isinstance(overrides, Mapping):
            raise ConfigError(
                f"{source}: [detectors.params.{det}] must be a table of parameter overrides, "
                f"got {overrides!r}"
            )
    variants = {}
    for variant, table in _typed(detectors, "variants", Mapping, {}, source, "detectors").items():
        where = f"[detectors.variants.{variant}]"
        check_name(variant, f"{source}: {where}: variant name")
        if not isinstance(table, Mapping):
            raise ConfigError(f"{source}: {where} must be a table with base and params")
        _check_keys(table, {"base", "params"}, source, where)
        base, overrides = table.get("base"), table.get("params", {})
        if not isinstance(base, str):
            raise ConfigError(f'{source}: {where} needs base = "<registered detector>"')
        if not isinstance(overrides, Mapping):
            raise ConfigError(f"{source}: {where} params must be a table, got {overrides!r}")
        variants[variant] = (base, dict(overrides))
    timeout = _typed(run, "job_timeout_s", (int, float), 3600.0, source, "run")
    if not timeout > 0:
        raise ConfigError(f"{source}: [run] job_timeout_s must be > 0, got {timeout!r}")
    splits = parse_splits(data.get("splits", {}), source)
    tune = parse_tune(data.get("tune", {}), source)
    return ExperimentConfig(
        splits=splits,
        tune=tune,
        name=name,
        seed=seed,
        dataset=dataset_name,
        dataset_params=dataset_params,
        detectors=detector_names,
        detector_params={k: dict(v) for k, v in detector_params.items()},
        variants=variants,
        metrics=dict(data.get("metrics", {})),
        job_timeout_s=float(timeout),
        source=source,
    )


def parse_splits(table: Mapping[str, Any], source: str) -> Splits:
    """`Splits` from a ``[splits]`` table; missing splits keep their defaults.

    Raises
    ------
    ConfigError
        A split that is not ``{seeds = [...], sequences = [...]}``, or a validation
        split that overlaps the test split (the message names both).
    """
    default = Splits()
    splits = {}
    for name in ("validation", "test"):
        where = f"{source}: [splits] {name}"
        if name not in table:
            splits[name] = getattr(default, name)
            continue
        entry = table[name]
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{where} must be a table {{seeds = [...], sequences = [...]}}")
        _check_keys(entry, {"seeds", "sequences"}, source, f"[splits] {name}")
        seeds = entry.get("seeds", getattr(default, name).seeds)
        if (
            not isinstance(seeds, list | tuple)
            or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
            or len(set(seeds)) != len(seeds)
        ):
            raise ConfigError(
                f"{where}: seeds must be a non-empty list of distinct integers, got {seeds!r}"
            )
        sequences = entry.get("sequences")
        if sequences is not None and (
            not isinstance(sequences, list)
            or not sequences
            or not all(isinstance(s, str) for s in sequences)
            or len(set(sequences)) != len(sequences)
        ):
            raise ConfigError(
                f"{where}: sequences must be a non-empty list of distinct sequence ids, "
                f"got {sequences!r}"
            )
        splits[name] = Split(tuple(seeds), None if sequences is None else tuple(sequences))
    shared = splits["validation"].overlap(splits["test"])
    if shared:
        raise ConfigError(
            f"{source}: [splits] validation ({splits['validation'].describe()}) overlaps "
            f"[splits] test ({splits['test'].describe()}): both hold {', '.join(shared)}; "
            "tuning must not see the test split"
        )
    return Splits(**splits)


def parse_tune(table: Mapping[str, Any], source: str) -> TuneOptions:
    """`TuneOptions` from a ``[tune]`` table, checked by key, type and value."""
    if not table:
        return TuneOptions()
    trials = _typed(table, "trials", int, 50, source, "tune")
    batch = _typed(table, "batch", int, 2, source, "tune")
    seed = _typed(table, "seed", int, 0, source, "tune")
    objective = _typed(table, "objective", str, "f_score", source, "tune")
    daa_metric = _typed(table, "daa_metric", str, "aot_edr", source, "tune")
    space = _typed(table, "space", Mapping, {}, source, "tune")
    for key, value, valid in (
        ("objective", objective, ("f_score", "daa")),
        ("daa_metric", daa_metric, ("aot_edr", "stable_early_rate")),
    ):
        if value not in valid:
            raise ConfigError(
                f"{source}: [tune] {key} {value!r} is not one of {', '.join(map(repr, valid))}"
            )
    for key, value in (("trials", trials), ("batch", batch)):
        if value < 1:
            raise ConfigError(f"{source}: [tune] {key} must be >= 1, got {value}")
    for det, entries in space.items():
        if not isinstance(entries, Mapping):
            raise ConfigError(
                f"{source}: [tune.space.{det}] must be a table of search ranges, got {entries!r}"
            )
    return TuneOptions(
        trials=trials,
        objective=objective,
        daa_metric=daa_metric,
        batch=batch,
        seed=seed,
        space={k: _copy(v) for k, v in space.items()},
    )


def check_name(name: str, what: str) -> str:
    """Check that ``name`` is safe as one file or directory name; return it.

    Experiment, variant, detector and sequence names become paths under the
    output directory, so none may hold a separator or be ``.`` / ``..``.

    Raises
    ------
    ConfigError
        Naming ``what`` and the allowed characters.
    """
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ConfigError(
            f"{what} {name!r} must be a plain file name: letters, digits, '.', '_' or '-', "
            "not starting with '.' or '-' (it names a directory of results)"
        )
    return name


def _check_keys(table: Mapping[str, Any], valid: set[str], source: str, where: str) -> None:
    unknown = sorted(set(table) - valid)
    if unknown:
        valid_keys = ", ".join(sorted(valid))
        raise ConfigError(
            f"{source}: unknown key {unknown[0]!r} in {where}; valid keys: {valid_keys}"
        )


def _typed(
    table: Mapping[str, Any], key: str, kind: Any, default: Any, source: str, where: str
) -> Any:
    if key not in table:
        return default
    value = table[key]
    if (isinstance(value, bool) and kind is not bool) or not isinstance(value, kind):
        expected = SCHEMA[where][key]
        raise ConfigError(
            f"{source}: [{where}] {key} must be {expected}, got {type(value).__name__} {value!r}"
        )
    return value
