"""``piqp``: PIQP (proximal interior point) through its own Python API, ``piqp.DenseSolver``,
set up once per structure and updated per step.

Form passed to PIQP: ``min 1/2 u'Pu + c'u  s.t.  A u = b,  h_l <= G_in u <= h_u,
x_l <= u <= x_u`` with ``P = 2 diag(G)``, ``c = -2 G uhat`` (dense, Fortran order as PIQP
wants), the equalities as PIQP's own (none when m = 0), the rows ``C u <= d`` as
``-inf <= C u <= d`` (none when p = 0) and the bounds as PIQP's variable bounds.

Life cycle: the first step, and any step whose (n, m, p) differs from the last, builds a
``DenseSolver`` and calls ``setup`` (timed as ``setup_time``); every other step calls
``update(P, c, A, b, G, h_l, h_u, x_l, x_u)`` then ``solve`` (both timed as
``solve_time``). No warm start: PIQP's interior point starts from its own initial point
at every solve (its API takes no starting point); ``update`` only spares the set-up.

Duals: PIQP's ``y`` (equalities), ``z_l`` / ``z_u`` (the rows' two sides) and ``z_bl`` /
``z_bu`` (the bounds), all >= 0 for the inequalities, satisfy
``P u + c + A^T y + G_in^T (z_u - z_l) + (z_bu - z_bl) = 0``: ``eq = y``,
``rows = z_u - z_l``, and ``z_bu - z_bl`` the combined box multiplier.

Times: ``compute_timings`` is on, and PIQP's own ``result.info.solve_time`` (seconds) is
kept in ``info["backend_reported_solve_time"]``. PIQP has no time limit option:
``max_iter`` bounds it.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import piqp

from ..base import Solver, clock
from ..problem import StepQP
from ..registry import register
from ..solution import Duals, Solution, Status, box_duals, deferred_duals
from .base import BareLoop, LibrarySolver, finite

#: PIQP's status -> the status vocabulary; anything else (numerics, unsolved, invalid
#: settings) is an error
STATUS = {
    piqp.PIQP_SOLVED: Status.OPTIMAL,
    piqp.PIQP_MAX_ITER_REACHED: Status.MAX_ITER,
    piqp.PIQP_PRIMAL_INFEASIBLE: Status.INFEASIBLE,
    piqp.PIQP_DUAL_INFEASIBLE: Status.INFEASIBLE,
}
#: settings PIQP takes for this project unless given: quiet, and its own solve time
_FIXED = {"verbose": False, "compute_timings": True}
_KNOWN = frozenset(k for k in dir(piqp.DenseSolver().settings) if not k.startswith("_"))


def piqp_status(status: Any) -> Status:
    """PIQP's ``Status`` as a ``Status`` (``STATUS``; unknown ones are errors)."""
    return STATUS.get(status, Status.ERROR)


def piqp_duals(res: Any, m: int, p: int) -> Duals | None:
    """A PIQP ``result``'s multipliers as ``Duals`` (module docstring); None if non-finite."""
    box = np.asarray(res.z_bu, dtype=float) - np.asarray(res.z_bl, dtype=float)
    rows = np.asarray(res.z_u, dtype=float) - np.asarray(res.z_l, dtype=float) if p else None
    return box_duals(np.asarray(res.y, dtype=float) if m else None, box, rows)


def _data(qp: StepQP) -> dict[str, Any]:
    """PIQP's arguments for ``qp`` (module docstring)."""
    m, p = qp.m, qp.p
    return dict(
        P=np.asfortranarray(np.diag(2.0 * qp.G)),
        c=-2.0 * qp.G * qp.uhat,
        A=np.asfortranarray(qp.A, dtype=float) if m else None,
        b=np.asarray(qp.b, dtype=float) if m else None,
        G=None if qp.C is None else np.asfortranarray(qp.C, dtype=float),
        h_l=np.full(p, -np.inf) if p else None,
        h_u=None if qp.d is None else np.asarray(qp.d, dtype=float),
        x_l=np.asarray(qp.lb, dtype=float),
        x_u=np.asarray(qp.ub, dtype=float),
    )


def _deferred_duals(res: Any, qp: StepQP) -> Duals | None:
    """``piqp_duals(res, m, p)``, its arrays taken out of PIQP's result now (the next
    solve overwrites it) and checked finite, converted into ``Duals`` when first read."""
    m, p = qp.m, qp.p
    y = np.array(res.y, dtype=float) if m else None
    box = np.asarray(res.z_bu, dtype=float) - np.asarray(res.z_bl, dtype=float)
    rows = np.asarray(res.z_u, dtype=float) - np.asarray(res.z_l, dtype=float) if p else None
    if not all(a is None or finite(a) for a in (y, box, rows)):
        return None
    return deferred_duals(partial(box_duals, y, box, rows), qp.n, m, p)


def _configured(settings: dict[str, Any]) -> Any:
    """A fresh ``DenseSolver`` with the adapter's settings applied."""
    solver = piqp.DenseSolver()
    for key, value in {**_FIXED, **settings}.items():
        setattr(solver.settings, key, value)
    return solver


class BarePIQP(BareLoop):
    """``PIQPSolver``'s calls on pre-converted data: setup at step 0, update + solve after."""

    def __init__(self, qps: Sequence[StepQP], solver: Solver) -> None:
        super().__init__(qps, solver)
        self.data = [_data(qp) for qp in qps]
        self.solver = _configured(self.settings)

    def step(self, k: int) -> np.ndarray | None:
        d = self.data[k]
        if k == 0:
            self.solver.setup(**d)
        else:
            self.solver.update(**d)
        status = self.solver.solve()
        return self.solver.result.x if status == piqp.PIQP_SOLVED else None


class PIQPSolver(LibrarySolver):
    """PIQP's ``DenseSolver`` set up once per (n, m, p), then update + solve (module
    docstring)."""

    name = "piqp"
    packages = ("piqp", "numpy")
    how = (
        "piqp.DenseSolver setup() once per (n, m, p), bounds as variable bounds; per step "
        "update() + solve(), no warm start (interior point)"
    )
    bare_loop = BarePIQP
    known_settings = _KNOWN

    def _reset(self) -> None:
        self._solver: Any = None
        self._shape: tuple[int, int, int] | None = None

    def _solve(self, qp: StepQP) -> Solution:
        shape = (qp.n, qp.m, qp.p)
        d = _data(qp)
        setup_time = 0.0
        if shape != self._shape:
            t0 = clock()
            solver = _configured(self.settings)
            solver.setup(**d)
            setup_time = clock() - t0
            self._solver, self._shape = solver, shape
            t0 = clock()
            raw = solver.solve()
            solve_time = clock() - t0
        else:
            solver = self._solver
            t0 = clock()
            solver.update(**d)
            raw = solver.solve()
            solve_time = clock() - t0
        res = solver.result
        status = piqp_status(raw)
        ok = status.has_solution
        return Solution(
            status,
            u=res.x if ok else None,
            iterations=int(res.info.iter),
            setup_time=setup_time,
            solve_time=solve_time,
            info={
                "raw_status": str(raw),
                "backend_reported_solve_time": float(res.info.solve_time),
                "primal_res": float(res.info.primal_res),
                "dual_res": float(res.info.dual_res),
            },
            duals=_deferred_duals(res, qp) if ok else None,
        )


register(PIQPSolver)
