"""``reference``: the exact answer every other solver is measured against.

For n <= ``enumerate_up_to`` (default 5) it enumerates every active set (each variable
free, at its lower bound or at its upper bound: 3^n sets), solves the equality-constrained
QP on the free variables in closed form, and keeps the feasible candidate of least cost.
The cost is strictly convex (G > 0), so the optimum is unique and is the solution of its
own active set: the enumeration is exact up to floating point, and proves infeasibility
when no candidate is feasible. Beyond that size it takes the active set from a quadprog
solve (Goldfarb-Idnani, a dual active-set method), re-solves on it exactly and accepts it
only if the KKT conditions hold to ``kkt_tol``; otherwise, up to ``enumerate_fallback_up_to``
(default 8) joints it enumerates after all, beyond it reports an error.

Why 5: measured per QP on this project's 2-core machine (2 rows, random bounds), the
enumeration takes about 0.7 ms at n = 3, 1.5 ms at 5, 13 ms at 7 and 60 ms at 8; the
verified active set 0.2-1 ms at any n up to 20 (``enumerate_up_to`` is a setting).

General inequality rows ``C u <= d`` (``qp.has_inequalities``) add one more choice per
row, active (held as an equality) or not: the enumeration then runs over the 3^n bound
states times the 2^p row subsets, while that product is at most ``enumerate_sets``
(default 20000); beyond, quadprog takes the rows as well, and its active set (bounds and
rows) is re-solved and KKT-checked the same way. Without rows both paths run exactly as
before.

Duals: exact, from the answer's own active set (``info["active_set"]``, and
``info["active_rows"]`` with rows): ``solvers.kkt.estimate_duals`` on that set, whose
least-squares fit is exact there (``reference_duals``).
"""

from __future__ import annotations

import itertools
from functools import lru_cache
from typing import Any

import numpy as np

from .base import Solver, clock
from .kkt import estimate_duals, residuals
from .problem import StepQP
from .registry import register
from .solution import Duals, Solution, Status


def solve_on_active_set(
    qp: StepQP, fixed: np.ndarray, values: np.ndarray
) -> tuple[np.ndarray, float]:
    """Minimise the cost with ``u[fixed] = values`` and ``A u = b``, ignoring other bounds.

    Returns (u, equality residual). With diagonal G, substituting
    ``u_f = uhat_f + D y`` with ``D = diag(1 / sqrt(G_f))`` makes the cost ``|y|^2``, so
    ``y`` is the minimum-norm solution of ``(A_f D) y = r - A_f uhat_f``: ``lstsq`` on
    ``A_f D`` (whose condition number is the square root of that of the normal matrix
    ``A_f D^2 A_f^T``, which matters when G spans 1e-3..1e3) handles rank-deficient rows
    (the residual then tells whether the rows were consistent).
    """
    u = np.empty(qp.n)
    u[fixed] = values
    free = ~fixed
    r = qp.b - qp.A[:, fixed] @ values if qp.m else np.zeros(0)
    uh = qp.uhat[free]
    if qp.m == 0 or not free.any():
        u[free] = uh
    else:
        Af = qp.A[:, free]
        d = 1.0 / np.sqrt(qp.G[free])
        y, *_ = np.linalg.lstsq(Af * d, r - Af @ uh, rcond=None)
        u[free] = uh + d * y
        # one refinement step: with |uhat| >> |u| the sum above cancels; the correction
        # (in the G-weighted row space, so stationarity is kept) restores A u = b
        z, *_ = np.linalg.lstsq(Af * d, r - Af @ u[free], rcond=None)
        u[free] += d * z
    eq = float(np.max(np.abs(qp.A @ u - qp.b))) if qp.m else 0.0
    return u, eq


def _scale(qp: StepQP) -> float:
    """Magnitude of the data (uhat included): the scale of the cost gradient."""
    finite = np.concatenate([qp.b, qp.lb[np.isfinite(qp.lb)], qp.ub[np.isfinite(qp.ub)], qp.uhat])
    if qp.d is not None:
        finite = np.concatenate([finite, qp.d])
    return max(1.0, float(np.max(np.abs(finite), initial=0.0)))


def _primal_scale(qp: StepQP) -> float:
    """Magnitude of what a residual of ``A u = b``, ``lb <= u <= ub`` (and ``C u <= d``) is
    made of, uhat excluded: a target of 1e10 must not loosen the feasibility test to 1.
    A candidate far from the box adds its own ``|A| |u|`` (``_solve_states``)."""
    finite = np.concatenate([qp.b, qp.lb[np.isfinite(qp.lb)], qp.ub[np.isfinite(qp.ub)]])
    if qp.d is not None:
        finite = np.concatenate([finite, qp.d])
    return max(1.0, float(np.max(np.abs(finite), initial=0.0)))


def with_rows_as_equalities(qp: StepQP, rows: np.ndarray) -> StepQP:
    """``qp`` without its inequality rows, the rows ``rows`` (bool (p,)) held as
    equalities below ``A u = b`` instead."""
    assert qp.C is not None and qp.d is not None
    return StepQP(
        G=qp.G,
        uhat=qp.uhat,
        A=np.vstack([qp.A, qp.C[rows]]),
        b=np.concatenate([qp.b, qp.d[rows]]),
        lb=qp.lb,
        ub=qp.ub,
    )


@lru_cache(maxsize=16)
def _state_table(n: int) -> np.ndarray:
    """Every active set of n variables, in itertools.product order: (3^n, n) of
    0 (free), 1 (at its lower bound), 2 (at its upper bound)."""
    return np.array(list(itertools.product((0, 1, 2), repeat=n)), dtype=np.int8)


def enumerate_active_sets(qp: StepQP, feas_tol: float) -> tuple[np.ndarray | None, dict]:
    """Exact solve by enumeration; returns (u or None if infeasible, info).

    All active sets are solved at once: for each, the free variables solve the same
    scaled least-squares system as ``solve_on_active_set`` (``u_f = uhat_f + D y`` with
    ``y`` the minimum-norm solution of ``A_f D y = r``, here by a stacked pseudo-inverse),
    the fixed ones sit on their bound. The feasible candidate of least cost wins (ties:
    the first in product order).
    """
    S = _state_table(qp.n)
    zero_width = qp.lb == qp.ub
    keep = ~((S == 1) & ~np.isfinite(qp.lb)).any(axis=1) & ~((S == 2) & ~np.isfinite(qp.ub)).any(
        axis=1
    )
    keep &= ~((S != 1) & zero_width).any(axis=1)  # a zero-width bound is always fixed (state 1)
    S = S[keep]
    if qp.has_inequalities:
        return _enumerate_with_rows(qp, S, feas_tol)
    u, eq, eq_tol = _solve_states(qp, S, feas_tol)
    ok = (eq <= eq_tol) & (u >= qp.lb - feas_tol).all(axis=1) & (u <= qp.ub + feas_tol).all(axis=1)
    info = {"method": "enumeration", "active_sets_tried": int(len(S))}
    if not ok.any():
        return None, info
    f = np.where(ok, ((u - qp.uhat) ** 2 * qp.G).sum(axis=1), np.inf)
    k = int(np.argmin(f))
    info["active_set"] = S[k].astype(int).tolist()
    return np.clip(u[k], qp.lb, qp.ub), info


def _solve_states(
    qp: StepQP, S: np.ndarray, feas_tol: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The equality-constrained minimiser for every bound state in ``S`` (K, n), its
    equality residual and the residual each may have: (u (K, n), eq (K,), eq_tol (K,)).
    Inequality rows of ``qp`` are ignored."""
    fixed = S > 0
    values = np.where(fixed, np.where(S == 1, qp.lb, qp.ub), 0.0)  # (K, n)
    u = np.where(fixed, values, qp.uhat)
    if qp.m:
        d = 1.0 / np.sqrt(qp.G)
        r = qp.b - u @ qp.A.T  # (K, m)
        M = qp.A[None, :, :] * np.where(fixed, 0.0, d)[:, None, :]  # (K, m, n): A_f D
        pinv = np.linalg.pinv(M)
        y = np.einsum("knm,km->kn", pinv, r)
        u = np.where(fixed, values, qp.uhat + d * y)
        # one refinement step (as in solve_on_active_set): restores A u = b where a huge
        # uhat made the sum above cancel
        z = np.einsum("knm,km->kn", pinv, qp.b - u @ qp.A.T)
        u = np.where(fixed, values, u + d * z)
        eq = np.abs(u @ qp.A.T - qp.b).max(axis=1)
        # a candidate far outside the box rounds at its own magnitude
        eq_tol = np.maximum(feas_tol, 1e-10 * np.abs(qp.A).max() * np.abs(u).max(axis=1))
    else:
        eq = np.zeros(len(S))
        eq_tol = np.full(len(S), feas_tol)
    return u, eq, eq_tol


def _enumerate_with_rows(
    qp: StepQP, S: np.ndarray, feas_tol: float
) -> tuple[np.ndarray | None, dict]:
    """Enumeration over the bound states ``S`` times every subset of the inequality rows
    (each held as an equality); the feasible candidate of least cost wins."""
    assert qp.C is not None and qp.d is not None
    p = qp.p
    tol_rows = feas_tol * np.maximum(np.linalg.norm(qp.C, axis=1), 1.0)
    best: tuple[float, np.ndarray, list[int], list[int]] | None = None
    tried = 0
    for subset in itertools.product((False, True), repeat=p):
        rows = np.array(subset, dtype=bool)
        sub = with_rows_as_equalities(qp, rows)
        u, eq, eq_tol = _solve_states(sub, S, feas_tol)
        tried += len(S)
        ok = (
            (eq <= eq_tol)
            & (u >= qp.lb - feas_tol).all(axis=1)
            & (u <= qp.ub + feas_tol).all(axis=1)
            & (u @ qp.C.T <= qp.d + tol_rows).all(axis=1)
        )
        if not ok.any():
            continue
        f = np.where(ok, ((u - qp.uhat) ** 2 * qp.G).sum(axis=1), np.inf)
        k = int(np.argmin(f))
        if best is None or f[k] < best[0]:
            best = (float(f[k]), u[k], S[k].astype(int).tolist(), rows.astype(int).tolist())
    info: dict = {"method": "enumeration", "active_sets_tried": tried}
    if best is None:
        return None, info
    info["active_set"], info["active_rows"] = best[2], best[3]
    return np.clip(best[1], qp.lb, qp.ub), info


def reference_duals(qp: StepQP, u: np.ndarray, info: dict) -> Duals:
    """The multipliers of the reference answer ``u`` on its active set (module docstring):
    a ``Duals``, exact up to rounding."""
    state = np.asarray(info["active_set"], dtype=int)
    rows = info.get("active_rows")
    return estimate_duals(
        qp,
        u,
        0.0,
        at_lb=state == 1,
        at_ub=state == 2,
        active_rows=None if rows is None else np.asarray(rows, dtype=bool),
    )


def enumeration_size(qp: StepQP) -> int:
    """Active sets the enumeration would try: 3^n, times 2^p with inequality rows."""
    return 3**qp.n * 2**qp.p


class ReferenceSolver(Solver):
    """Exact (enumeration) or verified (quadprog + KKT check) answer; see module docstring."""

    name = "reference"
    family = "exact"
    packages = ("numpy",)
    how = (
        "no state: active-set enumeration (3^n sets) for n <= 5, else quadprog's active set "
        "re-solved exactly and KKT-verified (enumeration after all if that fails, n <= 8)"
    )

    def _solve(self, qp: StepQP) -> Solution:
        enumerate_up_to = int(self.settings.get("enumerate_up_to", 5))
        fallback_up_to = int(self.settings.get("enumerate_fallback_up_to", 8))
        enumerate_sets = int(self.settings.get("enumerate_sets", 20000))
        feas_tol = 1e-10 * _primal_scale(qp)
        t0 = clock()
        small = qp.n <= enumerate_up_to
        if qp.has_inequalities:
            small = small and enumeration_size(qp) <= enumerate_sets
        if small:
            u, info = enumerate_active_sets(qp, feas_tol)
            elapsed = clock() - t0
            if u is None:
                return Solution(Status.INFEASIBLE, solve_time=elapsed, info=info)
        else:
            u, info = self._verified(qp, feas_tol)
            elapsed = clock() - t0
            if u is None:
                return Solution(info.pop("status"), solve_time=elapsed, info=info)
        res = residuals(qp, u, active_tol=max(feas_tol, 1e-12))
        can_enumerate = qp.n <= fallback_up_to and (
            not qp.has_inequalities or enumeration_size(qp) <= enumerate_sets
        )
        if info["method"] != "enumeration" and can_enumerate and not self._kkt_ok(qp, res):
            u, info = enumerate_active_sets(qp, feas_tol)
            info["verified_failed"] = True
            elapsed = clock() - t0
            if u is None:
                return Solution(Status.INFEASIBLE, solve_time=elapsed, info=info)
            res = residuals(qp, u, active_tol=max(feas_tol, 1e-12))
        info["kkt"] = {
            "equality": res.equality,
            "bound": res.bound,
            "stationarity": res.stationarity,
            "scaled_stationarity": res.scaled_stationarity,
        }
        if qp.has_inequalities:
            info["kkt"]["inequality"] = res.inequality
            info["kkt"]["complementarity"] = res.complementarity
        if not self._kkt_ok(qp, res):
            info["reason"] = "KKT check failed"
            return Solution(Status.ERROR, solve_time=elapsed, info=info)
        return Solution(
            Status.OPTIMAL,
            u=u,
            solve_time=elapsed,
            iterations=info.get("active_sets_tried"),
            info=info,
            duals=reference_duals(qp, u, info),
        )

    def _kkt_ok(self, qp: StepQP, res: Any) -> bool:
        """The KKT conditions hold to ``kkt_tol`` relative to the problem's scale: the
        primal residuals, and the claim check's stationarity (multipliers of the right
        signs fitted, each variable's residual in units of u: ``solvers.kkt``) relative to
        the magnitude of the data, uhat included, above its own rounding floor."""
        kkt_tol = float(self.settings.get("kkt_tol", 1e-9))
        primal = _primal_scale(qp) * max(1.0, float(np.abs(qp.A).max(initial=0.0)))
        stat_tol = kkt_tol * _scale(qp) + res.scaled_floor
        return bool(res.primal <= kkt_tol * primal and res.scaled_stationarity <= stat_tol)

    def _verified(self, qp: StepQP, feas_tol: float) -> tuple[np.ndarray | None, dict]:
        import quadprog  # dense dual active-set, exact up to rounding on small problems

        n = qp.n
        fin_lb, fin_ub = np.isfinite(qp.lb), np.isfinite(qp.ub)
        C = np.hstack([qp.A.T, np.eye(n)[:, fin_lb], -np.eye(n)[:, fin_ub]])
        d = np.concatenate([qp.b, qp.lb[fin_lb], -qp.ub[fin_ub]])
        if qp.has_inequalities:
            assert qp.C is not None and qp.d is not None
            C = np.hstack([C, -qp.C.T])  # quadprog: C' x >= d, so -C u >= -d
            d = np.concatenate([d, -qp.d])
        try:
            x = quadprog.solve_qp(np.diag(2.0 * qp.G), 2.0 * qp.G * qp.uhat, C, d, meq=qp.m)[0]
        except ValueError as exc:
            status = (
                Status.INFEASIBLE if "constraints are inconsistent" in str(exc) else Status.ERROR
            )
            return None, {"method": "quadprog+kkt", "status": status, "exception": str(exc)}
        tol = 1e-8 * _scale(qp)
        at_lb = fin_lb & (x <= qp.lb + tol)
        at_ub = fin_ub & (x >= qp.ub - tol) & ~at_lb
        fixed = at_lb | at_ub
        info: dict = {"method": "quadprog+kkt", "active_set": (at_lb * 1 + at_ub * 2).tolist()}
        target = qp
        if qp.has_inequalities:
            assert qp.C is not None and qp.d is not None
            rows = qp.d - qp.C @ x <= tol * np.maximum(np.linalg.norm(qp.C, axis=1), 1.0)
            target = with_rows_as_equalities(qp, rows)
            info["active_rows"] = rows.astype(int).tolist()
        u, eq = solve_on_active_set(target, fixed, np.where(at_lb, qp.lb, qp.ub)[fixed])
        return np.clip(u, qp.lb, qp.ub), info


register(ReferenceSolver)
