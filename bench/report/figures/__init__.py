"""Report figures (matplotlib, Agg): the paper's arm figures and the solver comparisons.

Each function returns a ``matplotlib.figure.Figure``; ``save`` writes it as PNG and SVG.
Inputs are SI (trajectory frames, steps tables); the axes are in mm, deg/s and us.
"""

from .arm import clearance_figure, motion_figure, velocities_figure
from .solver_plots import (
    GID_PREFIX,
    ecdf_figure,
    group_panels_figure,
    performance_profile_figure,
    work_precision_figure,
)
from .style import save, solver_styles

__all__ = [
    "save",
    "solver_styles",
    "clearance_figure",
    "motion_figure",
    "velocities_figure",
    "ecdf_figure",
    "group_panels_figure",
    "GID_PREFIX",
    "performance_profile_figure",
    "work_precision_figure",
]
