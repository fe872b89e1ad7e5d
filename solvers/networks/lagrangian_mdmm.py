"""``lagrangian-mdmm``: Platt & Barr's modified differential method of multipliers.

The basic network of ``solvers.networks.lagrangian`` plus the penalty ``c * g * grad g`` on every
constraint, the slack constraints ``h_j + z_j^2 = 0`` included (their gradient has a u
part, grad h_j, and a z part, 2 z_j). With ``e_j = h_j + z_j^2``:

    u'      = -2G(u - uhat) - A^T (beta + c g) - sum_j (gamma_j + c e_j) grad h_j
    z_j'    = -2 z_j (gamma_j + c e_j)
    beta'   = k_beta g,     gamma_j' = k_gamma e_j

The penalty vanishes at every feasible point, so the equilibria are those of the basic
method; near them it adds the damping ``c * (grad g)(grad g)^T`` to the descent variables,
which damps the multiplier oscillations (for an inactive bound, the slack/multiplier pair
obeys ``e'' + 4 c z^2 e' + 4 k_gamma z^2 e = 0`` instead of an undamped rotation).
A large c with unit gains makes the multipliers slow (their rate falls like 1/c), so the
gains default to c: the multiplier step then matches the penalty, as in the augmented
Lagrangian method. For the same reason the rows of ``A u = b`` are scaled to unit norm by
default, so that c and the gains mean the same whatever the rows' length unit (the
scenarios' rows, in mm, are 6-16 per unit u: unscaled, the penalty block is too stiff for
dt = 1e-2; in m they would make c g grad g about a million times weaker; docs/NETWORKS.md).
"""

from __future__ import annotations

from typing import ClassVar

from ..registry import register
from .base import Setting, choice, positive_float, positive_int
from .lagrangian import LagrangianNetwork


class LagrangianMDMM(LagrangianNetwork):
    """Modified differential method of multipliers (see module docstring)."""

    name = "lagrangian-mdmm"
    how = (
        "Platt & Barr's modified differential multiplier method "
        "(Lagrangian network plus penalty c g grad g), "
        "numba kernel, explicit Euler; warm start from the previous step's settled state"
    )

    SETTINGS: ClassVar[dict[str, Setting]] = {
        **LagrangianNetwork.SETTINGS,
        "c": Setting(10.0, positive_float, "penalty weight c"),
        "gain_beta": Setting(
            None, lambda v: None if v is None else positive_float(v), "k_beta; None: equal to c"
        ),
        "gain_gamma": Setting(
            None, lambda v: None if v is None else positive_float(v), "k_gamma; None: equal to c"
        ),
        "dt": Setting(1e-2, positive_float, "integration step, network time units"),
        "max_steps": Setting(100_000, positive_int, "cap on integration steps"),
        "row_scaling": Setting(
            "unit",
            choice("none", "unit"),
            "unit (default here): each row of A u = b divided "
            "by its norm, so that c and the gains mean the same whatever the "
            "units of A; none: as given",
        ),
    }

    def _validate(self) -> None:
        super()._validate()
        for key in ("gain_beta", "gain_gamma"):
            if self.cfg[key] is None:
                self.cfg[key] = self.cfg["c"]

    def _penalty(self) -> float:
        return self.cfg["c"]


register(LagrangianMDMM)
