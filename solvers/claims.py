"""The claim check's residuals, compiled: what ``Solver.solve`` holds a library's
``optimal`` against (issue 10, class 2).

The same quantities as ``solvers.kkt.residuals`` (max |A u - b|, the bound violation, and
the stationarity residual with the multipliers estimated from ``u`` by least squares on
the rows of the variables off their bounds), computed by one numba kernel: the check runs
after every solve, and numpy's per-call costs (about 80 us for the paper's n = 3) would
have dwarfed the fastest solvers' 2-40 us.
"""

from __future__ import annotations

import numpy as np
from numba import njit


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
