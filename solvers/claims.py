"""The claim check's residuals, compiled: what ``Solver.solve`` holds a library's
``optimal`` against (issue 10, class 2).

The same quantities as ``solvers.kkt.residuals`` (max |A u - b|, the bound violation, and
the stationarity residual with the multipliers estimated from ``u`` by least squares on
the rows of the variables off their bounds), computed by one numba kernel: the check runs
after every solve, and numpy's per-call costs (about 80 us for the paper's n = 3) would
have dwarfed the fastest solvers' 2-40 us.

The decision on those residuals is one rule, ``claim_kept`` (and ``stopped_at_time_limit``
for failures), written with operators only, so that ``Solver._claim_checked`` applies it
to one answer's floats and ``solvers.batch.decide`` to a batch's arrays; ``mark_inaccurate``
/ ``mark_time_limit`` record a changed status in a ``Solution``'s info, for both.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from .solution import Solution, Status


@njit(cache=True)
def _least_squares(M: np.ndarray, rhs: np.ndarray) -> np.ndarray:  # pragma: no cover
    """argmin |M x - rhs| for M of shape (k, m): Cholesky of the normal equations when
    they are well conditioned (the usual case, m = 2: no LAPACK call), else LAPACK's
    SVD-based lstsq (rank-deficient rows, e.g. a duplicated equality)."""
    m = M.shape[1]
    N = M.T @ M
    y = M.T @ rhs
    L = np.zeros((m, m))
    scale = 0.0
    for i in range(m):
        scale = max(scale, N[i, i])
    ok = scale > 0.0
    for i in range(m):
        if not ok:
            break
        for j in range(i + 1):
            acc = N[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                if acc <= 1e-10 * scale:  # near-singular: leave it to the SVD
                    ok = False
                    break
                L[i, i] = np.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    if not ok:
        return np.linalg.lstsq(M, rhs)[0]
    z = np.empty(m)
    for i in range(m):
        acc = y[i]
        for k in range(i):
            acc -= L[i, k] * z[k]
        z[i] = acc / L[i, i]
    x = np.empty(m)
    for i in range(m - 1, -1, -1):
        acc = z[i]
        for k in range(i + 1, m):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    return x


@njit(cache=True)
def claim_residuals(
    G: np.ndarray,
    uhat: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    u: np.ndarray,
    tol: float,
) -> tuple[float, float, float, float]:  # pragma: no cover - compiled
    """(equality, bound, stationarity, stationarity tolerance) of ``u``.

    Shapes: G, uhat, lb, ub, u (n,); A (m, n); b (m,). A bound within ``tol`` of ``u``
    counts as active; a zero-width bound accepts a multiplier of either sign. The
    stationarity tolerance is ``tol * max(1, 2 max G)`` (the gradient an error of ``tol``
    in u makes) plus ``16 eps max |2 G (u - uhat)|``, the rounding floor of the gradient
    itself (about 1e-5 when |uhat| ~ 1e10).
    """
    n = u.shape[0]
    m = b.shape[0]
    eq = 0.0
    for i in range(m):
        r = -b[i]
        for j in range(n):
            r += A[i, j] * u[j]
        eq = max(eq, abs(r))
    bound = 0.0
    grad = np.empty(n)
    gmax = 0.0
    Gmax = 0.0
    nfree = 0
    state = np.zeros(n, dtype=np.int8)  # 0 free, 1 at lb, 2 at ub, 3 both
    for j in range(n):
        bound = max(bound, lb[j] - u[j], u[j] - ub[j])
        grad[j] = 2.0 * G[j] * (u[j] - uhat[j])
        gmax = max(gmax, abs(grad[j]))
        Gmax = max(Gmax, G[j])
        lo = u[j] <= lb[j] + tol
        hi = u[j] >= ub[j] - tol
        state[j] = (1 if lo else 0) + (2 if hi else 0)
        if state[j] == 0:
            nfree += 1
    r = grad.copy()
    if m > 0:
        rows = nfree if nfree > 0 else n
        M = np.empty((rows, m))
        rhs = np.empty(rows)
        k = 0
        for j in range(n):
            if nfree == 0 or state[j] == 0:
                for i in range(m):
                    M[k, i] = A[i, j]
                rhs[k] = -grad[j]
                k += 1
        lam = _least_squares(M, rhs)
        for j in range(n):
            for i in range(m):
                r[j] += A[i, j] * lam[i]
    stat = 0.0
    for j in range(n):
        s = state[j]
        if s == 0:
            v = abs(r[j])
        elif s == 1:
            v = max(-r[j], 0.0)  # r >= 0 needed at a lower bound
        elif s == 2:
            v = max(r[j], 0.0)  # r <= 0 needed at an upper bound
        else:
            v = 0.0
        stat = max(stat, v)
    eps = 2.220446049250313e-16
    return eq, bound, stat, tol * max(1.0, 2.0 * Gmax) + 16.0 * eps * gmax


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
