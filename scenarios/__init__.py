"""The shared model: planar arm, obstacles, fuzzy weighting, per-step QP, closed loop.

    import scenarios, solvers
    sc = scenarios.load("case_i")                     # or a path to a .toml file
    traj = scenarios.simulate(sc, solvers.make("reference"))
    traj.frame(); traj.summary(); traj.qps
    sc = scenarios.generate("random", seed=3)          # a family (scenarios.families())
    open("s.toml", "w").write(sc.text)                 # loads back to the same scenario

Units inside: m, rad, s. Files use mm and degrees. See docs/MODEL.md.
"""

from typing import Any, Callable

from solvers import Solver

from .catalog import (
    content_sha256,
    from_text,
    literature_names,
    load,
    names,
    planar_names,
    spatial_names,
)
from .config import Scenario, with_formulation
from .errors import ScenarioError
from .families import families, load_family
from .formulation import VARIANTS as FORMULATIONS
from .generate import Generated, generate, generation
from .model import ScenarioModel
from .simulation import simulate as simulate_planar
from .spatial.config import SpatialScenario
from .spatial.families import spatial_families
from .spatial.simulation import simulate_spatial
from .trajectory import StepRecord, Trajectory

#: the closed loop of each kind of scenario
SIMULATORS: dict[type, Callable[[Any, Solver], Trajectory]] = {
    Scenario: simulate_planar,
    SpatialScenario: simulate_spatial,
}


def simulate(sc: ScenarioModel, solver: Solver) -> Trajectory:
    """Run the closed loop of ``sc`` (planar or spatial) with ``solver``.

    Parameters
    ----------
    sc : Scenario or SpatialScenario
        The scenario (``load``, ``generate``).
    solver : solvers.Solver
        Already made; its ``solve`` is called once per step, in order, and never reset.

    Returns
    -------
    Trajectory
        One ``StepRecord`` per control step (SI units).
    """
    run = SIMULATORS.get(type(sc))
    if run is None:
        raise TypeError(f"simulate: not a scenario: {type(sc).__name__}")
    return run(sc, solver)


__all__ = [
    "FORMULATIONS",
    "Generated",
    "SIMULATORS",
    "Scenario",
    "ScenarioError",
    "ScenarioModel",
    "SpatialScenario",
    "StepRecord",
    "content_sha256",
    "Trajectory",
    "families",
    "from_text",
    "generate",
    "generation",
    "load",
    "load_family",
    "literature_names",
    "names",
    "planar_names",
    "spatial_families",
    "spatial_names",
    "simulate",
    "with_formulation",
]
