"""The shared model: planar arm, obstacles, fuzzy weighting, per-step QP, closed loop.

    import scenarios, solvers
    sc = scenarios.load("case_i")                     # or a path to a .toml file
    traj = scenarios.simulate(sc, solvers.make("reference"))
    traj.frame(); traj.summary(); traj.qps

Units inside: m, rad, s. Files use mm and degrees. See docs/MODEL.md.
"""

from .config import Scenario, load, names, with_formulation
from .errors import ScenarioError
from .formulation import KINDS as FORMULATIONS
from .simulation import StepRecord, Trajectory, simulate

__all__ = [
    "FORMULATIONS",
    "Scenario",
    "ScenarioError",
    "StepRecord",
    "Trajectory",
    "load",
    "names",
    "simulate",
    "with_formulation",
]
