"""``proxqp``: ProxQP (proximal augmented Lagrangian) through proxsuite's own dense API,
``proxsuite.proxqp.dense.QP``, initialised once per structure and updated per step.

Form passed to ProxQP: ``min 1/2 u'Hu + g'u  s.t.  A u = b,  l <= C u <= u_c,
l_box <= u <= u_box`` with ``H = 2 diag(G)``, ``g = -2 G uhat`` (dense), the equalities as
ProxQP's own, the rows ``C u <= d`` as ``-inf <= C u <= d`` (none when p = 0) and the
bounds as ProxQP's box constraints (``box_constraints=True``; infinite bounds as given).

Life cycle: the first step, and any step whose (n, m, p) differs from the last, builds a
``dense.QP(n, m, p, True)`` and calls ``init`` (timed as ``setup_time``); every other step
calls ``update(H, g, A, b, C, l, u, l_box, u_box)`` (the preconditioner kept) then
``solve`` (both timed as ``solve_time``). No warm start, on evidence: every step starts
from ProxQP's default ``EQUALITY_CONSTRAINED_INITIAL_GUESS`` (the equality-constrained
minimiser), reusing only the storage and preconditioner of ``init``. Measured on
``solvers.problems.inequality_sequence(0, steps=8)`` at mid: with
``WARM_START_WITH_PREVIOUS_RESULT`` after ``update`` ProxQP reports solved after 1
iteration at a point 0.51 from the optimum (step 7; a row multiplier of the wrong sign);
an explicit ``WARM_START`` from the last (x, y, z of the rows) took up to 52737
iterations where the cold start takes 2-12, and its API takes no box multipliers.

Duals: ProxQP's ``y`` (equalities) and ``z`` (the p rows, then the n box constraints)
satisfy ``H u + g + A^T y + C^T z[:p] + z[p:] = 0``, > 0 where an upper side is active:
``solvers.solution``'s convention, with ``z[p:]`` the combined box multiplier.
They are copied out of ProxQP's results (which the next solve overwrites) in the call
and converted into ``Duals`` when first read (``deferred_duals``).

Times: ``compute_timings`` is on, and ProxQP's own ``results.info.solve_time``
(microseconds) is kept in seconds in ``info["backend_reported_solve_time"]``. ProxQP has
no time limit option: ``max_iter`` bounds it.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

import numpy as np
from proxsuite import proxqp

from ..base import Solver, clock
from ..problem import StepQP
from ..registry import register
from ..solution import Duals, Solution, Status, box_duals, deferred_duals
from .base import BareLoop, LibrarySolver, finite

_OUT = proxqp.QPSolverOutput
#: ProxQP's status -> the status vocabulary; anything else (PROXQP_NOT_RUN) is an error
STATUS = {
    _OUT.PROXQP_SOLVED: Status.OPTIMAL,
    _OUT.PROXQP_MAX_ITER_REACHED: Status.MAX_ITER,
    _OUT.PROXQP_PRIMAL_INFEASIBLE: Status.INFEASIBLE,
    _OUT.PROXQP_DUAL_INFEASIBLE: Status.INFEASIBLE,
    # only with primal_infeasibility_solving: the problem is infeasible, x the closest
    _OUT.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: Status.INFEASIBLE,
}
#: settings ProxQP takes for this project unless given: quiet, and its own solve time
_FIXED = {"verbose": False, "compute_timings": True}
_KNOWN = frozenset(k for k in dir(proxqp.dense.QP(1, 0, 0).settings) if not k.startswith("_"))
_COLD = proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS


def proxqp_status(status: Any) -> Status:
    """ProxQP's ``QPSolverOutput`` as a ``Status`` (``STATUS``; unknown ones are errors)."""
    return STATUS.get(status, Status.ERROR)


def proxqp_duals(y: np.ndarray, z: np.ndarray, m: int, p: int) -> Duals | None:
    """ProxQP's ``y`` and ``z`` (p rows, then the box) as ``Duals``; None if non-finite."""
    z = np.asarray(z, dtype=float)
    return box_duals(np.asarray(y, dtype=float) if m else None, z[p:], z[:p] if p else None)


def _data(qp: StepQP) -> dict[str, Any]:
    """ProxQP's arguments for ``qp`` (module docstring)."""
    p = qp.p
    return dict(
        H=np.diag(2.0 * qp.G),
        g=-2.0 * qp.G * qp.uhat,
        A=np.ascontiguousarray(qp.A, dtype=float).reshape(qp.m, qp.n),
        b=np.asarray(qp.b, dtype=float),
        C=None if qp.C is None else np.ascontiguousarray(qp.C, dtype=float),
        l=np.full(p, -np.inf) if p else None,
        u=None if qp.d is None else np.asarray(qp.d, dtype=float),
        l_box=np.asarray(qp.lb, dtype=float),
        u_box=np.asarray(qp.ub, dtype=float),
    )


def _configured(n: int, m: int, p: int, settings: dict[str, Any]) -> Any:
    """A fresh ``dense.QP`` with the adapter's settings applied (cold initial guess, kept
    for every solve: module docstring)."""
    qp = proxqp.dense.QP(n, m, p, True)
    for key, value in {**_FIXED, **settings}.items():
        setattr(qp.settings, key, value)
    qp.settings.initial_guess = _COLD
    return qp


class BareProxQP(BareLoop):
    """``ProxQPSolver``'s calls on pre-converted data: init at step 0, update + solve after."""

    def __init__(self, qps: Sequence[StepQP], solver: Solver) -> None:
        super().__init__(qps, solver)
        q0 = qps[0]
        self.data = [_data(qp) for qp in qps]
        self.qp = _configured(q0.n, q0.m, q0.p, self.settings)

    def step(self, k: int) -> np.ndarray | None:
        d = self.data[k]
        if k == 0:
            self.qp.init(**d)
        else:
            self.qp.update(**d)
        self.qp.solve()
        res = self.qp.results
        return res.x if res.info.status == _OUT.PROXQP_SOLVED else None


class ProxQPSolver(LibrarySolver):
    """proxsuite's dense ProxQP initialised once per (n, m, p), then update + solve from
    the equality-constrained guess (module docstring)."""

    name = "proxqp"
    packages = ("proxsuite", "numpy")
    how = (
        "proxsuite dense.QP init() once per (n, m, p), bounds as box constraints; per step "
        "update() + solve(), each from the equality-constrained guess (its warm start misled it)"
    )
    bare_loop = BareProxQP
    known_settings = _KNOWN

    def _reset(self) -> None:
        self._qp: Any = None
        self._shape: tuple[int, int, int] | None = None
        self._l: np.ndarray | None = None  # the rows' lower sides, -inf (p,)

    def _step_data(self, qp: StepQP) -> dict[str, Any]:
        """``_data(qp)`` as handed over per step: the StepQP's own (read-only) arrays,
        which ProxQP copies, with no conversions. ``H`` goes every step: ProxQP's update
        without it is not the same computation (answers moved at the 1e-15 level)."""
        d: dict[str, Any] = dict(
            H=np.diag(2.0 * qp.G),
            g=-2.0 * qp.G * qp.uhat,
            A=qp.A,
            b=qp.b,
            l_box=qp.lb,
            u_box=qp.ub,
        )
        if qp.p:
            if self._l is None:
                self._l = np.full(qp.p, -np.inf)
            d.update(C=qp.C, l=self._l, u=qp.d)
        return d

    def _solve(self, qp: StepQP) -> Solution:
        shape = (qp.n, qp.m, qp.p)
        setup_time = 0.0
        if shape != self._shape:
            self._reset()
            d = _data(qp)
            t0 = clock()
            prob = _configured(*shape, self.settings)
            prob.init(**d)
            setup_time = clock() - t0
            self._qp, self._shape = prob, shape
            t0 = clock()
            prob.solve()
            solve_time = clock() - t0
        else:
            prob = self._qp
            d = self._step_data(qp)
            t0 = clock()
            prob.update(**d)
            prob.solve()
            solve_time = clock() - t0
        res = prob.results
        info = res.info
        status = STATUS.get(info.status, Status.ERROR)
        ok = status.has_solution
        duals = None
        if ok:
            # y and z are views of ProxQP's results, overwritten by the next solve: one
            # copy now, converted into Duals when first read
            raw = np.concatenate((res.y, res.z))
            if finite(raw):
                m, p = qp.m, qp.p
                duals = deferred_duals(partial(proxqp_duals, raw[:m], raw[m:], m, p), *shape)
        return Solution(
            status,
            u=res.x if ok else None,
            iterations=info.iter,
            setup_time=setup_time,
            solve_time=solve_time,
            info={
                "raw_status": str(info.status),
                "backend_reported_solve_time": info.solve_time * 1e-6,
                "pri_res": info.pri_res,
                "dua_res": info.dua_res,
            },
            duals=duals,
        )


register(ProxQPSolver)
