"""The ``bench`` package's errors: one root, :class:`BenchError`, below the project's.

Every error ``bench`` raises on purpose derives from :class:`BenchError`, itself a
``solvers.errors.ArmBenchError`` (the project's root). Errors about bad values are also
``ValueError``, so callers that caught that keep working.
"""

from __future__ import annotations

from collections.abc import Iterable

from solvers.errors import ArmBenchError


class BenchError(ArmBenchError):
    """Root of the ``bench`` package's errors."""


class UsageError(BenchError):
    """Bad input from the user on the command line: printed as one line, exit code 2."""


class SelectionError(BenchError, ValueError):
    """An unknown suite, scenario, solver, profile or mode; the message lists the valid ones."""

    @classmethod
    def not_one_of(cls, where: str, what: str, value: object, valid: object) -> SelectionError:
        """``where`` (a function, ``"batch"``) refusing ``value`` for ``what`` (``"mode"``),
        which must be one of ``valid`` (shown as given: a list or tuple)."""
        return cls(f"{where}: {what} must be one of {valid}, got {value!r}")

    @classmethod
    def unknown(cls, what: str, value: object, valid: Iterable[str]) -> SelectionError:
        """An unknown ``what`` (``"mode"``) ``value``; ``valid`` is listed comma-separated."""
        return cls(f"unknown {what} {value!r}; valid: {', '.join(valid)}")


class RunError(BenchError):
    """A run that cannot start (bad output folder, plan mismatch on resume)."""


class ReportError(BenchError, ValueError):
    """A folder or file cannot be reported on (not a results folder, unreadable, or a
    work-precision summary without the columns of its schema)."""


class DataFileError(BenchError, ValueError):
    """A data file of the benchmark (claims, compare thresholds) is malformed; the message
    names the file, the entry and the key."""

    @classmethod
    def bad_key(cls, path: object, key: str, value: object, expected: str) -> DataFileError:
        """The error for ``key`` of file ``path`` holding ``value`` instead of ``expected``
        (``"integers in [2, 7]"``, ``"one of [...]"``)."""
        return cls(f"{path}: key {key!r} must be {expected}, got {value!r}")


class OptionError(BenchError, ValueError):
    """A bad value for an option or parameter of a ``bench`` call (not read from a file):
    the message names the option, the value and what is expected."""

    @classmethod
    def must_be(cls, option: str, value: object, expected: str) -> OptionError:
        """The error for ``option`` (``"write_gif: stride"``) given ``value`` (shown with
        ``str``) where ``expected`` (``">= 1"``) was needed."""
        return cls(f"{option} must be {expected}, got {value}")


class SchemaError(BenchError, ValueError):
    """Rows that do not fit the results schema (a column missing or unexpected, a value
    outside its set): a writer out of step with ``bench.results.storage``."""
