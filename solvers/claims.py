"""The claim check's residuals, compiled: what ``Solver.solve`` holds a library's
``optimal`` against.

The same quantities as ``solvers.kkt.residuals`` (max |A u - b|, the bound violation, and
the stationarity residual in units of u, ``scaled_stationarity``: each variable's
residual divided by its 2 G_j, with multipliers of the right signs fitted to ``u``, see
``_fit_multipliers``), computed by one numba kernel: the check runs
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

from .solution import Solution, Status


@njit(cache=True)
def claim_work_size(n: int, m: int) -> int:
    """Length of the scratch array ``claim_residuals_into`` needs (n variables, m rows)."""
    return 6 * n + n * m + 6 * m


#: the fit's offsets in the scratch, per variable (n each) then per row (m each): the
#: gradient, the bound state (0 free, 1 at lb, 2 at ub, 3 both), the residual
#: r = grad + A^T lam, the set S of stationarity rows in the fit (1.0 / 0.0), the
#: weights 1 / (2 G), the fit's right-hand side (the line search's trial residual after
#: it); then the weighted matrix (n m) and lam, the step, the trial lam, the column
#: norms, the column order, the step in pivot order
_GRAD, _STATE, _R, _INS, _W, _C = range(6)
#: iterations of the fit beyond its first step (each a least squares over S); a fit cut
#: short leaves a residual above its least, so the check errs towards refusing
_FIT_ITERATIONS = 40
#: a column of the weighted fit whose part left after the earlier pivots is below this
#: share of its own norm depends on them (duplicated rows): its step is 0
_RANK_TOL = 1e-13


@njit(cache=True, inline="always")
def _residual_at(q, n, m, w, o_lam, o_out):  # pragma: no cover - compiled
    """w[o_out + j] = grad_j + (A^T lam)_j, lam at w[o_lam]."""
    oA = 4 * n + m
    for j in range(n):
        t = w[_GRAD * n + j]
        for i in range(m):
            t += q[oA + i * n + j] * w[o_lam + i]
        w[o_out + j] = t


@njit(cache=True, inline="always")
def _violation(state, r):  # pragma: no cover - compiled
    """How far the stationarity residual r of a variable in bound state ``state`` is from
    what some multiplier of the right sign absorbs (gradient units)."""
    if state == 0.0:
        return abs(r)
    if state == 1.0:
        return max(-r, 0.0)  # r = mu >= 0 at a lower bound
    if state == 2.0:
        return max(r, 0.0)  # r = -mu <= 0 at an upper bound
    return 0.0  # pinned: either sign


@njit(cache=True, inline="always")
def _misfit(n, w, o_r):  # pragma: no cover - compiled
    """sum_j (violation_j / (2 G_j))^2 of the residual at w[o_r]: what the fit minimises."""
    f = 0.0
    for j in range(n):
        v = _violation(w[_STATE * n + j], w[o_r + j]) * w[_W * n + j]
        f += v * v
    return f


@njit(cache=True, inline="always")
def _pattern(n, w):  # pragma: no cover - compiled
    """Set S from the residual at w[_R]: the free variables and the bounds whose residual
    has the wrong sign. Returns (whether S changed, its size)."""
    changed = False
    size = 0
    for j in range(n):
        s = w[_STATE * n + j]
        r = w[_R * n + j]
        inside = s == 0.0 or (s == 1.0 and r < 0.0) or (s == 2.0 and r > 0.0)
        flag = 1.0 if inside else 0.0
        if flag != w[_INS * n + j]:
            changed = True
        w[_INS * n + j] = flag
        if inside:
            size += 1
    return changed, size


@njit(cache=True)
def _fit_step(q, n, m, w, o_M, o_d, o_cn, o_perm, o_z):  # pragma: no cover - compiled
    """The step d (into w[o_d:o_d + m]) minimising sum over S of ((r_j + (A^T d)_j) / (2 G_j))^2
    from the residual r at w[_R]: Householder QR with column pivoting of the weighted rows
    (backward stable whatever the spread of G, unlike the normal equations); a column
    that depends on the earlier ones (``_RANK_TOL``) gets 0."""
    oA = 4 * n + m
    ns = 0
    for j in range(n):
        if w[_INS * n + j] == 1.0:
            wj = w[_W * n + j]
            for i in range(m):
                w[o_M + ns * m + i] = wj * q[oA + i * n + j]
            w[_C * n + ns] = -wj * w[_R * n + j]
            ns += 1
    for i in range(m):
        t = 0.0
        for k in range(ns):
            t += w[o_M + k * m + i] ** 2
        w[o_cn + i] = np.sqrt(t)
        w[o_perm + i] = i
    rank = 0
    for k in range(min(ns, m)):
        p, best = -1, 0.0
        for i in range(k, m):
            t = 0.0
            for row in range(k, ns):
                t += w[o_M + row * m + i] ** 2
            t = np.sqrt(t)
            if t > _RANK_TOL * w[o_cn + i] and t > best:
                p, best = i, t
        if p < 0:
            break
        if p != k:
            for row in range(ns):
                a = w[o_M + row * m + k]
                w[o_M + row * m + k] = w[o_M + row * m + p]
                w[o_M + row * m + p] = a
            w[o_cn + k], w[o_cn + p] = w[o_cn + p], w[o_cn + k]
            w[o_perm + k], w[o_perm + p] = w[o_perm + p], w[o_perm + k]
        top = w[o_M + k * m + k]
        alpha = -best if top >= 0.0 else best
        v0 = top - alpha  # the reflector v = x - alpha e_1, its first entry apart
        vtv = v0 * v0 + best * best - top * top
        for i in range(k + 1, m + 1):  # the columns right of k, then the rhs (i == m)
            s = v0 * (w[o_M + k * m + i] if i < m else w[_C * n + k])
            for row in range(k + 1, ns):
                s += w[o_M + row * m + k] * (w[o_M + row * m + i] if i < m else w[_C * n + row])
            s = 2.0 * s / vtv
            if i < m:
                w[o_M + k * m + i] -= s * v0
                for row in range(k + 1, ns):
                    w[o_M + row * m + i] -= s * w[o_M + row * m + k]
            else:
                w[_C * n + k] -= s * v0
                for row in range(k + 1, ns):
                    w[_C * n + row] -= s * w[o_M + row * m + k]
        w[o_M + k * m + k] = alpha
        rank += 1
    for k in range(rank - 1, -1, -1):
        t = w[_C * n + k]
        for i in range(k + 1, rank):
            t -= w[o_M + k * m + i] * w[o_z + i]
        w[o_z + k] = t / w[o_M + k * m + k]
    for k in range(m):
        w[o_d + int(w[o_perm + k])] = w[o_z + k] if k < rank else 0.0


@njit(cache=True)
def _fit_multipliers(
    q, n, m, nfree, w, o_lam, o_d, o_lt, o_M, o_cn, o_perm, o_z
):  # pragma: no cover
    """lam (into w[o_lam:o_lam + m]) minimising ``_misfit``: the equality multipliers free,
    each active bound's multiplier of its sign (the rest of its row when that has the
    right sign), measured per variable in units of u. The residual at lam is left in w[_R].

    A semismooth Newton method on that convex, piecewise quadratic misfit: the set S of
    rows fitted exactly (the free variables and the wrongly signed bounds) is fixed for
    a least-squares step, then re-read at the new lam; it stops when a full step leaves
    S as it was (lam then minimises the misfit) or S is empty (every sign right). The
    first step fits the free variables alone (every variable's S at lam = 0 when none is
    free): on the usual path (the bounds' signs right there) it is the only one."""
    for i in range(m):
        w[o_lam + i] = 0.0
    for j in range(n):
        w[_R * n + j] = w[_GRAD * n + j]
        w[_INS * n + j] = 1.0 if w[_STATE * n + j] == 0.0 else 0.0
    if nfree == 0:
        _, size = _pattern(n, w)
        if size == 0:
            return
    _fit_step(q, n, m, w, o_M, o_d, o_cn, o_perm, o_z)
    for i in range(m):
        w[o_lam + i] += w[o_d + i]
    _residual_at(q, n, m, w, o_lam, _R * n)
    exact = True  # lam minimises the least squares over S
    for _ in range(_FIT_ITERATIONS):
        changed, size = _pattern(n, w)
        if size == 0 or (exact and not changed):
            return
        f0 = _misfit(n, w, _R * n)
        _fit_step(q, n, m, w, o_M, o_d, o_cn, o_perm, o_z)
        # the misfit's slope along d: 2 sum over S of w_j^2 r_j (A^T d)_j
        oA = 4 * n + m
        slope = 0.0
        for j in range(n):
            if w[_INS * n + j] == 1.0:
                ad = 0.0
                for i in range(m):
                    ad += q[oA + i * n + j] * w[o_d + i]
                slope += 2.0 * w[_W * n + j] ** 2 * w[_R * n + j] * ad
        if not slope < 0.0:
            return  # no descent left: lam minimises the misfit up to rounding
        t = 1.0
        accepted = False
        for _ in range(40):  # backtracking (Armijo) where a full step crosses a kink
            for i in range(m):
                w[o_lt + i] = w[o_lam + i] + t * w[o_d + i]
            _residual_at(q, n, m, w, o_lt, _C * n)
            if _misfit(n, w, _C * n) <= f0 + 1e-4 * t * slope:
                accepted = True
                break
            t *= 0.5
        if not accepted:
            return
        for i in range(m):
            w[o_lam + i] = w[o_lt + i]
        for j in range(n):
            w[_R * n + j] = w[_C * n + j]
        exact = t == 1.0


@njit(cache=True)
def claim_residuals_into(q, u, tol, w):  # pragma: no cover - compiled
    """``claim_residuals`` with its scratch ``w`` given (length at least
    ``claim_work_size(n, m)``; a batch gives each problem a row of one array)."""
    n = u.shape[0]
    m = (q.shape[0] - 4 * n) // (n + 1)
    oA = 4 * n + m
    o_M = 6 * n
    o_lam = o_M + n * m
    o_d, o_lt, o_cn, o_perm, o_z = (
        o_lam + m,
        o_lam + 2 * m,
        o_lam + 3 * m,
        o_lam + 4 * m,
        o_lam + 5 * m,
    )
    eq = 0.0
    for i in range(m):
        r = -q[4 * n + i]
        for j in range(n):
            r += q[oA + i * n + j] * u[j]
        eq = max(eq, abs(r))
    bound = 0.0
    nfree = 0
    for j in range(n):
        lbj, ubj = q[2 * n + j], q[3 * n + j]
        bound = max(bound, lbj - u[j], u[j] - ubj)
        w[_GRAD * n + j] = 2.0 * q[j] * (u[j] - q[n + j])
        w[_W * n + j] = 0.5 / q[j]
        lo = u[j] <= lbj + tol
        hi = u[j] >= ubj - tol
        w[_STATE * n + j] = (1.0 if lo else 0.0) + (2.0 if hi else 0.0)
        if w[_STATE * n + j] == 0.0:
            nfree += 1
    if m > 0:
        _fit_multipliers(q, n, m, nfree, w, o_lam, o_d, o_lt, o_M, o_cn, o_perm, o_z)
    else:
        for j in range(n):
            w[_R * n + j] = w[_GRAD * n + j]
    stat = 0.0
    floor = 0.0
    for j in range(n):
        v = _violation(w[_STATE * n + j], w[_R * n + j]) * w[_W * n + j]
        stat = max(stat, v)
        if w[_STATE * n + j] == 0.0 or v > 0.0:
            # the rounding of r_j: of the gradient and of A^T lam, in units of u
            size = abs(w[_GRAD * n + j])
            for i in range(m):
                size += abs(q[oA + i * n + j] * w[o_lam + i])
            floor = max(floor, size * w[_W * n + j])
    eps = 2.220446049250313e-16
    return eq, bound, stat, tol + 16.0 * eps * floor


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
    multiplier of either sign. The stationarity residual is max_j v_j / (2 G_j) (units of
    u), v_j what of r_j = 2 G_j (u_j - uhat_j) + (A^T lam)_j no multiplier of the right
    sign absorbs (all of it for a free variable, the wrong-signed part at a bound), lam
    the fit that minimises sum_j (v_j / (2 G_j))^2. Its tolerance is ``tol`` plus
    ``16 eps max_j (|grad_j| + |A^T|_j |lam|) / (2 G_j)`` over the variables that count
    (free, or wrongly signed): the rounding floor of r_j itself (about 1e-5 when
    |uhat| ~ 1e10).
    """
    n = u.shape[0]
    m = (q.shape[0] - 4 * n) // (n + 1)
    return claim_residuals_into(q, u, tol, np.empty(claim_work_size(n, m)))


_compiled_here = False  # compile_ahead ran in this process


def compile_ahead() -> None:
    """Compile ``claim_residuals`` (or load it from numba's cache) on a tiny problem, once
    per process, with ``kernel_cache.compile_notice``'s lines when it compiles: a solver
    calls this when it is made, so its first solve in a fresh environment does not stand
    silent for the compilation (tens of seconds) inside a timed call."""
    global _compiled_here
    if _compiled_here:
        return
    from .kernel_cache import compile_notice
    from .problem import StepQP

    qp = StepQP(  # read-only arrays, as every StepQP: the signature real calls use
        G=np.array([1.0, 2.0]),
        uhat=np.array([0.5, -0.5]),
        A=np.array([[1.0, 1.0]]),
        b=np.array([0.2]),
        lb=np.array([-1.0, -1.0]),
        ub=np.array([1.0, 1.0]),
    )
    with compile_notice("the claim check's kernels"):
        claim_residuals(qp.packed, np.array([0.3, -0.1]), 1e-6)
    _compiled_here = True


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
