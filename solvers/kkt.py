"""Independent optimality checks: residuals computed from (qp, u) alone.

Solvers define "converged" differently, so the benchmark never trusts a solver's own
word; it recomputes these. The multipliers are estimated from ``u`` (least squares on
the stationarity rows of the variables that are off their bounds), so the check needs
nothing from the solver but its vector.

With general inequality rows ``C u <= d`` (``qp.has_inequalities``) the estimate is a
bounded least squares over every multiplier at once (``scipy.optimize.lsq_linear``): the
equality multipliers free, those of the rows and bounds treated as active signed
(``>= 0``), so a wrong-signed multiplier shows up as stationarity; the rows' violation and
the complementarity of the estimated multipliers are reported beside it. Without such rows
the original computation runs unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .problem import StepQP


@dataclass(frozen=True)
class Residuals:
    """Absolute residuals of a candidate ``u`` (units of u, or of the cost gradient)."""

    equality: float  # max |A u - b|
    bound: float  # max violation of lb <= u <= ub (0 when inside)
    stationarity: float  # max |2G(u - uhat) + A^T lam + mu| with sign-feasible mu
    active_tol: float  # distance to a bound under which it was treated as active
    inequality: float = 0.0  # max violation of C u <= d (units of C u; 0 without rows)
    complementarity: float = 0.0  # max nu_j (d_j - C_j u) over the estimated row multipliers

    @property
    def primal(self) -> float:
        return max(self.equality, self.bound, self.inequality)


def equality_residual(qp: StepQP, u: np.ndarray) -> float:
    if qp.m == 0:
        return 0.0
    return float(np.max(np.abs(qp.A @ u - qp.b)))


def bound_violation(qp: StepQP, u: np.ndarray) -> float:
    v = np.maximum(qp.lb - u, 0.0)
    w = np.maximum(u - qp.ub, 0.0)
    return float(max(v.max(initial=0.0), w.max(initial=0.0)))


def inequality_violation(qp: StepQP, u: np.ndarray) -> float:
    """max(C u - d, 0) (0 without inequality rows), units of C u."""
    return qp.inequality_violation(u)


def _residuals_with_rows(qp: StepQP, u: np.ndarray, active_tol: float) -> Residuals:
    """Residuals when ``qp`` has rows C u <= d (see module docstring)."""
    from scipy.optimize import lsq_linear

    assert qp.C is not None and qp.d is not None
    n, m = qp.n, qp.m
    grad = 2.0 * qp.G * (u - qp.uhat)
    at_lb = u <= qp.lb + active_tol
    at_ub = u >= qp.ub - active_tol
    both = at_lb & at_ub
    slack = qp.d - qp.C @ u
    norms = np.linalg.norm(qp.C, axis=1)
    act = slack <= active_tol * np.maximum(norms, 1.0)
    eye = np.eye(n)
    # stationarity: grad + A' lam + C_act' nu + mu_ub - mu_lb (+ free mu on zero-width) = 0
    cols = [qp.A.T, qp.C[act].T, eye[:, at_ub & ~both], -eye[:, at_lb & ~both], eye[:, both]]
    M = np.hstack(cols)
    k_eq, k_row = m, int(act.sum())
    k_sign = k_row + int((at_ub & ~both).sum()) + int((at_lb & ~both).sum())
    lo = np.concatenate(
        [np.full(k_eq, -np.inf), np.zeros(k_sign), np.full(int(both.sum()), -np.inf)]
    )
    hi = np.full(M.shape[1], np.inf)
    if M.shape[1]:
        sol = lsq_linear(M, -grad, bounds=(lo, hi), method="bvls", tol=1e-14)
        y = sol.x
        r = grad + M @ y
    else:
        y = np.zeros(0)
        r = grad
    nu = np.zeros(qp.p)
    nu[act] = y[k_eq : k_eq + k_row]
    comp = float(np.max(nu * np.maximum(slack, 0.0), initial=0.0))
    return Residuals(
        equality=equality_residual(qp, u),
        bound=bound_violation(qp, u),
        stationarity=float(np.max(np.abs(r), initial=0.0)),
        active_tol=active_tol,
        inequality=inequality_violation(qp, u),
        complementarity=comp,
    )


def residuals(qp: StepQP, u: np.ndarray, active_tol: float = 1e-9) -> Residuals:
    """All residuals of ``u`` for ``qp``; a bound within ``active_tol`` counts as active.

    Parameters
    ----------
    qp : StepQP
        The problem (n variables, m equality rows, p inequality rows).
    u : array, shape (n,)
        The candidate (dimensionless).
    active_tol : float
        Distance (units of u) under which a bound counts as active; a row ``C_j u <= d_j``
        counts as active when its slack is within ``active_tol * max(1, |C_j|)``.

    Returns
    -------
    Residuals
        Absolute residuals; ``inequality`` and ``complementarity`` are 0 without rows.
    """
    u = np.asarray(u, dtype=float)
    if qp.has_inequalities:
        return _residuals_with_rows(qp, u, active_tol)
    grad = 2.0 * qp.G * (u - qp.uhat)
    at_lb = u <= qp.lb + active_tol
    at_ub = u >= qp.ub - active_tol
    free = ~(at_lb | at_ub)
    lam = np.zeros(qp.m)
    if qp.m and free.any():
        lam, *_ = np.linalg.lstsq(qp.A[:, free].T, -grad[free], rcond=None)
    elif qp.m:
        # Every variable on a bound: any lam works for the free rows; choose the one
        # that makes the bound multipliers sign-feasible in least squares.
        lam, *_ = np.linalg.lstsq(qp.A.T, -grad, rcond=None)
    r = grad + (qp.A.T @ lam if qp.m else 0.0)
    # mu = -r must be >= 0 at an upper bound (pushes u down) and <= 0 at a lower bound.
    stat = np.abs(r).copy()
    both = at_lb & at_ub  # zero-width bound: any sign
    stat[both] = 0.0
    up = at_ub & ~both
    lo = at_lb & ~both
    stat[up] = np.maximum(r[up], 0.0)  # r <= 0 needed at an upper bound
    stat[lo] = np.maximum(-r[lo], 0.0)  # r >= 0 needed at a lower bound
    return Residuals(
        equality=equality_residual(qp, u),
        bound=bound_violation(qp, u),
        stationarity=float(stat.max(initial=0.0)),
        active_tol=active_tol,
    )
