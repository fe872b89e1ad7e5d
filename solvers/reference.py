"""``reference``: the exact answer every other solver is measured against.

For n <= ``enumerate_up_to`` (default 8) it enumerates every active set (each variable
free, at its lower bound or at its upper bound: 3^n sets), solves the equality-constrained
QP on the free variables in closed form, and keeps the feasible candidate of least cost.
The cost is strictly convex (G > 0), so the optimum is unique and is the solution of its
own active set: the enumeration is exact up to floating point, and proves infeasibility
when no candidate is feasible. Beyond that size it takes the active set from a quadprog
solve (Goldfarb-Idnani, a dual active-set method), re-solves on it exactly and accepts it
only if the KKT conditions hold to ``kkt_tol``; otherwise it reports an error.
"""

from __future__ import annotations

import itertools
from functools import lru_cache

import numpy as np

from .base import Solver, clock
from .kkt import residuals
from .problem import StepQP
from .registry import register
from .solution import Solution, Status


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
    return max(1.0, float(np.max(np.abs(finite), initial=0.0)))


def _primal_scale(qp: StepQP) -> float:
    """Magnitude of what a residual of ``A u = b``, ``lb <= u <= ub`` is made of, uhat
    excluded: a target of 1e10 must not loosen the feasibility test to 1 (issue 10). A
    candidate far from the box adds its own ``|A| |u|`` (see ``enumerate_active_sets``)."""
    finite = np.concatenate([qp.b, qp.lb[np.isfinite(qp.lb)], qp.ub[np.isfinite(qp.ub)]])
    return max(1.0, float(np.max(np.abs(finite), initial=0.0)))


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
    ok = (eq <= eq_tol) & (u >= qp.lb - feas_tol).all(axis=1) & (u <= qp.ub + feas_tol).all(axis=1)
    info = {"method": "enumeration", "active_sets_tried": int(len(S))}
    if not ok.any():
        return None, info
    f = np.where(ok, ((u - qp.uhat) ** 2 * qp.G).sum(axis=1), np.inf)
    k = int(np.argmin(f))
    info["active_set"] = S[k].astype(int).tolist()
    return np.clip(u[k], qp.lb, qp.ub), info


class ReferenceSolver(Solver):
    """Exact (enumeration) or verified (quadprog + KKT check) answer; see module docstring."""

    name = "reference"
    family = "exact"
    packages = ("numpy",)
    how = (
        "no state: active-set enumeration (3^n sets) for n <= 8, else quadprog's active set "
        "re-solved exactly and KKT-verified"
    )

    def _solve(self, qp: StepQP) -> Solution:
        enumerate_up_to = int(self.settings.get("enumerate_up_to", 8))
        kkt_tol = float(self.settings.get("kkt_tol", 1e-9))
        feas_tol = 1e-10 * _primal_scale(qp)
        t0 = clock()
        if qp.n <= enumerate_up_to:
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
        info["kkt"] = {
            "equality": res.equality,
            "bound": res.bound,
            "stationarity": res.stationarity,
        }
        scale = _scale(qp) * max(1.0, float(np.max(qp.G)))
        primal = _primal_scale(qp) * max(1.0, float(np.abs(qp.A).max(initial=0.0)))
        if res.primal > kkt_tol * primal or res.stationarity > kkt_tol * scale:
            info["reason"] = "KKT check failed"
            return Solution(Status.ERROR, solve_time=elapsed, info=info)
        return Solution(
            Status.OPTIMAL,
            u=u,
            solve_time=elapsed,
            iterations=info.get("active_sets_tried"),
            info=info,
        )

    def _verified(self, qp: StepQP, feas_tol: float) -> tuple[np.ndarray | None, dict]:
        import quadprog  # dense dual active-set, exact up to rounding on small problems

        n = qp.n
        fin_lb, fin_ub = np.isfinite(qp.lb), np.isfinite(qp.ub)
        C = np.hstack([qp.A.T, np.eye(n)[:, fin_lb], -np.eye(n)[:, fin_ub]])
        d = np.concatenate([qp.b, qp.lb[fin_lb], -qp.ub[fin_ub]])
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
        u, eq = solve_on_active_set(qp, fixed, np.where(at_lb, qp.lb, qp.ub)[fixed])
        return np.clip(u, qp.lb, qp.ub), {
            "method": "quadprog+kkt",
            "active_set": (at_lb * 1 + at_ub * 2).tolist(),
        }


register(ReferenceSolver)
