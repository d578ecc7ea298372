"""The command line's errors and exit codes, importable by every subcommand
module without importing the parser (`experiments.cli` imports the subcommands).

Exit code 0 on success, 1 when the work failed (`CommandFailed`), 2 for usage
errors (`UsageError`: a bad option, an unknown name).
"""

from __future__ import annotations

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """The command line asks for something that does not exist (exit code 2)."""


class CommandFailed(Exception):
    """The command ran but its work failed (exit code 1)."""
