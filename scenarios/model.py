"""The one contract both scenario kinds satisfy: :class:`ScenarioModel`.

A planar :class:`~scenarios.config.Scenario` and a spatial
:class:`~scenarios.spatial.config.SpatialScenario` differ in their arm, path and
obstacles (2-D circles against 3-D spheres), and share what the loop and the benchmark
read: the name, the file and its text, the start pose, the limits, the control settings,
the weighting and formulation settings, and the number of steps. ``scenarios.load``,
``generate`` and ``with_formulation`` return a ``ScenarioModel``; ``scenarios.simulate``
takes one and dispatches on its class (``SIMULATORS``). mypy checks both classes against
this protocol (the two functions at the bottom).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, Sequence

if TYPE_CHECKING:  # types only: the kinds' modules import what this one names
    import numpy as np

    from .config import Control, Scenario
    from .formulation import FormulationSettings
    from .spatial.config import SpatialScenario
    from .step_problem import Limits
    from .weighting import WeightingSettings


class ArmModel(Protocol):
    """What every arm model tells without its kind: its joint count."""

    @property
    def n(self) -> int: ...


class PathModel(Protocol):
    """What every desired path tells without its kind (``p(t)`` differs: 2-D or 3-D)."""

    @property
    def duration(self) -> float:
        """Seconds from start to end; the path holds still after it."""
        ...

    @property
    def kind(self) -> str:
        """The ``[path] kind`` of its file (``line``, ``arc``, ``circle``, ...)."""
        ...


class ScenarioModel(Protocol):
    """What every scenario holds, whatever its kind (SI units: m, rad, s)."""

    @property
    def name(self) -> str:
        """The scenario's name (a shipped file's stem, or ``[scenario] name``)."""
        ...

    @property
    def description(self) -> str: ...

    @property
    def source(self) -> str:
        """The file it was loaded from (``"(text)"`` or a family's draw otherwise)."""
        ...

    @property
    def text(self) -> str:
        """The scenario as one self-contained file; it loads back to the same scenario."""
        ...

    @property
    def arm(self) -> ArmModel: ...

    @property
    def path(self) -> PathModel: ...

    @property
    def obstacles(self) -> Sequence[object]:
        """Circles (planar) or spheres (spatial)."""
        ...

    @property
    def q0(self) -> np.ndarray:
        """Start pose (rad), (n,)."""
        ...

    @property
    def limits(self) -> Limits: ...

    @property
    def control(self) -> Control: ...

    @property
    def weighting(self) -> WeightingSettings: ...

    @property
    def formulation(self) -> FormulationSettings: ...

    @property
    def steps(self) -> int:
        """Control steps of the whole path (its duration over the step time)."""
        ...


if TYPE_CHECKING:  # mypy's check that both kinds satisfy the contract

    def _planar(sc: Scenario) -> ScenarioModel:
        return sc

    def _spatial(sc: SpatialScenario) -> ScenarioModel:
        return sc
