"""The networks' multiplier neurons as ``Duals`` (``solvers.solution``'s sign convention).

The networks' multipliers are Lagrange multipliers of the step's QP; these functions only
re-index and re-sign what the kernels already hold, so that the benchmark can compute
their dual residual and duality gap like any library's. Called where each
network builds its ``Solution``, after the timed run.

- ``lagrangian`` / ``lagrangian-mdmm``: ``L = f + beta.(A u - b) + gamma.(h + z^2)``, one
  ``h_j = sgn_j (u[idx_j] - bnd_j)`` per finite bound (``sgn = +1``: an upper bound) and
  one ``C_k u - d_k`` per row: ``eq = beta``, ``upper`` / ``lower`` the ``gamma`` of the
  upper / lower bound rows, ``rows`` the rows' ``gamma`` (each divided by its row's scale
  when the network ran on unit-scaled rows). The neurons are kept as they settled: a
  slightly wrong-signed gamma stays so (``solvers.kkt.sign_violation`` reports it).
- ``projection-network`` (with rows: its primal-dual form): the neurons are ``y = (lam,
  nu)`` for ``R = [A; C]``, and the output layer is ``u = clip(v, lb, ub)`` with
  ``v = uhat - W R^T y``, ``W = diag(1 / 2G)``; the clip's box multipliers are implicit in
  it, ``z_box = upper - lower = 2 G (v - clip(v, lb, ub))`` (> 0 where v is cut at ub):
  exactly the multipliers that make ``H u + g + R^T y + z_box = 0`` at the network's own
  output.
"""

from __future__ import annotations

import numpy as np

from ..problem import StepQP
from ..solution import Duals, box_duals, make_duals


def multiplier_duals(
    qp: StepQP,
    beta: np.ndarray,
    gamma: np.ndarray,
    idx: np.ndarray,
    sgn: np.ndarray,
    row_scale: np.ndarray | None = None,
    eq_scale: np.ndarray | None = None,
) -> Duals | None:
    """``Duals`` of the Lagrangian networks' neurons (module docstring).

    Parameters
    ----------
    qp : StepQP
        The problem (n, m, p).
    beta : array (m,)
        Equality multipliers as the kernel holds them (of the scaled rows when
        ``eq_scale`` is given).
    gamma : array (k + p,)
        The bound rows' multipliers (k = ``idx.size``, in ``bound_rows`` order), then the
        rows' (of the scaled rows when ``row_scale`` is given).
    idx, sgn : arrays (k,)
        The variable and the side (+1 upper, -1 lower) of each bound row.
    row_scale, eq_scale : arrays (p,), (m,), optional
        The norms the rows of C / A were divided by (None: unscaled).
    """
    k = idx.size
    g = np.asarray(gamma, dtype=float)
    lower, upper = np.zeros(qp.n), np.zeros(qp.n)
    up = sgn > 0
    upper[idx[up]] = g[:k][up]
    lower[idx[~up]] = g[:k][~up]
    eq = np.asarray(beta, dtype=float)
    if eq_scale is not None:
        eq = eq / eq_scale
    rows = g[k:]
    if row_scale is not None:
        rows = rows / row_scale
    return make_duals(eq, lower, upper, rows if qp.p else None)


def projection_duals(qp: StepQP, y: np.ndarray) -> Duals | None:
    """``Duals`` of the projection network's neurons ``y = (lam (m), nu (p))`` with the
    clip's box multipliers (module docstring)."""
    y = np.asarray(y, dtype=float)
    m = qp.m
    back = qp.A.T @ y[:m] if m else np.zeros(qp.n)
    if qp.C is not None and qp.p:
        back = back + qp.C.T @ y[m:]
    v = qp.uhat - back / (2.0 * qp.G)
    z_box = 2.0 * qp.G * (v - np.clip(v, qp.lb, qp.ub))
    return box_duals(y[:m], z_box, y[m:] if qp.p else None)
