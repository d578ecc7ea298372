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
    [metrics.encounter]          # stable detection m of n, reaction time (EncounterParams)
    m = 3
    [metrics.aot]                # the AOT encounter scoring (AotParams; same_track = false)
    same_track = false
    [metrics.daa]                # detect-and-avoid at a matched false-alarm rate (DaaParams)
    enabled = true
    target_false_alarms_per_hour = 0.5

    [run]
    job_timeout_s = 3600.0       # per detector and sequence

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
}

#: What a name that becomes a file or directory name may hold: no separators, no
#: ``..``, nothing a shell or another OS would treat specially.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")


def _copy(table: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _copy(v) if isinstance(v, Mapping) else v for k, v in table.items()}


class ConfigError(ValueError):
    """A config file or option is invalid; the message names what and where."""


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
    from datasets.plugins import PluginError
    from datasets.registry import registry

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
    return ExperimentConfig(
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
