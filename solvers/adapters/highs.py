"""``highs``: HiGHS (its QP solver, a primal active set) through its own Python API,
``highspy.Highs``, the model passed once per structure and changed per step.

Form passed to HiGHS: ``min c'u + 1/2 u'Qu  s.t.  L <= [A; C] u <= U,  lb <= u <= ub``
with ``Q = 2 diag(G)`` (``HighsHessian``, triangular), ``c = -2 G uhat``, the equalities
as rows with ``L = U = b``, the rows ``C u <= d`` with ``L = -inf``, ``U = d``, and the
bounds as column bounds (infinite ones as ``kHighsInf``). ``[A; C]`` is passed column-wise
with its full dense pattern.

Life cycle: the first step, and any step whose (n, m, p) differs from the last, builds a
``Highs``, sets the options and calls ``passModel`` + ``passHessian`` (timed as
``setup_time``); every other step changes the data in place, ``changeColsCost``,
``changeColsBounds``, ``changeRowsBounds``, ``changeCoeff`` for each entry of ``[A; C]``
and ``passHessian`` when G changed, then ``run`` (all timed as ``solve_time``). Warm
start: HiGHS keeps its last solution and basis through these changes and its QP solver
starts from them; after a step that did not succeed ``clearSolver`` drops them, so the
next step starts cold.

Duals: HiGHS's ``row_dual`` and ``col_dual`` (the reduced costs) satisfy
``Q u + c - [A; C]^T row_dual - col_dual = 0``, so in ``solvers.solution``'s convention
``eq = -row_dual[:m]``, ``rows = -row_dual[m:]`` and ``-col_dual`` is the combined box
multiplier.

Times: HiGHS's own run clock (``getRunTime``, seconds, cumulative over the object's
runs) is read before and after ``run``; the difference is kept in
``info["backend_reported_solve_time"]``. Limits: HiGHS's ``time_limit`` (seconds) and
``qp_iteration_limit``, set by ``[limits]``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import highspy
import numpy as np

from ..base import Solver, clock
from ..errors import SettingError, UnknownSettingError
from ..problem import StepQP
from ..registry import register
from ..solution import Duals, Solution, Status, box_duals
from .base import BareLoop, LibrarySolver
from .cstdout import silence_highs_banner

_MS = highspy.HighsModelStatus
#: HiGHS's model status -> the status vocabulary; anything else (load, model, presolve,
#: solve or postsolve error, unknown, interrupts, objective bound / target) is an error.
#: With G > 0 the QP is never unbounded, so "unbounded (or infeasible)" means infeasible.
STATUS = {
    _MS.kOptimal: Status.OPTIMAL,
    _MS.kInfeasible: Status.INFEASIBLE,
    _MS.kUnboundedOrInfeasible: Status.INFEASIBLE,
    _MS.kUnbounded: Status.INFEASIBLE,
    _MS.kIterationLimit: Status.MAX_ITER,
    _MS.kTimeLimit: Status.TIME_LIMIT,
}
_FIXED = {"output_flag": False}


def highs_status(status: Any) -> Status:
    """HiGHS's ``HighsModelStatus`` as a ``Status`` (``STATUS``; unknown ones are errors)."""
    return STATUS.get(status, Status.ERROR)


def highs_duals(sol: Any, m: int, p: int) -> Duals | None:
    """A ``HighsSolution``'s duals as ``Duals`` (module docstring); None if non-finite."""
    row = np.asarray(sol.row_dual, dtype=float)
    col = np.asarray(sol.col_dual, dtype=float)
    return box_duals(-row[:m] if m else None, -col, -row[m : m + p] if p else None)


def _arrays(qp: StepQP) -> dict[str, np.ndarray]:
    """The data HiGHS is given for ``qp`` (module docstring)."""
    block = qp.A if qp.C is None else np.vstack([qp.A, qp.C])
    return dict(
        cost=-2.0 * qp.G * qp.uhat,
        hess=2.0 * qp.G,
        lb=np.asarray(qp.lb, dtype=float),
        ub=np.asarray(qp.ub, dtype=float),
        row_lo=np.concatenate([qp.b, np.full(qp.p, -np.inf)]),
        row_hi=np.concatenate([qp.b] + ([] if qp.d is None else [qp.d])),
        block=np.asarray(block, dtype=float).reshape(qp.m + qp.p, qp.n),
    )


def _hessian(diag: np.ndarray) -> Any:
    n = diag.size
    hess = highspy.HighsHessian()
    hess.dim_ = n
    hess.format_ = highspy.HessianFormat.kTriangular
    hess.start_ = np.arange(n + 1, dtype=np.int32)
    hess.index_ = np.arange(n, dtype=np.int32)
    hess.value_ = diag
    return hess


def _model(settings: dict[str, Any], d: dict[str, np.ndarray]) -> Any:
    """A ``Highs`` with the options set and the QP ``d`` passed (module docstring)."""
    silence_highs_banner()
    h = highspy.Highs()
    for key, value in {**_FIXED, **settings}.items():
        if h.setOptionValue(key, value) != highspy.HighsStatus.kOk:
            raise SettingError("highs", key, value, "a value HiGHS accepts")
    rows, n = d["block"].shape
    lp = highspy.HighsLp()
    lp.num_col_, lp.num_row_ = n, rows
    lp.col_cost_, lp.col_lower_, lp.col_upper_ = d["cost"], d["lb"], d["ub"]
    lp.row_lower_, lp.row_upper_ = d["row_lo"], d["row_hi"]
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.arange(n + 1, dtype=np.int32) * rows
    lp.a_matrix_.index_ = np.tile(np.arange(rows, dtype=np.int32), n)
    lp.a_matrix_.value_ = d["block"].T.ravel()
    if h.passModel(lp) == highspy.HighsStatus.kError:
        raise RuntimeError("highs: passModel refused the QP")
    if h.passHessian(_hessian(d["hess"])) == highspy.HighsStatus.kError:
        raise RuntimeError("highs: passHessian refused the Hessian")
    return h


def _change(h: Any, d: dict[str, np.ndarray], cols: np.ndarray, rows: np.ndarray) -> None:
    """Replace the costs, bounds, rows' sides and matrix entries of the passed model."""
    n = cols.size
    h.changeColsCost(n, cols, d["cost"])
    h.changeColsBounds(n, cols, d["lb"], d["ub"])
    if rows.size:
        h.changeRowsBounds(rows.size, rows, d["row_lo"], d["row_hi"])
        block = d["block"]
        for i in range(rows.size):
            for j in range(n):
                h.changeCoeff(i, j, float(block[i, j]))


class BareHiGHS(BareLoop):
    """``HiGHSSolver``'s calls on pre-converted data: pass at step 0, change + run after."""

    def __init__(self, qps: Sequence[StepQP], solver: Solver) -> None:
        super().__init__(qps, solver)
        self.data = [_arrays(qp) for qp in qps]
        self.cols = np.arange(qps[0].n, dtype=np.int32)
        self.rows = np.arange(qps[0].m + qps[0].p, dtype=np.int32)
        self.h: Any = None

    def step(self, k: int) -> np.ndarray | None:
        d = self.data[k]
        if k == 0:
            self.h = _model(self.settings, d)
        else:
            _change(self.h, d, self.cols, self.rows)
            if not np.array_equal(d["hess"], self.data[k - 1]["hess"]):
                self.h.passHessian(_hessian(d["hess"]))
        self.h.run()
        if self.h.getModelStatus() != _MS.kOptimal:
            self.h.clearSolver()
            return None
        return np.asarray(self.h.getSolution().col_value)


class HiGHSSolver(LibrarySolver):
    """HiGHS's QP passed once per (n, m, p), then changed in place and re-run from the
    last basis (module docstring)."""

    name = "highs"
    packages = ("highspy", "numpy")
    how = (
        "highspy.Highs passModel + passHessian once per (n, m, p); per step changeColsCost, "
        "changeColsBounds, changeRowsBounds, changeCoeff + run(), warm from the last basis"
    )
    bare_loop = BareHiGHS

    def __init__(self, profile: str = "default", **settings: Any) -> None:
        super().__init__(profile, **settings)
        silence_highs_banner()
        probe = highspy.Highs()
        probe.setOptionValue("output_flag", False)
        ok = highspy.HighsStatus.kOk
        bad = sorted(k for k, v in self.settings.items() if probe.setOptionValue(k, v) != ok)
        if bad:
            raise UnknownSettingError(f"highs: unknown or invalid option(s) {bad}")

    def _reset(self) -> None:
        self._h: Any = None
        self._shape: tuple[int, int, int] | None = None
        self._G: np.ndarray | None = None

    def _solve(self, qp: StepQP) -> Solution:
        shape = (qp.n, qp.m, qp.p)
        d = _arrays(qp)
        setup_time = 0.0
        if shape != self._shape:
            t0 = clock()
            h = _model(self.settings, d)
            setup_time = clock() - t0
            self._h, self._shape, self._G = h, shape, qp.G
            self._cols = np.arange(qp.n, dtype=np.int32)
            self._rows = np.arange(qp.m + qp.p, dtype=np.int32)
            before = h.getRunTime()
            t0 = clock()
            h.run()
            solve_time = clock() - t0
        else:
            h = self._h
            before = h.getRunTime()
            t0 = clock()
            _change(h, d, self._cols, self._rows)
            if self._G is None or not np.array_equal(qp.G, self._G):
                h.passHessian(_hessian(d["hess"]))
                self._G = qp.G
            h.run()
            solve_time = clock() - t0
        backend = h.getRunTime() - before
        raw = h.getModelStatus()
        status = highs_status(raw)
        ok = status.has_solution
        sol = h.getSolution() if ok else None
        iterations = int(h.getInfo().qp_iteration_count)
        if not ok:
            h.clearSolver()  # the next step starts cold, not from a failed run's point
        return Solution(
            status,
            u=np.asarray(sol.col_value) if sol is not None else None,
            iterations=iterations,
            setup_time=setup_time,
            solve_time=solve_time,
            info={"raw_status": h.modelStatusToString(raw), "backend_reported_solve_time": backend},
            duals=highs_duals(sol, qp.m, qp.p) if sol is not None else None,
        )


register(HiGHSSolver)
