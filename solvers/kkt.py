"""Independent optimality checks: residuals computed from (qp, u) alone.

Solvers define "converged" differently, so the benchmark never trusts a solver's own
word; it recomputes these. The multipliers are estimated from ``u`` alone, so the check
needs nothing from the solver but its vector: one bounded least squares over every
multiplier at once (``scipy.optimize.lsq_linear``, BVLS), the equality multipliers free,
those of the bounds (and of the rows ``C u <= d``) treated as active signed (``>= 0``), a
zero-width bound of either sign. Its rows are the stationarity rows of every variable,
each divided by ``2 G_j``: the residual is measured per variable in units of u (how far
u_j alone would have to move), so a variable of weight 1e-6 counts as much as one of
weight 1e6. Whatever stationarity no multipliers of the right signs can absorb is left
as the residual (``Residuals.scaled_stationarity`` in units of u, ``stationarity`` in
cost-gradient units); the rows' violation and the complementarity of the estimated row
multipliers are reported beside it. ``solvers.claims`` computes the same residuals,
compiled, for the claim check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ProblemError
from .problem import StepQP
from .solution import Duals, split_box


@dataclass(frozen=True)
class Residuals:
    """Absolute residuals of a candidate ``u`` (units of u, or of the cost gradient)."""

    equality: float  # max |A u - b|
    bound: float  # max violation of lb <= u <= ub (0 when inside)
    stationarity: float  # max |2G(u - uhat) + A^T lam + mu| with sign-feasible mu
    active_tol: float  # distance to a bound under which it was treated as active
    inequality: float = 0.0  # max violation of C u <= d (units of C u; 0 without rows)
    complementarity: float = 0.0  # max nu_j (d_j - C_j u) over the estimated row multipliers
    #: max_j |2G(u - uhat) + A^T lam + mu|_j / (2 G_j), the same multipliers: units of u
    scaled_stationarity: float = 0.0
    #: its rounding: 16 eps max_j (|2G(u - uhat)|_j + |A^T lam|_j + |C^T nu|_j) / (2 G_j)
    #: over the variables it counts (free, or a bound's residual of the wrong sign)
    scaled_floor: float = 0.0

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


def _active(
    qp: StepQP,
    u: np.ndarray,
    active_tol: float,
    at_lb: np.ndarray | None,
    at_ub: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower-only, upper-only, both) masks (n,) of the active bounds: within
    ``active_tol`` of ``u`` (both sides within it: "both"), unless given; a given active
    bound of zero width is "both" (an active set names one side; either sign is allowed)."""
    if at_lb is None or at_ub is None:
        lo, hi = u <= qp.lb + active_tol, u >= qp.ub - active_tol
        both = lo & hi
    else:
        lo, hi = np.asarray(at_lb, dtype=bool), np.asarray(at_ub, dtype=bool)
        both = (lo & hi) | ((lo | hi) & (qp.lb == qp.ub))
    return lo & ~both, hi & ~both, both


def estimate_duals(
    qp: StepQP,
    u: np.ndarray,
    active_tol: float,
    at_lb: np.ndarray | None = None,
    at_ub: np.ndarray | None = None,
    active_rows: np.ndarray | None = None,
) -> Duals:
    """Multipliers of ``u`` estimated from an active set (the module's estimate).

    The bounds within ``active_tol`` of ``u`` (or those of ``at_lb`` / ``at_ub``) and the
    rows whose slack is within ``active_tol * max(1, |C_j|)`` (or ``active_rows``) are
    active; the inactive ones get 0. One bounded least squares over every multiplier
    (``lsq_linear``, BVLS) on the stationarity rows each divided by ``2 G_j`` (units of
    u): ``eq`` free, the active bounds' and rows' multipliers >= 0, a zero-width bound's of
    either sign. So the signs are constraints of the fit, not checked after it: when
    every variable is on a bound, any multipliers of the right signs that exist are
    found, and what none can absorb is left as a stationarity error. On an exact active
    set (the reference's) these are the exact multipliers.

    Parameters
    ----------
    qp : StepQP
        The problem (n, m, p).
    u : array, shape (n,)
        The candidate.
    active_tol : float
        Distance (units of u) under which a bound counts as active.
    at_lb, at_ub : bool arrays (n,), optional
        The active bounds, when known (then ``active_tol`` is not used for them).
    active_rows : bool array (p,), optional
        The active rows, when known.

    Returns
    -------
    Duals
        In the sign convention of ``solvers.solution``.
    """
    from scipy.optimize import lsq_linear

    u = np.asarray(u, dtype=float)
    n, m = qp.n, qp.m
    lo, hi, both = _active(qp, u, active_tol, at_lb, at_ub)
    grad = 2.0 * qp.G * (u - qp.uhat)
    lower, upper = np.zeros(n), np.zeros(n)
    p = qp.p if qp.has_inequalities else 0
    C = qp.C if qp.C is not None and p else np.zeros((0, n))
    if active_rows is not None:
        act = np.asarray(active_rows, dtype=bool)
    elif p:
        assert qp.d is not None
        slack = qp.d - C @ u
        act = slack <= active_tol * np.maximum(np.linalg.norm(C, axis=1), 1.0)
    else:
        act = np.zeros(0, dtype=bool)
    eye = np.eye(n)
    # stationarity: grad + A' lam + C_act' nu + mu_ub - mu_lb (+ free mu on zero-width) = 0
    M = np.hstack([qp.A.T, C[act].T, eye[:, hi], -eye[:, lo], eye[:, both]])
    k_row, k_hi, k_lo = int(act.sum()), int(hi.sum()), int(lo.sum())
    k_sign = k_row + k_hi + k_lo
    bounds_lo = np.concatenate(
        [np.full(m, -np.inf), np.zeros(k_sign), np.full(int(both.sum()), -np.inf)]
    )
    y = np.zeros(0)
    if M.shape[1]:
        scale = 0.5 / qp.G[:, None]  # each row in units of u
        y = lsq_linear(
            scale * M,
            -scale[:, 0] * grad,
            bounds=(bounds_lo, np.full(M.shape[1], np.inf)),
            method="bvls",
            tol=1e-14,
        ).x
        y[: m + k_row] = _refined(
            M[:, : m + k_row], scale[:, 0], grad, y[: m + k_row], (lo, hi, both), m
        )
    rows = np.zeros(qp.p)
    rows[act] = y[m : m + k_row]
    r = 2.0 * qp.G * (u - qp.uhat) + qp.A.T @ y[:m] + C[act].T @ rows[act]
    upper[hi] = np.maximum(-r[hi], 0.0)  # r = -upper <= 0 at an upper bound
    lower[lo] = np.maximum(r[lo], 0.0)  # r = lower >= 0 at a lower bound
    zl, zu = split_box(-r[both])
    lower[both], upper[both] = zl, zu
    return Duals(eq=y[:m], lower=lower, upper=upper, rows=rows)


def _violations(r: np.ndarray, lo: np.ndarray, hi: np.ndarray, both: np.ndarray) -> np.ndarray:
    """What of the stationarity rows ``r`` (n,) no bound multiplier of the right sign
    absorbs: all of a free variable's, the negative part at a lower bound, the positive
    part at an upper one, none of a zero-width one (cost-gradient units)."""
    v = np.abs(r)
    v[lo] = np.maximum(-r[lo], 0.0)
    v[hi] = np.maximum(r[hi], 0.0)
    v[both] = 0.0
    return v


def _refined(
    K: np.ndarray,
    w: np.ndarray,
    grad: np.ndarray,
    y: np.ndarray,
    masks: tuple[np.ndarray, np.ndarray, np.ndarray],
    m: int,
) -> np.ndarray:
    """The multipliers ``y`` of the columns ``K`` (equality rows, then active inequality
    rows), re-fitted by plain least squares (weights ``w``) on the rows that BVLS left to
    them: the free variables' and the bounds' whose rest has the wrong sign, the row
    multipliers at 0 kept there. Fitted jointly with the bounds' multipliers, a bound of
    a tiny G whose multiplier cancels a large (K y)_j spreads that cancellation's
    rounding onto y; the refit is kept when it leaves less (units of u)."""
    lo, hi, both = masks
    v0 = w * _violations(grad + K @ y, lo, hi, both)
    fit = (v0 > 0.0) | ~(lo | hi | both)  # rows no bound multiplier absorbs
    cols = np.concatenate([np.ones(m, dtype=bool), y[m:] > 0.0])
    if not fit.any() or not cols.any():
        return y
    z, *_ = np.linalg.lstsq(w[fit, None] * K[fit][:, cols], -w[fit] * grad[fit], rcond=None)
    y2 = y.copy()
    y2[cols] = z
    if np.any(y2[m:] < 0.0):
        return y
    v2 = w * _violations(grad + K @ y2, lo, hi, both)
    return y2 if float(np.sum(v2**2)) <= float(np.sum(v0**2)) else y


def _gradient_of_lagrangian(qp: StepQP, u: np.ndarray, duals: Duals) -> np.ndarray:
    """H u + g + A^T eq + upper - lower + C^T rows, shape (n,)."""
    r = 2.0 * qp.G * (np.asarray(u, dtype=float) - qp.uhat) + duals.box
    if qp.m:
        r = r + qp.A.T @ duals.eq
    if qp.C is not None and qp.p:
        r = r + qp.C.T @ duals.rows
    return r


def _check_shapes(qp: StepQP, duals: Duals) -> None:
    if not duals.fits(qp.n, qp.m, qp.p):
        raise ProblemError(
            "Duals",
            f"shapes (eq {duals.eq.size}, lower {duals.lower.size}, upper "
            f"{duals.upper.size}, rows {duals.rows.size}) do not fit a problem with "
            f"n = {qp.n}, m = {qp.m}, p = {qp.p}",
        )


def sign_violation(duals: Duals) -> float:
    """Largest wrong-signed bound or row multiplier, max(0, -lower, -upper, -rows)."""
    return float(
        max(
            0.0,
            -duals.lower.min(initial=0.0),
            -duals.upper.min(initial=0.0),
            -duals.rows.min(initial=0.0),
        )
    )


def primal_residual(qp: StepQP, u: np.ndarray) -> float:
    """qpbenchmark's primal residual (module docstring): the largest violation of
    ``A u = b``, ``lb <= u <= ub`` and ``C u <= d``, units of u / of C u."""
    u = np.asarray(u, dtype=float)
    return max(equality_residual(qp, u), bound_violation(qp, u), inequality_violation(qp, u))


def dual_residual(qp: StepQP, u: np.ndarray, duals: Duals) -> float:
    """qpbenchmark's dual residual ``|| H u + g + A^T eq + C^T rows + z_box ||_inf``
    (module docstring), cost-gradient units.

    Parameters
    ----------
    qp : StepQP
        The problem (n, m, p).
    u : array, shape (n,)
        The candidate.
    duals : Duals
        Its multipliers (shapes (m,), (n,), (n,), (p,)).

    Raises
    ------
    ValueError
        If the duals' shapes do not fit ``qp``.
    """
    _check_shapes(qp, duals)
    return float(np.max(np.abs(_gradient_of_lagrangian(qp, u, duals)), initial=0.0))


def duality_gap(qp: StepQP, u: np.ndarray, duals: Duals) -> float:
    """qpbenchmark's duality gap ``|u^T H u + g^T u + b^T eq + d^T rows + lb^T z_box^- +
    ub^T z_box^+|`` over the finite bounds (module docstring), cost units.

    Raises
    ------
    ValueError
        If the duals' shapes do not fit ``qp``.
    """
    _check_shapes(qp, duals)
    u = np.asarray(u, dtype=float)
    z = duals.box
    gap = float(np.dot(2.0 * qp.G * u, u) + np.dot(qp.q, u))
    if qp.m:
        gap += float(np.dot(qp.b, duals.eq))
    if qp.d is not None and qp.p:
        gap += float(np.dot(qp.d, duals.rows))
    fl, fu = np.isfinite(qp.lb), np.isfinite(qp.ub)
    gap += float(np.dot(qp.lb[fl], np.minimum(z[fl], 0.0)))
    gap += float(np.dot(qp.ub[fu], np.maximum(z[fu], 0.0)))
    return abs(gap)


def stationarity(qp: StepQP, u: np.ndarray, duals: Duals | None, active_tol: float) -> float:
    """The stationarity residual the benchmark logs (cost-gradient units).

    With the solver's ``duals``: ``|| H u + g + A^T eq + upper - lower + C^T rows ||_inf``
    (the dual residual) or the largest wrong-signed multiplier, whichever is larger.
    Without: the same residual for the multipliers ``estimate_duals`` fits with the bounds
    and rows within ``active_tol`` (the profile's tolerance) counted active.

    Raises
    ------
    ValueError
        If the duals' shapes do not fit ``qp``.
    """
    if duals is None:
        duals = estimate_duals(qp, u, active_tol)
    return max(dual_residual(qp, u, duals), sign_violation(duals))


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
        Absolute residuals; ``inequality`` and ``complementarity`` are 0 without rows;
        ``scaled_stationarity`` is the stationarity residual of each variable divided by
        its ``2 G_j`` (units of u), the measure the claim check holds to its tolerance.
    """
    u = np.asarray(u, dtype=float)
    duals = estimate_duals(qp, u, active_tol)
    lagrangian = _gradient_of_lagrangian(qp, u, duals)
    grad = 2.0 * qp.G * (u - qp.uhat)
    size = np.abs(grad) + (np.abs(qp.A.T * duals.eq).sum(axis=1) if qp.m else 0.0)
    if qp.C is not None and qp.p:
        size = size + np.abs(qp.C.T * duals.rows).sum(axis=1)
    lo, hi, both = _active(qp, u, active_tol, None, None)
    counts = ~(lo | hi | both) | (np.abs(lagrangian) > 0.0)
    floor = 16.0 * np.finfo(float).eps * float(np.max((size * (0.5 / qp.G))[counts], initial=0.0))
    comp = 0.0
    if qp.has_inequalities:
        assert qp.C is not None and qp.d is not None
        comp = float(np.max(duals.rows * np.maximum(qp.d - qp.C @ u, 0.0), initial=0.0))
    return Residuals(
        equality=equality_residual(qp, u),
        bound=bound_violation(qp, u),
        stationarity=max(dual_residual(qp, u, duals), sign_violation(duals)),
        active_tol=active_tol,
        inequality=inequality_violation(qp, u),
        complementarity=comp,
        scaled_stationarity=float(np.max(np.abs(lagrangian) * (0.5 / qp.G), initial=0.0)),
        scaled_floor=floor,
    )
