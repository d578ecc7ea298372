"""``python -m experiments list``: the detectors and datasets, and where each comes from."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from plumbing.params import field_docs
from plumbing.plugins import PluginError, Registry


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "list",
        help="list the registered detectors and datasets",
        description=(
            "List every registered detector and dataset with its source: 'in-tree' "
            "or the installed package that provides it. Each plugin is loaded to check "
            "it; plugins that fail to load, and names defined twice, are reported on "
            "stderr (exit code 1) while the others are still listed."
        ),
    )
    parser.add_argument(
        "--params", action="store_true", help="also show each plugin's parameters and defaults"
    )
    parser.set_defaults(func=run)


def _registries() -> list[tuple[str, Registry]]:
    from datasets.registry import registry as dataset_registry
    from detectors.registry import registry as detector_registry

    return [("detectors", detector_registry), ("datasets", dataset_registry)]


def param_lines(params: object, prefix: str = "") -> list[str]:
    """``name : type = default`` for every field, nested tables as ``table.name``."""
    lines = []
    for field, type_name in field_docs(type(params)).items():
        value = getattr(params, field)
        if dataclasses.is_dataclass(value):
            lines += param_lines(value, f"{prefix}{field}.")
        else:
            lines.append(f"{prefix}{field} : {type_name} = {value!r}")
    return lines


def run(args: argparse.Namespace) -> int:
    problems: list[PluginError] = []
    for title, registry in _registries():
        print(f"{title}:")
        specs = registry.available()
        problems += registry.conflicts()
        width = max((len(name) for name in specs), default=0)
        source_width = max((len(s.source) for s in specs.values()), default=0)
        for name, spec in specs.items():
            try:
                cls = registry.get(name)
            except PluginError as exc:
                problems.append(exc)
                status = "  [failed to load]"
                cls = None
            else:
                status = ""
            print(f"  {name:<{width}}  {spec.source:<{source_width}}  {spec.target}{status}")
            if args.params and cls is not None:
                for line in param_lines(cls.Params()):
                    print(f"      {line}")
    for problem in problems:
        print(f"problem: {problem}", file=sys.stderr)
    return 1 if problems else 0
