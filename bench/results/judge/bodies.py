"""What the judge needs of an arm: its links' end points from q, and how fast they can move.

``Body`` holds, for a planar or a spatial scenario, the obstacles, the links' radii, the
arm's own forward kinematics (one configuration at a time: ``PlanarArm.joint_positions``
or the robot's ``kinematics(q).ends``), a vectorised forward kinematics for the many
configurations sampled between steps, and ``rates``: for every link l and joint j an
upper bound (m/rad) on the speed of any point of link l per unit speed of joint j, the
same at every configuration. The vectorised kinematics is checked against the arm's own
at every stored step (``bench.results.judge.judge``), so a mistake in it cannot pass unseen.

Rates, planar (link l joins joint points l and l+1; joint j sits at point j):
relative angles: joint j turns every link beyond it about point j, and a point of link
l >= j lies within ``sum_{i=j..l} L_i`` of point j (triangle inequality along the chain);
absolute angles: q_j turns link j alone about point j and carries the links beyond with
point j+1, whose speed is ``L_j``, so the rate is ``L_j`` for every l >= j.

Rates, spatial (revolute joints, a serial chain; joint i's frame has its origin o_i on
joint i's axis): the velocity joint j gives a point p is ``axis_j x (p - o_j)``, of size at
most ``|p - o_j|``. For p fixed in frame f >= j, ``|p - o_j| <= sum_{i=j+1..f} |o_i - o_{i-1}|
+ |p - o_f|``, and each term is a constant of the robot: o_i is fixed in frame i - 1 (its
translation t_i there) and p in frame f (its local coordinates). A capsule's segment
points are convex combinations of its two ends, so they move no faster than the faster
end: the capsule's rate is the larger of its ends' rates. The capsule's radius and the
sphere's do not move, so the clearance changes no faster than the segment's points.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from scenarios import Scenario
from scenarios.spatial import SpatialScenario


@dataclass(frozen=True, eq=False)
class Body:
    """An arm and its obstacles as the judge sees them (SI units).

    Attributes
    ----------
    n : int
        Joint count.
    link_radius : ndarray, shape (L,)
        m; 0 for planar links.
    centres : ndarray, shape (K, D)
        Obstacle centres (m).
    radii : ndarray, shape (K,)
        Obstacle radii (m).
    rates : ndarray, shape (L, n)
        Bound on the speed of any point of link l per unit speed of joint j (m/rad).
    model_ends : callable
        q (rad, (n,)) -> (L, 2, D) end points by the arm's own kinematics.
    batch_ends : callable
        qs (rad, (S, n)) -> (S, L, 2, D), vectorised.
    """

    n: int
    link_radius: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    rates: np.ndarray
    model_ends: Callable[[np.ndarray], np.ndarray]
    batch_ends: Callable[[np.ndarray], np.ndarray]

    @property
    def links(self) -> int:
        return int(self.link_radius.shape[0])


def body_of(scenario: Scenario | SpatialScenario) -> Body:
    """The ``Body`` of a planar (``scenarios.Scenario``) or spatial scenario."""
    if isinstance(scenario, SpatialScenario):
        return spatial_body(scenario)
    return planar_body(scenario)


def planar_body(sc: Scenario) -> Body:
    """A planar arm (``PlanarArm``) among circles: links of radius 0, D = 2."""
    arm = sc.arm
    lengths = np.asarray(arm.lengths, dtype=float)
    n = lengths.shape[0]
    base = np.asarray(arm.base, dtype=float)

    def model_ends(q: np.ndarray) -> np.ndarray:
        p = arm.joint_positions(q)
        return np.stack([p[:-1], p[1:]], axis=1)

    def batch_ends(qs: np.ndarray) -> np.ndarray:
        angles = qs if arm.absolute else np.cumsum(qs, axis=1)
        steps = lengths[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        pts = np.zeros((qs.shape[0], n + 1, 2))
        pts[:, 1:] = np.cumsum(steps, axis=1)
        pts += base
        return np.stack([pts[:, :-1], pts[:, 1:]], axis=2)

    j, l_ = np.meshgrid(np.arange(n), np.arange(n))  # l_ rows (links), j columns (joints)
    if arm.absolute:
        rates = np.where(j <= l_, lengths[j], 0.0)
    else:
        suffix = np.concatenate([np.cumsum(lengths[::-1])[::-1], [0.0]])  # sum_{i>=j} L_i
        rates = np.where(j <= l_, suffix[j] - suffix[l_ + 1], 0.0)
    centres = np.array([o.centre for o in sc.obstacles], dtype=float).reshape(-1, 2)
    radii = np.array([o.radius for o in sc.obstacles], dtype=float)
    return Body(n, np.zeros(n), centres, radii, rates, model_ends, batch_ends)


def _rotations(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues: rotations about unit ``axes`` (3,) by ``angles`` (S,), (S, 3, 3)."""
    x, y, z = axes
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def spatial_body(sc: SpatialScenario) -> Body:
    """A spatial robot (``scenarios.robots``) among spheres: capsules, D = 3.

    The chain is read from one evaluation at the scenario's start configuration: joint i's
    axis in its own frame, ``u_i = R_i^T axis_i``, and the constant placement of frame i
    in frame i - 1 once joint i's own turn is taken out, ``P_i = R_{i-1}^T R_i Rot(u_i,
    q0_i)^T`` and ``t_i = R_{i-1}^T (o_i - o_{i-1})``; then ``R_i(q) = R_{i-1}(q) P_i
    Rot(u_i, q_i)`` and ``o_i(q) = o_{i-1}(q) + R_{i-1}(q) t_i``.
    """
    arm = sc.arm
    caps = arm.capsules
    n = int(arm.n)
    q0 = np.asarray(sc.q0, dtype=float)
    kin = arm.kinematics(q0)
    R, o = kin.rotations, kin.origins
    u = np.array([R[i].T @ kin.axes[i - 1] for i in range(1, n + 1)])
    place = np.array(
        [R[i - 1].T @ R[i] @ _rotations(u[i - 1], q0[i - 1 : i])[0].T for i in range(1, n + 1)]
    )
    trans = np.array([R[i - 1].T @ (o[i] - o[i - 1]) for i in range(1, n + 1)])

    def model_ends(q: np.ndarray) -> np.ndarray:
        return np.asarray(arm.kinematics(q).ends)

    def batch_ends(qs: np.ndarray) -> np.ndarray:
        S = qs.shape[0]
        rot = np.empty((S, n + 1, 3, 3))
        org = np.empty((S, n + 1, 3))
        rot[:, 0], org[:, 0] = R[0], o[0]
        for i in range(1, n + 1):
            org[:, i] = org[:, i - 1] + rot[:, i - 1] @ trans[i - 1]
            rot[:, i] = rot[:, i - 1] @ place[i - 1] @ _rotations(u[i - 1], qs[:, i - 1])
        a = org[:, caps.joint_a] + np.einsum("skij,kj->ski", rot[:, caps.joint_a], caps.a)
        b = org[:, caps.joint_b] + np.einsum("skij,kj->ski", rot[:, caps.joint_b], caps.b)
        return np.stack([a, b], axis=2)

    link = np.linalg.norm(trans, axis=1)  # |o_i - o_{i-1}|, i = 1..n

    def end_rates(frame: np.ndarray, local: np.ndarray) -> np.ndarray:
        """(L, n): bound of |p - o_j| for joints j = 1..n that move p (0 for the others)."""
        out = np.zeros((len(frame), n))
        for k, (f, p) in enumerate(zip(frame, local)):
            for j in range(1, int(f) + 1):
                out[k, j - 1] = link[j:f].sum() + np.linalg.norm(p)
        return out

    rates = np.maximum(end_rates(caps.joint_a, caps.a), end_rates(caps.joint_b, caps.b))
    spheres = np.asarray(sc.spheres, dtype=float).reshape(-1, 4)
    return Body(
        n,
        np.asarray(caps.radius, dtype=float),
        spheres[:, :3],
        spheres[:, 3],
        rates,
        model_ends,
        batch_ends,
    )
