"""The project's exception root and the solvers package's own errors.

Every error this project raises on purpose derives from :class:`ArmBenchError`, so a
caller can catch the project's errors apart from a library's. Each package has one root
of its own beneath it (``solvers.SolverError`` here, ``scenarios.ScenarioError``,
``bench.BenchError``); errors about bad values are also ``ValueError`` so that callers
that relied on that keep working.
"""

from __future__ import annotations


class ArmBenchError(Exception):
    """Root of every error this project raises on purpose."""


class SolverError(ArmBenchError):
    """Root of the ``solvers`` package's errors."""


class UnknownSettingError(SolverError, ValueError):
    """A setting the solver's library does not know, refused when the solver is made."""


class ProblemError(SolverError, ValueError):
    """A malformed QP, set of multipliers or batch of them: a shape or length that does
    not fit, a non-finite or contradictory value.

    Parameters
    ----------
    field : str
        What is at fault, as the caller names it (``"StepQP.G"``, ``"Duals.lower/upper"``,
        ``"BatchSolutions.of"``).
    why : str
        What is wrong with it, with the offending value.
    """

    def __init__(self, field: str, why: str) -> None:
        self.field, self.why = field, why
        super().__init__(f"{field}: {why}")


class SettingError(SolverError, ValueError):
    """A solver setting with a value the solver refuses.

    Parameters
    ----------
    solver : str
        The solver's registered name.
    key : str
        The setting.
    value : object
        The value given.
    expected : str
        What would have been accepted (``"a finite number > 0"``).
    """

    def __init__(self, solver: str, key: str, value: object, expected: str) -> None:
        self.solver, self.key, self.value, self.expected = solver, key, value, expected
        super().__init__(f"{solver}: setting {key!r} must be {expected}, got {value!r}")


class SettingCheckError(SolverError, ValueError):
    """A setting's check refused a value; the message is only what it accepts (``"an
    integer >= 1"``): the solver, which knows the setting's name, turns it into a
    :class:`SettingError`."""

    def __init__(self, expected: str) -> None:
        self.expected = expected
        super().__init__(expected)


class RegistrationError(SolverError, ValueError):
    """A solver class that cannot be registered: no name, an unknown family, or a name
    already taken (a mistake in the code that registers it, not in a run's input)."""
