"""The scenario API the benchmark drives: what ``bench`` calls on the ``scenarios`` package.

``bench run`` takes the package itself by default; tests pass a small double of their own
(``tests/bench/fakes.py``) with the same calls. A scenario is a
``scenarios.ScenarioModel`` (the protocol both kinds satisfy: name, source, text, start
pose, limits, settings, steps); its kind's own fields stay the scenarios package's.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:  # types only: the CLI imports this module before any solver library
    from scenarios import ScenarioModel, Trajectory
    from solvers import Solver


class ScenarioAPI(Protocol):
    """The calls ``bench`` makes on a scenario API (the ``scenarios`` module satisfies it)."""

    def names(self) -> list[str]:
        """The shipped scenarios' names."""
        ...

    def load(self, name_or_path: str | Path) -> ScenarioModel:
        """A scenario by shipped name or by file path, validated (a ValueError if not)."""
        ...

    def simulate(self, sc: ScenarioModel, solver: Solver) -> Trajectory:
        """The closed loop of ``sc`` driven by ``solver`` (one ``solve`` per step)."""
        ...

    def generate(self, family: Any, seed: int, **overrides: Any) -> ScenarioModel:
        """The scenario of ``family`` and ``seed`` (deterministic)."""
        ...

    def generation(self, family: Any, seed: int, **overrides: Any) -> Any:
        """``generate`` with its record (accepted candidate, rejections by rule)."""
        ...

    def with_formulation(self, sc: ScenarioModel, variant: str) -> ScenarioModel:
        """``sc`` under formulation ``variant`` (``KIND`` or ``KIND+soft``)."""
        ...
