"""The command line: ``python -m experiments COMMAND ...``.

Each subcommand lives in its own module, listed in `COMMAND_MODULES`; a module
exposes ``add_parser(subparsers)``, which adds its parser and sets ``func`` (a
callable taking the parsed arguments and returning an exit code).

Conventions: ``--help`` everywhere; messages to stderr; exit code 0 on success,
1 when the work failed, 2 for usage errors (a bad option, an unknown name).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import traceback
from collections.abc import Sequence

from experiments.errors import EXIT_FAILURE, EXIT_OK, EXIT_USAGE, CommandFailed, UsageError

#: Modules that add a subcommand, in the order ``--help`` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "experiments.run_cmd",
    "experiments.list_cmd",
    "experiments.bench",
    "experiments.sim_cmd",
    "experiments.jitter_cmd",
    "experiments.tune_cmd",
    "experiments.export_cmd",
    "experiments.clips_cmd",
)

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m experiments",
        description=(
            "airprox: run mid-air collision detectors over simulated or real footage, "
            "score them with one metrics engine and write the comparison report."
        ),
    )
    parser.add_argument(
        "--traceback",
        action="store_true",
        help="show the full Python traceback of an error (also: AIRPROX_TRACEBACK=1)",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMAND_MODULES:
        importlib.import_module(module).add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    show_traceback = args.traceback or os.environ.get("AIRPROX_TRACEBACK") == "1"
    try:
        return int(args.func(args) or EXIT_OK)
    except UsageError as exc:
        print(f"{parser.prog} {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except CommandFailed as exc:
        print(f"{parser.prog} {args.command}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{parser.prog} {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if show_traceback:
            traceback.print_exc()
        print(
            f"{parser.prog} {args.command}: error: {type(exc).__name__}: {exc}\n"
            "(run with --traceback for the full traceback)",
            file=sys.stderr,
        )
        return EXIT_FAILURE
