"""Desired end-effector paths p(t), 0 <= t <= duration (SI units: m, rad, s).

Three kinds, each named by a scenario file's ``[path] kind``:

- ``line``: p(t) = start + velocity t;
- ``arc`` (or ``circle``): p(t) = centre + radius (cos phi(t), sin phi(t)) with
  phi(t) = start_angle + angular_speed t (a ``circle`` is an arc that may run a full turn);
- ``polyline``: way-points joined by straight segments, run at a constant speed.

Every path holds still at p(duration) after its end. ``tangent(t)`` is the direction of
motion (not normalised), the closed loop's fallback direction when the desired
displacement is negligible (``scenarios.step_problem.tracking_rows``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

KINDS = ("line", "arc", "circle", "polyline")


@dataclass(frozen=True, eq=False)
class LinePath:
    """p(t) = start + velocity * t, 0 <= t <= duration (m, m/s, s)."""

    start: np.ndarray  # (2,) m
    velocity: np.ndarray  # (2,) m/s
    duration: float  # s
    kind: str = "line"

    def at(self, t: float) -> np.ndarray:
        return self.start + self.velocity * min(max(t, 0.0), self.duration)

    def tangent(self, t: float) -> np.ndarray:
        return self.velocity


@dataclass(frozen=True, eq=False)
class ArcPath:
    """p(t) = centre + radius (cos phi, sin phi), phi = start_angle + angular_speed t.

    centre (2,) m, radius m, start_angle rad, angular_speed rad/s (sign: sense of motion).
    """

    centre: np.ndarray
    radius: float
    start_angle: float
    angular_speed: float
    duration: float
    kind: str = "arc"

    def _phi(self, t: float) -> float:
        return self.start_angle + self.angular_speed * min(max(t, 0.0), self.duration)

    def at(self, t: float) -> np.ndarray:
        phi = self._phi(t)
        return self.centre + self.radius * np.array([math.cos(phi), math.sin(phi)])

    def tangent(self, t: float) -> np.ndarray:
        phi = self._phi(t)
        return self.radius * self.angular_speed * np.array([-math.sin(phi), math.cos(phi)])


@dataclass(frozen=True, eq=False)
class PolylinePath:
    """Way-points (k, 2) m, k >= 2, run in order at ``speed`` m/s; stops at the last one."""

    waypoints: np.ndarray
    speed: float
    duration: float
    kind: str = "polyline"

    @property
    def segment_lengths(self) -> np.ndarray:
        """(k - 1,) m."""
        return np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1)

    @property
    def length(self) -> float:
        return float(self.segment_lengths.sum())

    def _locate(self, t: float) -> tuple[int, float]:
        """(segment index, distance along it) at time t."""
        s = self.speed * min(max(t, 0.0), self.duration)
        ends = np.cumsum(self.segment_lengths)
        i = min(int(np.searchsorted(ends, s, side="right")), len(ends) - 1)
        start = float(ends[i - 1]) if i > 0 else 0.0
        return i, min(s - start, float(self.segment_lengths[i]))

    def at(self, t: float) -> np.ndarray:
        i, along = self._locate(t)
        a, b = self.waypoints[i], self.waypoints[i + 1]
        return a + (b - a) * (along / float(self.segment_lengths[i]))

    def tangent(self, t: float) -> np.ndarray:
        i, _ = self._locate(t)
        d = self.waypoints[i + 1] - self.waypoints[i]
        return d / float(np.linalg.norm(d)) * self.speed


Path = LinePath | ArcPath | PolylinePath


def sample(path: Path, ts: np.ndarray) -> np.ndarray:
    """p(t) at every time of ``ts`` (s, (k,)): (k, 2) m."""
    return np.array([path.at(float(t)) for t in ts])
