"""Compiled inner loop of the dual projection network (see ``solvers.networks.projection``).

State: the m multiplier neurons ``lam`` of ``A u = b``. Output layer (instantaneous):

    u(lam) = clip(uhat - W A^T lam, lb, ub),     W = diag(1 / (2G))

the exact minimiser of the Lagrangian ``f + lam.(A u - b)`` over the box (f is separable
with curvature 2G). The network is

    lam' = M^-1 (A u(lam) - b),      M = A W A^T + delta I   (fixed per problem)

i.e. preconditioned ascent on the concave dual function
``d(lam) = f(u(lam)) + lam.(A u(lam) - b)``, whose gradient is ``r = A u(lam) - b``; d is a
Lyapunov function of the network and its equilibria are exactly the KKT points. Inside a
region where the set F of variables strictly inside their bounds stays fixed the field is
affine with Jacobian ``-M^-1 S_F``, ``S_F = A_F W_F A_F^T``; its eigenvalues lie in [-1, 0)
(``S_F <= M``), so time is in units of the network's fastest time constant.

Schemes (``scheme`` codes below):
- EULER: ``lam += dt M^-1 r``; d increases for 0 < dt < 2 (M bounds the dual's curvature).
- LINEAR_IMPLICIT: linearly implicit (Rosenbrock) Euler ``(M + dt S_F) dlam = dt r``,
  fixed dt. A-stable inside a region, but for large dt the step leaves the region whose
  Jacobian it used, and it can cycle between regions.
- ADAPTIVE: the same step with pseudo-transient continuation (growing dt): dt is
  multiplied by ``grow`` after every accepted step, and a step that lowers the Lyapunov
  function d (beyond rounding) is rejected and retried with ``dt * shrink``, never below
  ``dt_min`` (< 2, where the step provably raises d). ``dt_max`` caps dt. As dt grows the
  step tends to the semismooth Newton step on the dual; the Lyapunov check is what keeps
  the large steps from cycling between active sets. With ``line_search`` (the adapter's
  default) a step that lowers d is first cut back to the maximum of d along it
  (``line_search``: exact, d being piecewise quadratic along a line) and taken at the
  same dt; only if that fails is it retried smaller. Without the cut, a warm step that
  resumed at dt ~ 1e9 where the free set changed was retried 9-18 times, down to dt ~ 1.

Warm start (``prime``): ``u`` holds the previous step's output on entry; where the previous
multipliers' output frees other variables than it did, the multipliers are re-fitted so
that the output layer reproduces it on its free variables, because the output is very
sensitive to lam where 1/2G is large, so the previous lam alone can land the output on the
far side of the box after a small change in the data. Where it frees the same ones (most
steps), the previous multipliers are kept as they are: the re-fit would cost an m x m
least-squares system for the same evaluated steps (case_i, case_ii, panda_line,
panda_line_pose, pa10_line: mean steps 1.05 / 1.31 / 1.07 / 1.24 / 1.44 either way).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..flat_cholesky import chol_factor, chol_subst
from .packing import field_index

CONVERGED = 0
MAX_STEPS = 1
DIVERGED = 2
BAD_SHAPE = 3  # ``solve_packed``: the problem's length does not fit the state's n and m
INFEASIBLE = 4  # the multipliers certify that no point of the box meets A u = b (Farkas)

EULER = 0
LINEAR_IMPLICIT = 1
ADAPTIVE = 2
SCHEMES = {"euler": EULER, "linear-implicit": LINEAR_IMPLICIT, "adaptive": ADAPTIVE}

# slots at the start of a problem's state row (``Layout``) written by ``integrate``
R_PRIMAL = 0  # max |A u - b|
R_PREDICTED = 1  # predicted remaining change in u (see ``integrate``)
R_LAM = 2  # max |lam|
R_TIME = 3  # network time elapsed (sum of accepted dt)
R_REJECTED = 4  # rejected adaptive steps
R_LAST_DT = 5  # the step size the adaptive scheme would try next
R_CUTS = 6  # adaptive steps cut back by the line search (``line_search``)
R_CERT = 7  # INFEASIBLE: the certified lower bound on max |A u - b| over the box
N_RES = 8


class Settings(NamedTuple):
    """The scalar settings of one ``integrate`` run (a record numba passes as one tuple).

    Attributes
    ----------
    scheme : int
        ``EULER``, ``LINEAR_IMPLICIT`` or ``ADAPTIVE``.
    dt : float
        Step (ADAPTIVE: the first step), in units of the network's fastest time constant.
    dt_min, dt_max : float
        ADAPTIVE: the smallest and largest step.
    grow, shrink : float
        ADAPTIVE: step multipliers after an accepted / a rejected step.
    max_steps : int
        Cap on evaluated steps (rejected ones included).
    delta_rel : float
        Regularisation of M relative to its mean diagonal.
    tol_primal : float
        Settling tolerance on ``max |A u - b|``.
    tol_u : float
        Settling tolerance on the predicted remaining change in u (units of u).
    blowup : float
        A multiplier magnitude beyond which the run counts as diverged.
    prime : bool
        Warm start: re-fit the multipliers to the previous output held in ``u``.
    line_search : bool
        ADAPTIVE: a step that lowers the Lyapunov function is cut back to the maximum of
        d along it (``_line_search``) instead of being retried with a smaller dt.
    """

    scheme: int
    dt: float
    dt_min: float
    dt_max: float
    grow: float
    shrink: float
    max_steps: int
    delta_rel: float
    tol_primal: float
    tol_u: float
    blowup: float
    prime: bool
    line_search: bool


class Layout(NamedTuple):
    """Where everything of one problem's network sits in its state row ``x`` (float64,
    length ``size``): offsets of the vectors and m x m matrices (row-major) below. Built
    by ``layout``; the same for a single solve and for each problem of a batch.

    Attributes
    ----------
    n, m : int
        Variables and equality rows.
    lam, u : int
        The multipliers (m) and the output (n): the network's state and answer.
    w : int
        The output layer's gains ``1 / 2G`` (n).
    u2, free, free2 : int
        A trial output (n) and the free-variable flags (n each: 1.0 strictly inside the
        bounds, 0.0 on one) of the current and the trial state.
    r, r2, d, rhs, lam2 : int
        Residuals ``A u - b`` of the current and the trial state, a step, a right-hand
        side and a trial state (m each).
    M, Mf, K, SF, Kp : int
        The metric ``M``, its Cholesky factor, a scratch matrix, ``S_F`` and the Cholesky
        factor of ``S_F + delta_rel M`` (m x m each).
    bp, bs : int
        The line search's breakpoints and slope changes (2n each).
    size : int
        The row's length (the ``N_RES`` residual slots ``R_*`` first).
    """

    n: int
    m: int
    lam: int
    u: int
    w: int
    u2: int
    free: int
    free2: int
    r: int
    r2: int
    d: int
    rhs: int
    lam2: int
    M: int
    Mf: int
    K: int
    SF: int
    Kp: int
    bp: int
    bs: int
    size: int


@njit(cache=True)
def layout(n, m):  # pragma: no cover - compiled
    """The ``Layout`` of a problem with n variables and m rows."""
    o_lam = N_RES
    o_u = o_lam + m
    o_w = o_u + n
    o_u2 = o_w + n
    o_free = o_u2 + n
    o_free2 = o_free + n
    o_r = o_free2 + n
    o_M = o_r + 5 * m
    mm = m * m
    return Layout(
        n,
        m,
        o_lam,
        o_u,
        o_w,
        o_u2,
        o_free,
        o_free2,
        o_r,
        o_r + m,
        o_r + 2 * m,
        o_r + 3 * m,
        o_r + 4 * m,
        o_M,
        o_M + mm,
        o_M + 2 * mm,
        o_M + 3 * mm,
        o_M + 4 * mm,
        o_M + 5 * mm,
        o_M + 5 * mm + 2 * n,
        o_M + 5 * mm + 4 * n,
    )


# The problem ``q`` is ``StepQP.packed``: G, uhat, lb, ub (n each), b (m), A (m x n,
# row-major). Its entries are read as q[i] (G), q[n + i] (uhat), q[2n + i] (lb),
# q[3n + i] (ub), q[4n + k] (b) and q[4n + m + k n + i] (A[k, i]).


@njit(cache=True, inline="always")
def _chol_solve(x, oK, orhs, oout, m):
    """Solve K out = rhs for the symmetric positive definite m x m K at x[oK] (overwritten
    by its Cholesky factor). Returns False if K is not numerically positive definite."""
    if not chol_factor(x, oK, m):
        return False
    chol_subst(x, oK, orhs, oout, m)
    return True


@njit(cache=True)
def _output(q, x, L, olam, ou, ofree, o_r):  # pragma: no cover - compiled
    """Output layer at the multipliers x[olam]: writes u (x[ou]), the free flags
    (x[ofree]) and r = A u - b (x[o_r]); returns the dual value d."""
    n, m = L.n, L.m
    oA = 4 * n + m
    for i in range(n):
        v = 0.0
        for k in range(m):
            v += q[oA + k * n + i] * x[olam + k]
        v = q[n + i] - x[L.w + i] * v
        if v <= q[2 * n + i]:
            x[ou + i] = q[2 * n + i]
            x[ofree + i] = 0.0
        elif v >= q[3 * n + i]:
            x[ou + i] = q[3 * n + i]
            x[ofree + i] = 0.0
        else:
            x[ou + i] = v
            x[ofree + i] = 1.0
    dval = 0.0
    for i in range(n):
        e = x[ou + i] - q[n + i]
        dval += q[i] * e * e
    for k in range(m):
        s = -q[4 * n + k]
        for i in range(n):
            s += q[oA + k * n + i] * x[ou + i]
        x[o_r + k] = s
        dval += x[olam + k] * s
    return dval


@njit(cache=True)
def _metrics(q, x, L, delta_rel):  # pragma: no cover - compiled
    """In one pass over the variables: S_F = A_F W_F A_F^T into x[L.SF] (F the variables
    flagged free) and M = A W A^T + delta I into x[L.M] as S_F plus the bound variables'
    part, delta = delta_rel x M's mean diagonal (+ 1e-300)."""
    n, m = L.n, L.m
    oA = 4 * n + m
    for k in range(m):
        for j in range(k + 1):
            sf = 0.0
            sb = 0.0
            for i in range(n):
                t = q[oA + k * n + i] * x[L.w + i] * q[oA + j * n + i]
                if x[L.free + i] != 0.0:
                    sf += t
                else:
                    sb += t
            x[L.SF + k * m + j] = sf
            x[L.SF + j * m + k] = sf
            x[L.M + k * m + j] = sf + sb
            x[L.M + j * m + k] = sf + sb
    tr = 0.0
    for k in range(m):
        tr += x[L.M + k * m + k]
    delta = delta_rel * tr / max(m, 1) + 1e-300
    for k in range(m):
        x[L.M + k * m + k] += delta


@njit(cache=True)
def _prime(q, x, L):  # pragma: no cover - compiled
    """Warm start from the previous output held at x[L.u]. The output layer at the held
    multipliers is computed first; if it frees the same variables as the previous output
    did, they are kept. Otherwise the multipliers are re-fitted so that the output layer
    reproduces the previous output on its free variables (weighted least squares,
    regularised towards the held lam), and taken if the Lyapunov function agrees. Uses
    free, r, K, rhs, lam2, free2, u2 as scratch. Returns (fresh, dval): fresh when u,
    free and r hold the output layer at the final lam, whose dual value is dval."""
    n, m = L.n, L.m
    oA = 4 * n + m
    for i in range(n):
        ui = x[L.u + i]
        x[L.free2 + i] = 1.0 if q[2 * n + i] < ui < q[3 * n + i] else 0.0
        x[L.u2 + i] = ui
    d_old = _output(q, x, L, L.lam, L.u, L.free, L.r)
    same = True
    for i in range(n):
        if x[L.free + i] != x[L.free2 + i]:
            same = False
            break
    if same:  # the held multipliers free what the previous answer freed: no re-fit
        return True, d_old
    for k in range(m):
        s = 0.0
        for i in range(n):
            if x[L.free2 + i] != 0.0:
                s += x[L.w + i] * q[oA + k * n + i] * (q[n + i] - x[L.u2 + i])
        x[L.rhs + k] = s
        for j in range(k + 1):
            t = 0.0
            for i in range(n):
                if x[L.free2 + i] != 0.0:
                    wi = x[L.w + i]
                    t += wi * wi * q[oA + k * n + i] * q[oA + j * n + i]
            x[L.K + k * m + j] = t
            x[L.K + j * m + k] = t
    reg = 0.0
    for k in range(m):
        reg += x[L.K + k * m + k]
    reg = 1e-8 * reg / m + 1e-300
    for k in range(m):
        x[L.K + k * m + k] += reg
        x[L.rhs + k] += reg * x[L.lam + k]
    if not _chol_solve(x, L.K, L.rhs, L.lam2, m):
        return True, d_old  # u, free, r still hold the output at the held lam
    d_new = _output(q, x, L, L.lam2, L.u, L.free, L.r)
    if d_new > d_old:
        for k in range(m):
            x[L.lam + k] = x[L.lam2 + k]
        return True, d_new  # the last output computed is the one at the new lam
    return False, 0.0


@njit(cache=True)
def _free_metric(q, x, L):  # pragma: no cover - compiled
    """S_F = A_F W_F A_F^T (m x m) into x[L.SF], F the variables flagged free."""
    n, m = L.n, L.m
    oA = 4 * n + m
    for k in range(m):
        for j in range(k + 1):
            s = 0.0
            for i in range(n):
                if x[L.free + i] != 0.0:
                    s += q[oA + k * n + i] * x[L.w + i] * q[oA + j * n + i]
            x[L.SF + k * m + j] = s
            x[L.SF + j * m + k] = s


@njit(cache=True)
def _factor_pdu(x, L, delta_rel):  # pragma: no cover - compiled
    """The Cholesky factor of ``S_F + delta_rel M`` into x[L.Kp]; False if that matrix is
    not numerically positive definite."""
    m = L.m
    for k in range(m * m):
        x[L.Kp + k] = x[L.SF + k] + delta_rel * x[L.M + k]
    return chol_factor(x, L.Kp, m)


@njit(cache=True)
def _predicted_du(q, x, L):  # pragma: no cover - compiled
    """The network's predicted distance to equilibrium in u:
    ``max |W_F A_F^T (S_F + delta_rel M)^-1 r|``, with that matrix's factor at x[L.Kp]
    (``_factor_pdu``; d scratch; NaN-propagating)."""
    n, m = L.n, L.m
    oA = 4 * n + m
    chol_subst(x, L.Kp, L.r, L.d, m)
    du = 0.0
    for i in range(n):
        if x[L.free + i] != 0.0:
            s = 0.0
            for k in range(m):
                s += q[oA + k * n + i] * x[L.d + k]
            if not abs(x[L.w + i] * s) <= du:
                du = abs(x[L.w + i] * s)
    return du


@njit(cache=True)
def line_search(q, x, L):  # pragma: no cover - compiled
    """The step length a in (0, 1] that maximises the dual d(lam + a p) along the step
    p = x[L.d] from the current state (u, r its output and residual).

    Along the line the output is piecewise linear in a, so phi(a) = d(lam + a p) is
    concave piecewise quadratic and phi'(a) = p.(A u(a) - b) is piecewise linear and
    non-increasing: it falls with slope -w_i c_i^2 (c = A^T p) for every variable inside
    its bounds, and each variable enters or leaves them at one breakpoint. The root of
    phi' is found exactly by walking the sorted breakpoints (2n at most)."""
    n, m = L.n, L.m
    oA = 4 * n + m
    g = 0.0  # phi'(0) = p . r
    for k in range(m):
        g += x[L.d + k] * x[L.r + k]
    slope = 0.0
    nb = 0
    for i in range(n):
        c = 0.0
        v = 0.0
        for k in range(m):
            c += q[oA + k * n + i] * x[L.d + k]
            v += q[oA + k * n + i] * x[L.lam + k]
        wc = x[L.w + i] * c
        if wc == 0.0:
            continue
        v = q[n + i] - x[L.w + i] * v  # the output before the clip, at a = 0
        t1 = (q[2 * n + i] - v) / -wc  # where it reaches lb ...
        t2 = (q[3 * n + i] - v) / -wc  # ... and ub (either may be infinite)
        enter, leave = min(t1, t2), max(t1, t2)
        ds = wc * c  # w_i c_i^2: the slope phi' loses while variable i is free
        if enter <= 0.0 < leave:
            slope -= ds
        elif 0.0 < enter < 1.0:
            x[L.bp + nb] = enter
            x[L.bs + nb] = -ds
            nb += 1
        if max(enter, 0.0) < leave < 1.0:
            x[L.bp + nb] = leave
            x[L.bs + nb] = ds
            nb += 1
    for j in range(1, nb):  # insertion sort of the breakpoints (nb <= 2n, rare calls)
        t, dsj = x[L.bp + j], x[L.bs + j]
        i = j - 1
        while i >= 0 and x[L.bp + i] > t:
            x[L.bp + i + 1] = x[L.bp + i]
            x[L.bs + i + 1] = x[L.bs + i]
            i -= 1
        x[L.bp + i + 1] = t
        x[L.bs + i + 1] = dsj
    a = 0.0
    for j in range(nb):
        t = x[L.bp + j]
        g_t = g + slope * (t - a)
        if g_t <= 0.0:
            return a - g / slope if slope < 0.0 else a
        a, g = t, g_t
        slope += x[L.bs + j]
    if slope < 0.0 and g + slope * (1.0 - a) <= 0.0:
        return a - g / slope
    return 1.0


@njit(cache=True)
def _infeasibility(q, x, L):  # pragma: no cover - compiled
    """A lower bound on max |A u - b| over every u in the box, from the multipliers y =
    lam (Farkas): ``min_box y.(A u - b) / |y|_1``, the minimum taken per variable at
    the bound its coefficient c = A^T y points away from. Positive: no point of the box
    meets the equalities to within it (a proof, whatever lam is); -inf where a needed
    bound is infinite or lam is zero. On an infeasible problem the dual is unbounded and
    lam runs off along such a y, so this turns positive after a few steps."""
    n, m = L.n, L.m
    oA = 4 * n + m
    val = 0.0
    ynorm = 0.0
    for k in range(m):
        val -= x[L.lam + k] * q[4 * n + k]
        ynorm += abs(x[L.lam + k])
    for i in range(n):
        c = 0.0
        for k in range(m):
            c += q[oA + k * n + i] * x[L.lam + k]
        if c > 0.0:
            val += c * q[2 * n + i]
        elif c < 0.0:
            val += c * q[3 * n + i]
    if not (ynorm > 0.0 and val == val) or val == -np.inf:
        return -np.inf
    return val / ynorm


@njit(cache=True)
def _implicit_step(q, x, L, h, steps, dval, settings):  # pragma: no cover - compiled
    """Linearly implicit Euler trial steps from lam (not changed) into lam2 / u2 / free2
    / r2, of size ``h``; under ADAPTIVE a step that lowers the Lyapunov function beyond
    rounding is cut back to the maximum along it (``line_search``; counted in R_CUTS)
    or, failing that or without it, rejected (counted in R_REJECTED) and retried with
    ``h * shrink`` (never below ``dt_min``). Returns (h, steps, dual value) of the step
    taken."""
    m = L.m
    while True:
        for k in range(m):
            for j in range(m):
                x[L.K + k * m + j] = x[L.M + k * m + j] + h * x[L.SF + k * m + j]
            x[L.rhs + k] = h * x[L.r + k]
        _chol_solve(x, L.K, L.rhs, L.d, m)
        for k in range(m):
            x[L.lam2 + k] = x[L.lam + k] + x[L.d + k]
        dval2 = _output(q, x, L, L.lam2, L.u2, L.free2, L.r2)
        steps += 1
        if settings.scheme == LINEAR_IMPLICIT or h <= settings.dt_min:
            break
        # Accept unless the Lyapunov function fell by more than rounding.
        if dval2 >= dval - 1e-13 * (1.0 + abs(dval)):
            break
        if settings.line_search:
            a = line_search(q, x, L)
            for k in range(m):
                x[L.lam2 + k] = x[L.lam + k] + a * x[L.d + k]
            dval3 = _output(q, x, L, L.lam2, L.u2, L.free2, L.r2)
            if a > 0.0 and dval3 >= dval - 1e-13 * (1.0 + abs(dval)):
                x[R_CUTS] += 1.0
                return h, steps, dval3  # the cut step, at the same h
        x[R_REJECTED] += 1.0
        h = max(h * settings.shrink, settings.dt_min)
        if steps >= settings.max_steps:
            break
    return h, steps, dval2


@njit(cache=True)
def integrate(q, x, L, settings):  # pragma: no cover - compiled
    """Integrate the network of problem ``q`` from the multipliers held in ``x`` until it
    settles.

    Parameters
    ----------
    q : float64 array (``StepQP.packed``)
        The problem: G, uhat, lb, ub (n each), b (m), A (m x n, row-major).
    x : float64 array (``L.size``,)
        The network's state row (``Layout``): lam on entry (updated in place), the output
        u on return (holding the previous output on entry when ``settings.prime``, see
        the module docstring), the residual slots ``R_*`` at its start, the rest scratch.
    L : Layout
        Offsets in ``x`` (``layout(n, m)``).
    settings : Settings
        The scalar settings (scheme, steps, tolerances, caps, prime).

    Returns
    -------
    outcome : int
        ``CONVERGED``, ``MAX_STEPS``, ``DIVERGED`` or ``INFEASIBLE`` (from the second
        step on, when the multipliers certify that no point of the box meets the
        equalities within ``tol_primal``: ``_infeasibility``, its bound in R_CERT).
    steps : int
        Evaluated steps, rejected ones included.

    Settled, checked at every accepted state: ``max |A u - b| <= tol_primal`` and the
    network's own predicted distance to equilibrium
    ``max |W_F A_F^T (S_F + delta_rel M)^-1 r| <= tol_u`` (the change in u that removes r
    if the active set stays). No array is made or sliced here: every vector is an offset
    into ``x`` (numba's reference counting of array views cost four fifths of a
    warm-started solve).
    """
    n, m = L.n, L.m
    scheme = settings.scheme
    dt = settings.dt
    for i in range(n):
        x[L.w + i] = 0.5 / q[i]
    fresh, dval = False, 0.0
    if settings.prime and m > 0:
        fresh, dval = _prime(q, x, L)
    if not fresh:
        dval = _output(q, x, L, L.lam, L.u, L.free, L.r)
    _metrics(q, x, L, settings.delta_rel)  # M, and S_F of the free set just made
    for k in range(m * m):
        x[L.Mf + k] = x[L.M + k]
    for k in range(m):
        x[L.rhs + k] = 0.0
    x[R_TIME] = 0.0
    x[R_REJECTED] = 0.0
    x[R_CUTS] = 0.0
    x[R_CERT] = 0.0
    if not _chol_solve(x, L.Mf, L.rhs, L.d, m):  # factor M once, for the explicit scheme
        return DIVERGED, 0
    h = dt
    steps = 0
    # S_F and the factor of S_F + delta_rel M depend on the free set alone (M is fixed):
    # made again only after a step that changed it
    sf_ok = _factor_pdu(x, L, settings.delta_rel)
    while True:
        big = 0.0
        for k in range(m):
            if not abs(x[L.lam + k]) <= big:  # written so that a NaN propagates into big
                big = abs(x[L.lam + k])
        r_max = 0.0
        for k in range(m):
            if not abs(x[L.r + k]) <= r_max:  # NaN-propagating max
                r_max = abs(x[L.r + k])
        if not sf_ok:
            _free_metric(q, x, L)
            sf_ok = _factor_pdu(x, L, settings.delta_rel)
        # no factor (S_F + delta_rel M not positive definite): no prediction, diverged
        du = _predicted_du(q, x, L) if sf_ok else np.nan
        x[R_PRIMAL] = r_max
        x[R_PREDICTED] = du
        x[R_LAM] = big
        x[R_LAST_DT] = h
        # Divergence first: max() drops NaNs, so residuals of a NaN state read small.
        if not (big <= settings.blowup and r_max == r_max and du == du):
            return DIVERGED, steps
        if r_max <= settings.tol_primal and du <= settings.tol_u:
            return CONVERGED, steps
        if steps >= 2 and r_max > settings.tol_primal:
            cert = _infeasibility(q, x, L)
            if cert > settings.tol_primal:
                x[R_CERT] = cert
                return INFEASIBLE, steps
        if steps >= settings.max_steps:
            return MAX_STEPS, steps
        if scheme == EULER:
            # lam += dt M^-1 r, with M's Cholesky factor at Mf.
            chol_subst(x, L.Mf, L.r, L.d, m)
            for k in range(m):
                x[L.lam + k] += dt * x[L.d + k]
            dval = _output(q, x, L, L.lam, L.u, L.free, L.r)
            steps += 1
            x[R_TIME] += dt
            sf_ok = False
            continue
        h, steps, dval2 = _implicit_step(q, x, L, h, steps, dval, settings)
        for k in range(m):
            x[L.lam + k] = x[L.lam2 + k]
            x[L.r + k] = x[L.r2 + k]
        for i in range(n):
            x[L.u + i] = x[L.u2 + i]
            if x[L.free + i] != x[L.free2 + i]:
                x[L.free + i] = x[L.free2 + i]
                sf_ok = False
        dval = dval2
        x[R_TIME] += h
        if scheme == ADAPTIVE:
            h = min(h * settings.grow, settings.dt_max)


#: where each ``Settings`` field sits in a packed settings array (``pack``)
FIELD = field_index(Settings)


@njit(cache=True)
def settings_of(packed, dt, prime):  # pragma: no cover - compiled
    """The ``Settings`` record packed by ``pack`` (``solvers/networks/packing.py``), with its
    per-step fields ``dt`` and ``prime`` given apart (a batch gives each problem its own)."""
    return Settings(
        int(packed[0]),
        dt,
        packed[2],
        packed[3],
        packed[4],
        packed[5],
        int(packed[6]),
        packed[7],
        packed[8],
        packed[9],
        packed[10],
        prime,
        packed[12] != 0.0,
    )


#: the single-solve state array ``solve_packed`` works in: the packed settings (``pack``,
#: positions ``FIELD``), then the slots below, then the problem's state row (``Layout``)
S_N = len(FIELD)  # n, written when the state is made for a shape
S_M = S_N + 1  # m
S_COLD = S_M + 1  # 1.0: start from lam = 0 (the kernel zeroes lam), 0.0: from lam as held
S_X = S_COLD + 1  # the state row x: residual slots R_*, lam, u, scratch (``layout``)


def state_size(n: int, m: int) -> int:
    """Length of ``solve_packed``'s state array for n variables and m rows."""
    return S_X + int(layout(n, m).size)


@njit(cache=True)
def solve_packed(q, state):  # pragma: no cover - compiled
    """``integrate`` on one problem given as ``StepQP.packed`` with everything the network
    keeps in one array ``state`` (layout above, length ``state_size(n, m)``, n and m in
    its slots S_N, S_M): one Python-to-numba call unboxes two arrays, where separate
    fields would be eleven and a settings record (each read-only array handed to numba
    costs ~0.2 us of dispatch, the record ~2 us). The caller writes the per-step fields
    (dt, prime, S_COLD) in place and reads lam, u and the residual slots from views of
    ``state``. Returns ``integrate``'s (outcome, steps), or (BAD_SHAPE, 0) if ``q`` does
    not have the length of a problem of the state's shape."""
    n = int(state[S_N])
    m = int(state[S_M])
    L = layout(n, m)
    if q.shape[0] != 4 * n + m + m * n or state.shape[0] < S_X + L.size:
        return BAD_SHAPE, 0
    x = state[S_X:]
    if state[S_COLD] != 0.0:
        for k in range(m):
            x[L.lam + k] = 0.0
    return integrate(q, x, L, settings_of(state, state[1], state[11] != 0.0))
