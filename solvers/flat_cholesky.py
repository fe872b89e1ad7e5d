"""Cholesky factor and solve of a small symmetric positive definite matrix held row-major
in a flat float64 array at an offset: the linear algebra of the compiled kernels that
index one scratch array instead of making arrays or views (``solvers.claims``,
``solvers.networks.projection_kernel``; numba reference-counts every view)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def chol_factor(x, oK, m):  # pragma: no cover - compiled
    """Overwrite the lower triangle of the m x m matrix at x[oK] with its Cholesky factor
    L (K = L L^T). Returns False, leaving the factor partial, if K is not numerically
    positive definite (a pivot not > 0)."""
    for j in range(m):
        s = x[oK + j * m + j]
        for k in range(j):
            s -= x[oK + j * m + k] * x[oK + j * m + k]
        if not s > 0.0:
            return False
        dj = np.sqrt(s)
        x[oK + j * m + j] = dj
        for i in range(j + 1, m):
            t = x[oK + i * m + j]
            for k in range(j):
                t -= x[oK + i * m + k] * x[oK + j * m + k]
            x[oK + i * m + j] = t / dj
    return True


@njit(cache=True, inline="always")
def chol_subst(x, oL, orhs, oout, m):  # pragma: no cover - compiled
    """Solve L L^T out = rhs, L the lower Cholesky factor held in the lower triangle of
    the m x m matrix at x[oL]; rhs at x[orhs], out at x[oout] (may be the same place)."""
    for i in range(m):
        t = x[orhs + i]
        for k in range(i):
            t -= x[oL + i * m + k] * x[oout + k]
        x[oout + i] = t / x[oL + i * m + i]
    for i in range(m - 1, -1, -1):
        t = x[oout + i]
        for k in range(i + 1, m):
            t -= x[oL + k * m + i] * x[oout + k]
        x[oout + i] = t / x[oL + i * m + i]
