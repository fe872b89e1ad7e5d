"""Independent optimality checks: residuals computed from (qp, u) alone.

Solvers define "converged" differently, so the benchmark never trusts a solver's own
word; it recomputes these. The multipliers are estimated from ``u`` (least squares on
the stationarity rows of the variables that are off their bounds), so the check needs
nothing from the solver but its vector.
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

    @property
    def primal(self) -> float:
        return max(self.equality, self.bound)


def equality_residual(qp: StepQP, u: np.ndarray) -> float:
    if qp.m == 0:
        return 0.0
    return float(np.max(np.abs(qp.A @ u - qp.b)))


def bound_violation(qp: StepQP, u: np.ndarray) -> float:
    v = np.maximum(qp.lb - u, 0.0)
    w = np.maximum(u - qp.ub, 0.0)
    return float(max(v.max(initial=0.0), w.max(initial=0.0)))


def residuals(qp: StepQP, u: np.ndarray, active_tol: float = 1e-9) -> Residuals:
    """All residuals of ``u`` for ``qp``; a bound within ``active_tol`` counts as active."""
    u = np.asarray(u, dtype=float)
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
