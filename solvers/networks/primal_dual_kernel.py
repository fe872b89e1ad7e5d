"""Compiled inner loop of the projection network on problems with rows ``C u <= d``.

The projection network (``solvers.networks.projection``) extended to inequality duals, in
the line of the LVI-based primal-dual networks (Xia & Wang; Zhang & Wang 2004 for
obstacle avoidance): the multiplier neurons are ``y = (lam, nu)``, ``lam`` (m) for
``A u = b`` and ``nu`` (p) for ``C u <= d``, and the output layer is instantaneous,

    u(y) = clip(uhat - W (A^T lam + C^T nu), lb, ub),      W = diag(1 / (2G)),

the exact minimiser of the Lagrangian over the box (the bound multipliers are implicit in
the clip). With ``r(y) = (A u(y) - b, C u(y) - d)`` the gradient of the concave dual
function, the network is

    y' = P_Y(y + s D^-1 r(y)) - y,     Y = R^m x R^p_+ (P_Y clips nu at 0)

with ``D`` the diagonal of ``M = [A; C] W [A; C]^T`` (Jacobi scaling, regularised by
``delta_rel``) and ``s = 1 / lambda_max(D^-1/2 M D^-1/2)``, so that the dual's gradient is
1-Lipschitz in the scaled metric. Its equilibria are exactly the points where
``y = P_Y(y + s D^-1 r)``: A u = b, C u <= d, nu >= 0 and nu_j (C_j u - d_j) = 0, i.e. the
KKT points. Integrated by explicit Euler with unit step (``EULER``: projected dual
gradient ascent, monotone) or with Nesterov's momentum and gradient restart
(``ACCELERATED``, the default: the same equilibria, far fewer steps on ill-conditioned
duals).

Stopping: the primal residual ``max(|A u - b|, max(C u - d, 0))`` (row units) and the
predicted remaining change of u, ``max_i W_i |(A^T dlam + C^T dnu)_i|`` for the next step
``dy`` (units of u), both below their tolerances. An infeasible problem has an unbounded
dual: the multipliers grow until ``blowup`` (``DIVERGED``) or the step cap.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

CONVERGED = 0
MAX_STEPS = 1
DIVERGED = 2

EULER = 0
ACCELERATED = 1
SCHEMES = {"euler": EULER, "accelerated": ACCELERATED}

R_PRIMAL = 0  # max(|A u - b|, max(C u - d, 0))
R_PREDICTED = 1  # predicted change of u by the next step (units of u)
R_Y = 2  # max |y|
R_RESTARTS = 3  # momentum restarts
N_RES = 4


class Settings(NamedTuple):
    """Scalar settings of one ``integrate`` run.

    Attributes
    ----------
    scheme : int
        ``EULER`` or ``ACCELERATED``.
    step : float
        ``s``: the step in the Jacobi-scaled metric (1 / lambda_max, see module docstring).
    max_steps : int
        Cap on steps.
    tol_primal, tol_u : float
        Settling tolerances: primal residual (row units), predicted change of u (units of u).
    blowup : float
        A multiplier magnitude beyond which the run counts as diverged.
    """

    scheme: int
    step: float
    max_steps: int
    tol_primal: float
    tol_u: float
    blowup: float


@njit(cache=True, inline="always")
def _output(y, u, r, uhat, w, R, e, lb, ub, n, k):
    """u = clip(uhat - W R^T y, lb, ub) and r = R u - e (R = [A; C], e = [b; d])."""
    for i in range(n):
        s = 0.0
        for j in range(k):
            s += R[j, i] * y[j]
        v = uhat[i] - w[i] * s
        u[i] = min(max(v, lb[i]), ub[i])
    for j in range(k):
        s = -e[j]
        for i in range(n):
            s += R[j, i] * u[i]
        r[j] = s


@njit(cache=True, inline="always")
def _project_step(y, r, out, dinv, step, m, k):
    """out = P_Y(y + step D^-1 r): the equality multipliers free, the rows' clipped at 0."""
    for j in range(k):
        v = y[j] + step * dinv[j] * r[j]
        out[j] = v if j < m or v > 0.0 else 0.0


@njit(cache=True)
def integrate(y, u, uhat, w, R, e, lb, ub, dinv, m, settings, res):
    """Integrate from multipliers ``y`` (m + p, updated in place) until settled.

    Parameters
    ----------
    y : float64 array (k,)
        (lam, nu), k = m + p; nu must be >= 0 on entry. The final state on return.
    u : float64 array (n,)
        Receives the output layer at the final state.
    uhat, w : float64 arrays (n,)
        The cost's target and W = 1 / (2G).
    R : float64 array (k, n); e : float64 array (k,)
        The rows ``[A; C]`` and right-hand sides ``[b; d]``.
    lb, ub : float64 arrays (n,)
        The box.
    dinv : float64 array (k,)
        1 / diag(M), the Jacobi scaling.
    m : int
        Equality rows (the first m of R).
    settings : Settings
    res : float64 array (N_RES,)
        Receives the slots named ``R_*``.

    Returns
    -------
    outcome : int
        ``CONVERGED``, ``MAX_STEPS`` or ``DIVERGED``.
    steps : int
    """
    n = uhat.shape[0]
    k = y.shape[0]
    r = np.empty(k)
    ynew = np.empty(k)
    yprev = y.copy()
    z = y.copy()
    t = 1.0
    step = settings.step
    res[R_RESTARTS] = 0.0
    for it in range(settings.max_steps + 1):
        # check at the current iterate y
        _output(y, u, r, uhat, w, R, e, lb, ub, n, k)
        primal = 0.0
        big = 0.0
        for j in range(k):
            v = abs(r[j]) if j < m else max(r[j], 0.0)
            primal = max(primal, v)
            if not abs(y[j]) <= big:  # a NaN propagates into big
                big = abs(y[j])
        _project_step(y, r, ynew, dinv, step, m, k)
        du = 0.0
        for i in range(n):
            s = 0.0
            for j in range(k):
                s += R[j, i] * (ynew[j] - y[j])
            du = max(du, w[i] * abs(s))
        res[R_PRIMAL] = primal
        res[R_PREDICTED] = du
        res[R_Y] = big
        if not big <= settings.blowup:
            return DIVERGED, it
        if primal <= settings.tol_primal and du <= settings.tol_u:
            return CONVERGED, it
        if it == settings.max_steps:
            return MAX_STEPS, it
        if settings.scheme == EULER:
            for j in range(k):
                y[j] = ynew[j]
            continue
        # accelerated: the projected step from the extrapolated point z
        _output(z, u, r, uhat, w, R, e, lb, ub, n, k)
        _project_step(z, r, ynew, dinv, step, m, k)
        restart = 0.0
        for j in range(k):
            restart += (z[j] - ynew[j]) * (ynew[j] - y[j]) / dinv[j]
        for j in range(k):
            yprev[j] = y[j]
            y[j] = ynew[j]
        if restart > 0.0:
            t = 1.0
            res[R_RESTARTS] += 1.0
            for j in range(k):
                z[j] = y[j]
        else:
            t_next = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            beta = (t - 1.0) / t_next
            t = t_next
            for j in range(k):
                z[j] = y[j] + beta * (y[j] - yprev[j])
    return MAX_STEPS, settings.max_steps
