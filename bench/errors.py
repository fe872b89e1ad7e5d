"""The ``bench`` package's errors: one root, :class:`BenchError`, below the project's.

Every error ``bench`` raises on purpose derives from :class:`BenchError`, itself a
``solvers.errors.ArmBenchError`` (the project's root). Errors about bad values are also
``ValueError``, so callers that caught that keep working.
"""

from __future__ import annotations

from solvers.errors import ArmBenchError


class BenchError(ArmBenchError):
    """Root of the ``bench`` package's errors."""


class UsageError(BenchError):
    """Bad input from the user on the command line: printed as one line, exit code 2."""


class SelectionError(BenchError, ValueError):
    """An unknown suite, scenario, solver, profile or mode; the message lists the valid ones."""


class RunError(BenchError):
    """A run that cannot start (bad output folder, plan mismatch on resume)."""


class ReportError(BenchError, ValueError):
    """A folder or file cannot be reported on (not a results folder, unreadable, or a
    work-precision summary without the columns of its schema)."""


class DataFileError(BenchError, ValueError):
    """A data file of the benchmark (claims, compare thresholds) is malformed; the message
    names the file, the entry and the key."""
