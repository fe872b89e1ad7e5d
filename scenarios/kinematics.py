"""Planar serial arm of n revolute joints (SI units: m, rad).

Joint angles are *relative* by default (each measured from the previous link's direction;
the first from the x axis), positive counter-clockwise, and the base is at the origin; see
docs/MODEL.md for why this convention. ``absolute = True`` reads every angle from the x
axis instead, and ``base`` moves the base (both are gap 1's kinematic conventions, set by a
scenario's optional ``[kinematics]`` table).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ModelError


@dataclass(frozen=True)
class PlanarArm:
    """Link lengths ``lengths`` (m, shape (n,), n >= 2).

    ``absolute``: joint angles measured from the x axis (False: from the previous link).
    ``base``: the base's position (m, (x, y)); the origin by default.
    """

    lengths: tuple[float, ...]
    absolute: bool = False
    base: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if len(self.lengths) < 2:
            raise ModelError("PlanarArm", "lengths", self.lengths, "at least 2 links")
        if any(not np.isfinite(x) or x <= 0 for x in self.lengths):
            raise ModelError("PlanarArm", "lengths", self.lengths, "every length finite and > 0")

    @property
    def n(self) -> int:
        return len(self.lengths)

    @property
    def reach(self) -> float:
        """Outer radius of the workspace (m)."""
        return float(sum(self.lengths))

    @property
    def inner_reach(self) -> float:
        """Inner radius of the workspace (m): max(0, longest link - sum of the others)."""
        longest = max(self.lengths)
        return max(0.0, 2 * longest - self.reach)

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of the base, every joint and the end effector, shape (n + 1, 2), m."""
        absolute = np.asarray(q, dtype=float) if self.absolute else np.cumsum(q)
        L = np.asarray(self.lengths)
        steps = np.stack([L * np.cos(absolute), L * np.sin(absolute)], axis=1)
        out = np.zeros((self.n + 1, 2))
        out[1:] = np.cumsum(steps, axis=0)
        if self.base != (0.0, 0.0):  # the default adds nothing, so its answers stay bit-for-bit
            out += np.asarray(self.base)
        return out

    def forward(self, q: np.ndarray) -> np.ndarray:
        """End-effector position, shape (2,), m."""
        return self.joint_positions(q)[-1]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d(end effector)/dq, shape (2, n), m/rad. Column i: rotation about joint i."""
        pts = self.joint_positions(q)
        # relative angles: joint i turns everything beyond it; absolute: link i alone
        r = np.diff(pts, axis=0) if self.absolute else pts[-1] - pts[:-1]
        return np.stack([-r[:, 1], r[:, 0]])


def split_displacements(Z: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's split of each joint's displacement Z_i (columns of Z, shape (2, n)).

    Returns (tangential, orthogonal) *signed components*, each shape (n,): the component
    of Z_i along the unit vector ``direction`` and along its left normal. V_ci is
    tangential[i] * direction, V_ei is orthogonal[i] * normal.
    """
    t = direction / np.linalg.norm(direction)
    nrm = np.array([-t[1], t[0]])
    return t @ Z, nrm @ Z


def nearest_configuration(
    arm: PlanarArm,
    target: np.ndarray,
    q_ref: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    tol: float = 1e-9,
) -> np.ndarray | None:
    """The configuration nearest ``q_ref`` (rad, Euclidean) whose end effector is at
    ``target`` (m, (2,)), within [q_min, q_max]; None when none is found to ``tol`` (m).

    Solved from ``q_ref`` by SciPy's SLSQP (deterministic): a local answer, the one a
    reader who trusts the printed path and doubts the printed angles would pick.
    """
    from scipy.optimize import minimize

    q_ref = np.asarray(q_ref, dtype=float)
    target = np.asarray(target, dtype=float)
    res = minimize(
        lambda q: 0.5 * float(np.sum((q - q_ref) ** 2)),
        q_ref,
        jac=lambda q: q - q_ref,
        method="SLSQP",
        bounds=list(zip(q_min, q_max)),
        constraints=[
            {
                "type": "eq",
                "fun": lambda q: arm.forward(q) - target,
                "jac": lambda q: arm.jacobian(q),
            }
        ],
        options={"maxiter": 500, "ftol": 1e-14},
    )
    q = np.asarray(res.x, dtype=float)
    if np.linalg.norm(arm.forward(q) - target) > tol:
        return None
    return q
