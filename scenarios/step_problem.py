"""The per-step QP of the paper, Eqs (1)-(6), for a planar position task.

The unknown u_i multiplies the differential joint motion delta: joint i moves by
u_i * delta (rad) this step. Z_i = J[:, i] * delta is the end-effector displacement of
joint i alone; its components along the desired displacement V_d (tangential, V_ci) and
along the normal (orthogonal, V_ei) give the two equality rows:

    sum_i u_i (Z_i . t) = |V_d|      (Eq 1, the tangential parts add up to V_d)
    sum_i u_i (Z_i . n) = 0          (Eq 2, the orthogonal parts cancel)

so A = [t^T Z; n^T Z] (2, n) and b = [t . V_d, n . V_d] = [|V_d|, 0], both divided by the
scenario's ``row_unit`` (a length; 1 mm by default, the paper's unit). The scaling does
not change the QP's solution, but solvers judge equality residuals in absolute terms:
in metres the rows' entries are about 7e-3 and a residual of 1e-6 would allow errors in u
of about 1e-3; in mm they are about 7 and the same residual allows about 1e-7.
Bounds (Eq 6) intersect three boxes on the joint increment: joint limits, maximum
velocity (|dq| <= v_max dt) and maximum acceleration (|dq - dq_prev| <= a_max dt^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import PlanarArm, split_displacements


@dataclass(frozen=True)
class Limits:
    """Joint limits (rad), maximum velocity (rad/s) and acceleration (rad/s^2), each (n,)."""

    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray


@dataclass(frozen=True, eq=False)
class StepBounds:
    lb: np.ndarray  # (n,) on u
    ub: np.ndarray
    dropped_acceleration: np.ndarray  # (n,) bool: acceleration box conflicted and was dropped


def step_bounds(
    q: np.ndarray, dq_prev: np.ndarray, limits: Limits, dt: float, delta: float
) -> StepBounds:
    """Bounds on u for this step (see module docstring), in units of delta.

    If the acceleration box does not meet the joint-limit and velocity boxes for some joint
    (possible only next to a joint limit, or after a fallback), that joint's acceleration
    bound is dropped for this step and flagged: position and speed limits take priority.
    """
    pos_lo, pos_hi = limits.q_min - q, limits.q_max - q
    vel = limits.v_max * dt
    acc = limits.a_max * dt * dt
    lo = np.maximum(pos_lo, -vel)
    hi = np.minimum(pos_hi, vel)
    # If q has crept past a limit the position box excludes 0; still never exceed speed.
    hi = np.maximum(hi, lo)
    alo = np.maximum(lo, dq_prev - acc)
    ahi = np.minimum(hi, dq_prev + acc)
    dropped = alo > ahi
    lb = np.where(dropped, lo, alo) / delta
    ub = np.where(dropped, hi, ahi) / delta
    return StepBounds(lb, ub, dropped)


@dataclass(frozen=True, eq=False)
class TrackingRows:
    A: np.ndarray  # (2, n), in row_unit
    b: np.ndarray  # (2,), in row_unit
    tangential: np.ndarray  # (n,) Z_i . t (m)
    orthogonal: np.ndarray  # (n,) Z_i . n (m)
    direction: np.ndarray  # (2,) unit t


def tracking_rows(
    arm: PlanarArm,
    q: np.ndarray,
    v_d: np.ndarray,
    delta: float,
    fallback_direction: np.ndarray,
    row_unit: float = 1e-3,
) -> TrackingRows:
    """Eqs (1)-(2) for desired displacement ``v_d`` (m, (2,)) at configuration q.

    A and b are in units of ``row_unit`` (m); ``tangential`` / ``orthogonal`` stay in m.

    When |v_d| is negligible the tangent is taken from ``fallback_direction`` (the path's
    own direction) and b keeps both components of v_d, so the rows stay well defined.
    """
    Z = arm.jacobian(q) * delta
    norm = float(np.linalg.norm(v_d))
    t = v_d / norm if norm > 1e-12 else fallback_direction / np.linalg.norm(fallback_direction)
    tang, orth = split_displacements(Z, t)
    nrm = np.array([-t[1], t[0]])
    A = np.stack([tang, orth]) / row_unit
    b = np.array([t @ v_d, nrm @ v_d]) / row_unit
    return TrackingRows(A, b, tang, orth, t)
