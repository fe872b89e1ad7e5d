"""The claim check's residuals, compiled: what ``Solver.solve`` holds a library's
``optimal`` against (issue 10, class 2).

The same quantities as ``solvers.kkt.residuals`` (max |A u - b|, the bound violation, and
the stationarity residual with the multipliers estimated from ``u`` by least squares on
the rows of the variables off their bounds), computed by one numba kernel: the check runs
after every solve, and numpy's per-call costs (about 80 us for the paper's n = 3) would
have dwarfed the fastest solvers' 2-40 us. The kernel takes the problem as ``StepQP.packed``
(one argument; A read as q[4n + m + k n + i]) and works in one scratch array, with no
array made or sliced on its usual path (numba's allocations and reference counting were
most of its time, and contend across the threads of a batch).

The decision on those residuals is one rule, ``claim_kept`` (and ``stopped_at_time_limit``
for failures), written with operators only, so that ``Solver._claim_checked`` applies it
to one answer's floats and ``solvers.batch.decide`` to a batch's arrays; ``mark_inaccurate``
/ ``mark_time_limit`` record a changed status in a ``Solution``'s info, for both.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from .flat_cholesky import chol_subst
from .solution import Solution, Status


@njit(cache=True)
def claim_work_size(n: int, m: int) -> int:
    """Length of the scratch array ``claim_residuals_into`` needs (n variables, m rows)."""
    return 3 * n + m * m + 2 * m


@njit(cache=True)
def _multipliers(q, n, m, nfree, w, o_grad, o_state, o_N, o_y, o_x):  # pragma: no cover
    """The least-squares multipliers argmin |A_R^T lam + grad_R| over the rows R of the
    free variables (all of them when none is free; grad and the bound states read from
    w at o_grad, o_state) into w[o_x:o_x + m]: Cholesky of the
    normal equations when they are well conditioned (the usual case: no LAPACK call),
    else LAPACK's SVD-based lstsq (rank-deficient rows, e.g. a duplicated equality)."""
    oA = 4 * n + m
    for i in range(m):
        yi = 0.0
        for j in range(n):
            if nfree == 0 or w[o_state + j] == 0.0:
                yi -= q[oA + i * n + j] * w[o_grad + j]
        w[o_y + i] = yi
        for k in range(i + 1):
            t = 0.0
            for j in range(n):
                if nfree == 0 or w[o_state + j] == 0.0:
                    t += q[oA + i * n + j] * q[oA + k * n + j]
            w[o_N + i * m + k] = t
    scale = 0.0
    for i in range(m):
        scale = max(scale, w[o_N + i * m + i])
    ok = scale > 0.0
    # lower Cholesky factor in place of the lower triangle of N
    for i in range(m):
        if not ok:
            break
        for j in range(i + 1):
            acc = w[o_N + i * m + j]
            for k in range(j):
                acc -= w[o_N + i * m + k] * w[o_N + j * m + k]
            if i == j:
                if acc <= 1e-10 * scale:  # near-singular: leave it to the SVD
                    ok = False
                    break
                w[o_N + i * m + i] = np.sqrt(acc)
            else:
                w[o_N + i * m + j] = acc / w[o_N + j * m + j]
    if ok:
        chol_subst(w, o_N, o_y, o_x, m)
        return
    rows = nfree if nfree > 0 else n
    M = np.empty((rows, m))  # the rare rank-deficient case: arrays for LAPACK
    rhs = np.empty(rows)
    r = 0
    for j in range(n):
        if nfree == 0 or w[o_state + j] == 0.0:
            for i in range(m):
                M[r, i] = q[oA + i * n + j]
            rhs[r] = -w[o_grad + j]
            r += 1
    sol = np.linalg.lstsq(M, rhs)[0]
    for i in range(m):
        w[o_x + i] = sol[i]


@njit(cache=True)
def claim_residuals_into(q, u, tol, w):  # pragma: no cover - compiled
    """``claim_residuals`` with its scratch ``w`` given (length at least
    ``claim_work_size(n, m)``; a batch gives each problem a row of one array)."""
    n = u.shape[0]
    m = (q.shape[0] - 4 * n) // (n + 1)
    oA = 4 * n + m
    o_grad, o_state, o_r = 0, n, 2 * n
    o_N = 3 * n
    o_y = o_N + m * m
    o_x = o_y + m
    eq = 0.0
    for i in range(m):
        r = -q[4 * n + i]
        for j in range(n):
            r += q[oA + i * n + j] * u[j]
        eq = max(eq, abs(r))
    # w[o_state + j]: 0 free, 1 at lb, 2 at ub, 3 both
    bound = 0.0
    gmax = 0.0
    Gmax = 0.0
    nfree = 0
    for j in range(n):
        lbj, ubj = q[2 * n + j], q[3 * n + j]
        bound = max(bound, lbj - u[j], u[j] - ubj)
        g = 2.0 * q[j] * (u[j] - q[n + j])
        w[o_grad + j] = g
        gmax = max(gmax, abs(g))
        Gmax = max(Gmax, q[j])
        lo = u[j] <= lbj + tol
        hi = u[j] >= ubj - tol
        w[o_state + j] = (1.0 if lo else 0.0) + (2.0 if hi else 0.0)
        if w[o_state + j] == 0.0:
            nfree += 1
    for j in range(n):
        w[o_r + j] = w[o_grad + j]
    if m > 0:
        _multipliers(q, n, m, nfree, w, o_grad, o_state, o_N, o_y, o_x)
        for j in range(n):
            for i in range(m):
                w[o_r + j] += q[oA + i * n + j] * w[o_x + i]
    stat = 0.0
    for j in range(n):
        sj = w[o_state + j]
        rj = w[o_r + j]
        if sj == 0.0:
            v = abs(rj)
        elif sj == 1.0:
            v = max(-rj, 0.0)  # r >= 0 needed at a lower bound
        elif sj == 2.0:
            v = max(rj, 0.0)  # r <= 0 needed at an upper bound
        else:
            v = 0.0
        stat = max(stat, v)
    eps = 2.220446049250313e-16
    return eq, bound, stat, tol * max(1.0, 2.0 * Gmax) + 16.0 * eps * gmax


@njit(cache=True)
def claim_residuals(q, u, tol):  # pragma: no cover - compiled
    """(equality, bound, stationarity, stationarity tolerance) of ``u``.

    Parameters
    ----------
    q : float64 array
        The problem as ``StepQP.packed`` (G, uhat, lb, ub (n each), b (m), A (m x n)).
    u : float64 array (n,)
        The answer checked (dimensionless).
    tol : float
        The profile's tolerance.

    A bound within ``tol`` of ``u`` counts as active; a zero-width bound accepts a
    multiplier of either sign. The stationarity tolerance is ``tol * max(1, 2 max G)``
    (the gradient an error of ``tol`` in u makes) plus ``16 eps max |2 G (u - uhat)|``,
    the rounding floor of the gradient itself (about 1e-5 when |uhat| ~ 1e10).
    """
    n = u.shape[0]
    m = (q.shape[0] - 4 * n) // (n + 1)
    return claim_residuals_into(q, u, tol, np.empty(claim_work_size(n, m)))


#: a failed solve (``error`` / ``max_iter``) whose solve time reached this share of the
#: solver's time limit stopped at the limit: it is reported as ``time_limit``
TIME_LIMIT_SHARE = 0.95
#: the failures that ``stopped_at_time_limit`` may turn into ``time_limit``
LIMITED_FAILURES = (Status.ERROR, Status.MAX_ITER)


def claim_kept(eq: Any, bound: Any, rows: Any, stat: Any, stat_tol: Any, tol: float) -> Any:
    """Whether an ``optimal`` claim stands: the equality, bound and row residuals within
    ``tol`` and the stationarity residual within ``stat_tol`` (``claim_residuals``' fourth
    result). The one rule of ``Solver._claim_checked`` and of its vectorised form
    (``solvers.batch.decide``): floats give a bool, arrays of shape (K,) a bool array
    (elementwise). A NaN residual is not within any tolerance: the claim falls.

    Parameters
    ----------
    eq, bound, rows : float or float array (K,)
        max |A u - b|, the bound violation, max(C u - d, 0) (units of u and of the rows).
    stat, stat_tol : float or float array (K,)
        The stationarity residual and its tolerance (cost-gradient units).
    tol : float
        The profile's tolerance.
    """
    return (eq <= tol) & (bound <= tol) & (rows <= tol) & (stat <= stat_tol)


def stopped_at_time_limit(solve_time: Any, time_limit: float | None) -> Any:
    """Whether a failed solve of ``solve_time`` seconds (float or array (K,)) used up the
    solver's ``time_limit`` (seconds; None: no limit, always False): the rule that turns
    an ``error`` / ``max_iter`` into ``time_limit``."""
    return time_limit is not None and solve_time >= TIME_LIMIT_SHARE * time_limit


def mark_inaccurate(
    sol: Solution, eq: float, bound: float, rows: float, stat: float, tol: float
) -> None:
    """Turn ``sol``'s fallen ``optimal`` claim (``claim_kept`` False) into ``inaccurate``,
    the claim in ``info["claimed_status"]`` and the residuals in ``info["claim_check"]``."""
    sol.info["claimed_status"] = sol.status.value
    sol.info["claim_check"] = {
        "equality": eq,
        "bound": bound,
        "inequality": rows,
        "stationarity": stat,
        "tolerance": tol,
    }
    sol.status = Status.INACCURATE


def mark_time_limit(sol: Solution, time_limit: float) -> None:
    """Turn ``sol``'s failure (``stopped_at_time_limit`` True) into ``time_limit``, the
    solver's word in ``info["claimed_status"]``."""
    sol.info["claimed_status"] = sol.status.value
    sol.info["reason"] = f"solve stopped at its time limit of {time_limit:g} s"
    sol.status = Status.TIME_LIMIT
