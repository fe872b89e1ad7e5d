"""``quadprog``: quadprog (Goldfarb-Idnani dual active set) through its own Python API,
``quadprog.solve_qp``, one stateless call per step.

Form passed to quadprog: ``min 1/2 u'Gq u - a'u  s.t.  Cq' u >= bq`` (the first ``meq``
columns equalities) with ``Gq = 2 diag(G)``, ``a = 2 G uhat`` and the columns of ``Cq``:
``A'`` (the m equalities, ``meq = m``), ``e_i`` for each finite lower bound
(``u_i >= lb_i``), ``-e_i`` for each finite upper bound (``-u_i >= -ub_i``) and ``-C'``
for the rows (``-C u >= -d``). quadprog takes no infinite bound, so those are left out.

Life cycle: none. ``solve_qp`` keeps nothing between calls (no set-up, no update, no warm
start: every call factors ``Gq`` and starts from the unconstrained minimum), so
``setup_time`` is 0 and ``solve_time`` is the whole call.

Status: quadprog has no status code; it returns a solution or raises ``ValueError``:
"constraints are inconsistent, no solution" -> infeasible, anything else ("matrix G is
not positive definite", ...) -> error. A returned solution is optimal (the method is
finite and exact up to rounding).

Duals: quadprog's ``lagrangian`` ``lam`` (one per column of ``Cq``, >= 0 for the
inequalities) satisfies ``Gq u - a = Cq lam``, so in ``solvers.solution``'s convention
``eq = -lam[:m]``, ``lower`` / ``upper`` / ``rows`` the inequalities' ``lam`` at their
places (0 at an infinite bound).

Times: quadprog reports no time of its own (``backend_reported_solve_time`` is absent);
it returns its iteration count. It has no time limit: it is finite (at most one
constraint added per iteration).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
import quadprog

from ..base import Solver, clock
from ..problem import StepQP
from ..registry import register
from ..solution import Duals, Solution, Status, deferred_duals, make_duals
from .base import BareLoop, LibrarySolver, finite

#: the text of quadprog's ValueError -> the status vocabulary (quadprog/quadprog.pyx); any
#: other message is an error
STATUS = {"constraints are inconsistent, no solution": Status.INFEASIBLE}


def quadprog_status(message: str) -> Status:
    """The status of a quadprog ``ValueError`` message (``STATUS``; others are errors)."""
    return next((s for text, s in STATUS.items() if text in message), Status.ERROR)


def _data(qp: StepQP) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:
    """quadprog's arguments for ``qp`` (module docstring), and the finite bounds' indices."""
    n = qp.n
    fin_lb, fin_ub = np.flatnonzero(np.isfinite(qp.lb)), np.flatnonzero(np.isfinite(qp.ub))
    eye = np.eye(n)
    cols = [qp.A.T, eye[:, fin_lb], -eye[:, fin_ub]]
    rhs = [qp.b, qp.lb[fin_lb], -qp.ub[fin_ub]]
    if qp.C is not None and qp.d is not None:
        cols.append(-qp.C.T)
        rhs.append(-qp.d)
    args: dict[str, Any] = dict(G=np.diag(2.0 * qp.G), a=2.0 * qp.G * qp.uhat)
    C = np.hstack(cols)
    if C.shape[1]:  # quadprog refuses an empty constraint matrix: then it is left out
        args.update(C=np.ascontiguousarray(C), b=np.concatenate(rhs), meq=qp.m)
    return args, fin_lb, fin_ub


def quadprog_duals(
    lam: np.ndarray, qp: StepQP, fin_lb: np.ndarray, fin_ub: np.ndarray
) -> Duals | None:
    """quadprog's ``lagrangian`` as ``Duals`` (module docstring); None if non-finite."""
    lam = np.asarray(lam, dtype=float)
    m, k_l, k_u = qp.m, fin_lb.size, fin_ub.size
    lower, upper = np.zeros(qp.n), np.zeros(qp.n)
    lower[fin_lb] = lam[m : m + k_l]
    upper[fin_ub] = lam[m + k_l : m + k_l + k_u]
    rows = lam[m + k_l + k_u :] if qp.p else None
    return make_duals(-lam[:m] if m else None, lower, upper, rows)


class BareQuadprog(BareLoop):
    """``QuadprogSolver``'s call on pre-converted data: one ``solve_qp`` per step."""

    def __init__(self, qps: Sequence[StepQP], solver: Solver) -> None:
        super().__init__(qps, solver)
        self.data = [_data(qp)[0] for qp in qps]

    def step(self, k: int) -> np.ndarray | None:
        try:
            return np.asarray(quadprog.solve_qp(**self.data[k])[0])
        except ValueError:
            return None


class QuadprogSolver(LibrarySolver):
    """quadprog's ``solve_qp``, one stateless call per step (module docstring)."""

    name = "quadprog"
    packages = ("quadprog", "numpy")
    how = (
        "quadprog.solve_qp per step, stateless (no set-up, update or warm start: its API "
        "keeps nothing); bounds and rows as inequality columns"
    )
    bare_loop = BareQuadprog
    known_settings = frozenset()

    def _solve(self, qp: StepQP) -> Solution:
        args, fin_lb, fin_ub = _data(qp)
        t0 = clock()
        try:
            x, _, _, iters, lam, _ = quadprog.solve_qp(**args)
        except ValueError as exc:
            solve_time = clock() - t0
            return Solution(
                quadprog_status(str(exc)), solve_time=solve_time, info={"raw_status": str(exc)}
            )
        solve_time = clock() - t0
        return Solution(
            Status.OPTIMAL,
            u=x,
            iterations=int(iters[0]),
            solve_time=solve_time,
            info={"raw_status": "solved"},
            # lam is solve_qp's own new array: checked finite now, converted when read
            duals=deferred_duals(partial(quadprog_duals, lam, qp, fin_lb, fin_ub), qp.n, qp.m, qp.p)
            if finite(lam)
            else None,
        )


register(QuadprogSolver)
