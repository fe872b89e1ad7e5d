"""Section 3's proximity quantities: d_i, links in danger, Cd_ij and SCd_j.

Interpretation (docs/MODEL.md, "Cd and SCd"): for each joint j the differential motion
is tried in both directions; the direction s_j kept for joint j is the one that increases
the summed clearance of the links in danger most (with a single link in danger this is
exactly the paper's Cd_ij = max(d+_ij - d_i, d-_ij - d_i)). Cd_ij is then the *signed*
change of link i's clearance under that direction (so a joint that frees one link by
pushing another into the obstacle shows a negative Cd for the other), and SCd_j is its
sum over all links (Eq 11).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import Circle, link_clearances
from .kinematics import PlanarArm


@dataclass(frozen=True, eq=False)
class Proximity:
    """All in metres; i indexes links, j joints (both 0-based)."""

    clearance: np.ndarray  # (n,) d_i
    danger: np.ndarray  # (n,) bool, d_i <= d_min
    direction: np.ndarray  # (n,) s_j in {+1, -1}
    cd: np.ndarray  # (n_links, n_joints) Cd_ij, signed change under s_j
    scd: np.ndarray  # (n_joints,) SCd_j

    @property
    def any_danger(self) -> bool:
        return bool(self.danger.any())


def clearances(arm: PlanarArm, q: np.ndarray, obstacles: tuple[Circle, ...]) -> np.ndarray:
    """d_i for every link at configuration q, (n,) m."""
    return link_clearances(arm.joint_positions(q), obstacles)


def proximity(
    arm: PlanarArm, q: np.ndarray, obstacles: tuple[Circle, ...], d_min: float, delta: float
) -> Proximity:
    """Compute d_i, the danger set and, when any link is in danger, Cd_ij and SCd_j.

    ``delta`` is the differential joint motion (rad) tried in each direction.
    """
    n = arm.n
    d = clearances(arm, q, obstacles)
    danger = d <= d_min
    if not danger.any():
        zeros = np.zeros((n, n))
        return Proximity(d, danger, np.ones(n), zeros, np.zeros(n))
    plus = np.empty((n, n))
    minus = np.empty((n, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = delta
        plus[:, j] = clearances(arm, q + dq, obstacles) - d
        minus[:, j] = clearances(arm, q - dq, obstacles) - d
    gain_plus = plus[danger].sum(axis=0)
    gain_minus = minus[danger].sum(axis=0)
    direction = np.where(gain_plus >= gain_minus, 1.0, -1.0)
    cd = np.where(direction[None, :] > 0, plus, minus)
    return Proximity(d, danger, direction, cd, cd.sum(axis=0))
