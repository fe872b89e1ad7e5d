"""Circular obstacles and link-obstacle distances (m)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Circle:
    """A circular obstacle: centre (m, shape (2,)) and radius (m, > 0)."""

    centre: tuple[float, float]
    radius: float


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` (..., 2) to segments a-b (each (..., 2)), broadcast."""
    ab = b - a
    denom = np.sum(ab * ab, axis=-1)
    t = np.where(denom > 0, np.sum((p - a) * ab, axis=-1) / np.where(denom > 0, denom, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def link_clearances(joints: np.ndarray, obstacles: tuple[Circle, ...]) -> np.ndarray:
    """Clearance of each link: min over obstacles of (segment-centre distance - radius).

    ``joints`` is (n + 1, 2) from ``PlanarArm.joint_positions``; returns (n,) in m,
    negative when a link penetrates an obstacle, +inf when there are no obstacles.
    """
    n = joints.shape[0] - 1
    if not obstacles:
        return np.full(n, np.inf)
    centres = np.array([o.centre for o in obstacles])  # (k, 2)
    radii = np.array([o.radius for o in obstacles])  # (k,)
    a = joints[:-1][:, None, :]  # (n, 1, 2)
    b = joints[1:][:, None, :]
    d = point_segment_distance(centres[None, :, :], a, b) - radii[None, :]  # (n, k)
    return d.min(axis=1)
