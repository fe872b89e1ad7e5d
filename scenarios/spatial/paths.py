"""Desired end-effector paths in 3-D (SI units: m, rad, s).

Two kinds, a spatial scenario file's ``[path] kind``:

- ``line``: p(t) = start + velocity t (``scenarios.paths.LinePath``, whose arithmetic holds
  in any dimension);
- ``circle``: a circle (or arc) through the start point about the axis through ``centre``
  along ``normal``: p(t) = c + r (cos phi u + sin phi v), phi = angular_speed t, with u the
  unit vector from the circle's centre c to the start and v = normal x u.

Both hold still at p(duration) after their end, like the planar paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from ..paths import LinePath

KINDS = ("line", "circle")


@dataclass(frozen=True, eq=False)
class CirclePath3:
    """p(t) = centre + radius (cos phi u + sin phi v), phi = angular_speed min(t, duration).

    centre (3,) m, u and v orthonormal (3,), radius m, angular_speed rad/s, duration s.
    """

    centre: np.ndarray
    u: np.ndarray
    v: np.ndarray
    radius: float
    angular_speed: float
    duration: float
    kind: str = "circle"

    def _phi(self, t: float) -> float:
        return self.angular_speed * min(max(t, 0.0), self.duration)

    def at(self, t: float) -> np.ndarray:
        phi = self._phi(t)
        return self.centre + self.radius * (math.cos(phi) * self.u + math.sin(phi) * self.v)

    def tangent(self, t: float) -> np.ndarray:
        phi = self._phi(t)
        return self.radius * self.angular_speed * (-math.sin(phi) * self.u + math.cos(phi) * self.v)


def circle_through(
    start: np.ndarray, centre: np.ndarray, normal: np.ndarray, omega: float, duration: float
) -> CirclePath3:
    """The circle through ``start`` about the axis (``centre``, ``normal``); see the module.

    Raises
    ------
    ValueError
        When ``normal`` is zero or ``start`` lies on the axis.
    """
    nrm = float(np.linalg.norm(normal))
    if nrm == 0:
        raise ModelError("circle_through", "normal", normal, "a non-zero vector")
    k = normal / nrm
    c = centre + float((start - centre) @ k) * k
    r_vec = start - c
    radius = float(np.linalg.norm(r_vec))
    if radius <= 1e-9:
        raise ModelError("circle_through", "start", start, "a point off the circle's axis")
    u = r_vec / radius
    return CirclePath3(c, u, np.cross(k, u), radius, omega, duration)


Path3 = LinePath | CirclePath3
