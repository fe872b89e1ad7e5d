"""``simplified-dual-neural-network``: the simplified dual neural network of Liu & Wang.

S. Liu, J. Wang, "A simplified dual neural network for quadratic programming with its
KWTA application", IEEE Trans. Neural Networks 17(6):1500-1510, 2006; applied to the
kinematic control of redundant manipulators with obstacle avoidance (the PA10-7C) by
S. Liu, X. Hu, J. Wang, "Obstacle avoidance for kinematically redundant manipulators
based on an improved problem formulation and the simplified dual neural network", IEEE
Symposium on Foundations of Computational Intelligence, 2007. For
``min 1/2 x^T W x + c^T x  s.t.  l <= R x <= h, x in X`` (X a box) the network keeps
neurons only for the rows R (the dual network of ``dual-neural-network`` also has one
per bound); the box is handled by the saturation ``g_X`` in the output layer:

    state:   eps dy/dt = -R x + g_U(R x - y),      U = {v : l <= v <= h}
    output:  x = g_X(W^-1 (R^T y - c))

In the obstacle-avoidance formulation the rows are the end-effector equality
``J x = r'`` (l = h) and one inequality row per obstacle (l = -inf), so rows
``C u <= d`` are handled as the paper handles them. The output equation is the exact
minimiser of ``1/2 x^T W x + c^T x - y^T R x`` over X only because W is diagonal (the
papers take W = I); it is here, W = 2 diag(G).

Here: ``R = [A; C]`` (m + p neurons), ``U = {b} x (-inf, d]``,

    output:  u = clip(uhat + R^T y / (2G), lb, ub)
    state:   eps dy/dt = P_U(R u - y) - R u

Equilibria: ``R u = P_U(R u - y)``: ``A u = b``, ``C u <= d`` with ``-y_C >= 0`` and
complementarity; the clip gives the box multipliers. Explicit Euler with step ``h`` and
design constant ``epsilon`` (settings; the iteration sees h / eps). Linearised in a region
where the free set F of the clip and the saturated rows S are fixed: the free neurons
decay at 1 / eps, the saturated ones at the eigenvalues of ``R_S,F W_F^-1 R_S,F^T / eps``,
so the Euler limit is ``h / eps < 2 / lambda_max`` (as for ``dual-neural-network``) and a
variable clipped at a bound takes its column out of the rates.

Duals: ``eq = -y_A``, ``rows = -y_C``, box ``upper - lower = 2G (v - clip(v))`` with
``v = uhat + R^T y / 2G`` (``duals.projection_duals`` of ``-y``). Kernel:
``literature_kernel.sdnn``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..problem import StepQP
from ..registry import register
from ..solution import Duals
from . import literature_kernel as K
from .base import Setting
from .duals import projection_duals
from .literature import EPSILON_DOC, LiteratureNetwork, step_settings


class SimplifiedDualNeuralNetwork(LiteratureNetwork):
    """Liu & Wang's simplified dual neural network (module docstring)."""

    name = "simplified-dual-neural-network"
    how = (
        "Liu & Wang's simplified dual neural network (2006; Liu, Hu & Wang 2007 on the "
        "PA10): m + p dual neurons, bounds by the output saturation, explicit Euler; "
        "warm start from the previous step's neurons"
    )
    SETTINGS: ClassVar[dict[str, Setting]] = step_settings(
        1e-2,
        100_000,
        "epsilon",
        1.0,
        EPSILON_DOC,
    )
    _kernel = K.sdnn

    @staticmethod
    def _size(n: int, m: int, p: int) -> int:
        return m + p

    def _duals(self, qp: StepQP, y: np.ndarray) -> Duals | None:
        return projection_duals(qp, -y)


register(SimplifiedDualNeuralNetwork)
