"""Fit the readings the paper leaves open to its reported behaviour.

``python -m bench fit --case case_i --space bench/fit/spaces/case_i.toml --out DIR`` draws
readings (obstacle placement, d_min, the Eq 13 policy, membership functions, dexterity
floor, the kinematic conventions of gap 1) from a declared search space (``space``),
builds each as a scenario (``reading``), runs its closed loop and its obstacle-free
twin's with the exact reference solver and judges the paper's claims on them
(``search``), then studies the best reading's robustness (``robustness``). See
docs/MODEL.md, "Fitting the open readings".
"""

from .reading import Reading, build_reading
from .search import SearchResult, evaluate_readings, run_search
from .space import PARAMETERS, Space, draw, load_space

__all__ = [
    "PARAMETERS",
    "Reading",
    "SearchResult",
    "Space",
    "build_reading",
    "draw",
    "evaluate_readings",
    "load_space",
    "run_search",
]
