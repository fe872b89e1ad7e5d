"""``dual-neural-network``: the dual neural network of Zhang, Wang & Xia (2003).

Y. Zhang, J. Wang, Y. Xia, "A dual neural network for redundancy resolution of
kinematically redundant manipulators subject to joint limits and joint velocity limits",
IEEE Trans. Neural Networks 14(3):658-667, 2003. The paper's QP is
``min 1/2 x^T W x  s.t.  J x = r', xi^- <= x <= xi^+`` (x the joint velocities, the bounds
the joint limits and joint velocity limits combined). It stacks the constraints as
``E x in Omega`` with ``E = [J; I]`` and ``Omega = {zeta : zeta^- <= zeta <= zeta^+}``,
``zeta^+- = [r'; xi^+-]``, and gives one layer of m + n dual neurons ``y``:

    state:   eps dy/dt = P_Omega(E W^-1 E^T y - y) - E W^-1 E^T y
    output:  x = W^-1 E^T y

``P_Omega`` the piecewise-linear projection onto the bounds (a saturation per neuron),
eps > 0 the design constant (the paper leaves it to the hardware: "as small as the
circuits allow"). Its equilibria are the KKT points: ``E x = P_Omega(E x - y)`` says
``E x in Omega`` and ``-y`` in the normal cone of Omega at E x, and the output equation is
stationarity with multipliers ``-y``. The same authors' general dual network for QPs with
a linear term and inequality rows (Y. Zhang, J. Wang, "A dual neural network for convex
quadratic programming subject to linear equality and inequality constraints", Physics
Letters A 298:271-278, 2002) adds ``c`` and rows ``A x <= b`` as neurons with a lower
bound of -inf; that is how this module takes rows ``C u <= d``.

Here: W = 2 diag(G), c = -2 G uhat, ``E = [A; C; I]`` (m + p + n neurons),
``Omega = {b} x (-inf, d] x [lb, ub]``, and

    output:  u = W^-1 (E^T y - c) = uhat + E^T y / (2G)      (not clipped: the paper's
                                                             output is not; the bound
                                                             neurons keep u in the box
                                                             at the equilibrium)
    state:   eps dy/dt = P_Omega(E u - y) - E u

(``E u = E W^-1 E^T y - E W^-1 c``: the paper's equation with its linear term).
Discretised by explicit Euler, ``y <- y + (h / eps) (P_Omega(E u - y) - E u)``: settings
``h`` and ``epsilon``; only h / eps enters the iteration. Linearised inside a region where
the set S of saturated neurons is fixed, the free neurons decay at rate 1 / eps and the
saturated ones at the eigenvalues of ``E_S W^-1 E_S^T / eps``: Euler needs
``h / eps < 2 / lambda_max`` (lambda_max(E W^-1 E^T) about 100 on the case_i steps,
whose rows are in mm: a limit of 0.02; docs/NETWORKS.md, section 8).

Duals: ``eq = -y_A``, ``rows = -y_C``, box ``upper - lower = -y_I`` (stationarity holds
exactly at the output by construction). Kernel: ``literature_kernel.dnn``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..problem import StepQP
from ..registry import register
from ..solution import Duals, box_duals
from . import literature_kernel as K
from .base import Setting
from .literature import EPSILON_DOC, LiteratureNetwork, step_settings


class DualNeuralNetwork(LiteratureNetwork):
    """Zhang, Wang & Xia's dual neural network (module docstring)."""

    name = "dual-neural-network"
    how = (
        "Zhang, Wang & Xia's dual neural network (2003): m + p + n dual neurons, "
        "piecewise-linear projection, explicit Euler; warm start from the previous "
        "step's neurons"
    )
    SETTINGS: ClassVar[dict[str, Setting]] = step_settings(
        1e-2,
        100_000,
        "epsilon",
        1.0,
        EPSILON_DOC,
    )
    _kernel = K.dnn

    @staticmethod
    def _size(n: int, m: int, p: int) -> int:
        return m + p + n

    def _duals(self, qp: StepQP, y: np.ndarray) -> Duals | None:
        m, p = qp.m, qp.p
        return box_duals(-y[:m], -y[m + p :], -y[m : m + p] if p else None)


register(DualNeuralNetwork)
