"""The scenario API the benchmark drives: what ``bench`` calls on the ``scenarios`` package.

``bench run`` takes the package itself by default; tests pass a small double of their own
(``tests/bench/fakes.py``) with the same calls. Scenarios pass through the benchmark
unopened (their ``name``, ``source`` and ``text`` read where present), so they stay
``Any`` here: the scenarios package owns their types.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # types only: the CLI imports this module before any solver library
    from scenarios import Trajectory
    from solvers import Solver


class ScenarioAPI(Protocol):
    """The calls ``bench`` makes on a scenario API (the ``scenarios`` module satisfies it)."""

    def names(self) -> list[str]:
        """The shipped scenarios' names."""
        ...

    def load(self, name_or_path: str | Path) -> Any:
        """A scenario by shipped name or by file path, validated (a ValueError if not)."""
        ...

    def simulate(self, sc: Any, solver: Solver) -> Trajectory:
        """The closed loop of ``sc`` driven by ``solver`` (one ``solve`` per step)."""
        ...

    def generate(self, family: Any, seed: int, **overrides: Any) -> Any:
        """The scenario of ``family`` and ``seed`` (deterministic)."""
        ...

    def generation(self, family: Any, seed: int, **overrides: Any) -> Any:
        """``generate`` with its record (accepted candidate, rejections by rule)."""
        ...

    def with_formulation(self, sc: Any, variant: str) -> Any:
        """``sc`` under formulation ``variant`` (``KIND`` or ``KIND+soft``)."""
        ...
