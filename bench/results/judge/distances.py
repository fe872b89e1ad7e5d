"""Segment-to-ball distances of the judge, written apart from the model's (SI units: m).

One formula serves both arms: a planar link is a segment of radius 0 and an obstacle a
circle (D = 2); a spatial link is a capsule (segment a-b, radius r) and an obstacle a
sphere (D = 3). The clearance of a link to an obstacle of centre c and radius rho is
``dist(c, segment) - r - rho``, the same quantity the model defines; only the way the
distance is found differs.

How it differs from the model (``scenarios/geometry.py``, ``scenarios/spatial/distances.py``):
the model projects c on the segment's line, clamps the parameter to [0, 1] and measures to
that closest point. Here no closest point is formed. Three candidates are computed
separately, the distances ``|c - a|`` and ``|c - b|`` to both end points and the
perpendicular distance ``|(b - a) x (c - a)| / |b - a|`` (the parallelogram's area over its
base), and the perpendicular one is admitted only where its foot falls on the segment
(``0 <= (c - a).(b - a) <= |b - a|^2``); the distance is the least admitted candidate.
The two agree to rounding (about 1e-16 m on the benchmark's sizes): a mistake in either
shows as a disagreement far above it.
"""

from __future__ import annotations

import numpy as np


def _cross_norm(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """|u x v| for vectors (..., D), D = 2 (the scalar cross product) or 3."""
    if u.shape[-1] == 2:
        return np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])
    cx = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    cy = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    cz = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return np.sqrt(cx * cx + cy * cy + cz * cz)


def segment_point_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance (m) from points ``c`` to segments ``a``-``b``, all (..., D), broadcast.

    A segment with a == b is a point: its perpendicular candidate is never admitted.
    """
    ab = b - a
    ac = c - a
    length2 = np.sum(ab * ab, axis=-1)
    along = np.sum(ac * ab, axis=-1)
    ends = np.minimum(np.linalg.norm(ac, axis=-1), np.linalg.norm(c - b, axis=-1))
    inside = (length2 > 0) & (along >= 0) & (along <= length2)
    safe = np.where(length2 > 0, length2, 1.0)
    perpendicular = _cross_norm(ab, ac) / np.sqrt(safe)
    return np.where(inside, np.minimum(perpendicular, ends), ends)


def link_clearances(
    ends: np.ndarray, link_radius: np.ndarray, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Each link's clearance: the least over obstacles of distance minus both radii.

    Parameters
    ----------
    ends : ndarray, shape (..., L, 2, D)
        The links' end points (m).
    link_radius : ndarray, shape (L,)
        Link radii (m; 0 for a planar link).
    centres : ndarray, shape (K, D)
        Obstacle centres (m).
    radii : ndarray, shape (K,)
        Obstacle radii (m).

    Returns
    -------
    ndarray, shape (..., L)
        m; negative inside an obstacle, +inf when there are no obstacles.
    """
    if centres.shape[0] == 0:
        return np.full(ends.shape[:-2], np.inf)
    a = ends[..., :, None, 0, :]  # (..., L, 1, D)
    b = ends[..., :, None, 1, :]
    d = segment_point_distance(a, b, centres) - radii  # (..., L, K)
    return np.asarray(d.min(axis=-1) - link_radius)
