"""How obstacle avoidance is posed in the per-step QP: the formulation axis.

``[formulation] kind`` in a scenario file:

- ``fuzzy_weighting`` (default; the paper): the fuzzy rules move the cost's weights G and
  targets uhat (``scenarios.weighting``); no inequality rows. The QP is built exactly as
  before this axis existed.
- ``velocity_damper`` (Faverjon & Tournassoud; mink's collision-avoidance limit): uniform
  weights (G = 1, uhat = 0) and one row per link-obstacle pair. Within the influence
  distance ``d_i`` the clearance d may shrink per step by at most
  ``xi dt (d - d_s) / (d_i - d_s)``; with the joint increment ``u delta``:

      -(dd/dq) u delta <= xi dt (d - d_s) / (d_i - d_s)

  written in the equality rows' length unit (``control.equality_unit_mm``). A pair beyond
  ``d_i`` keeps its row as the neutral ``0 u <= 1``, so every step of a scenario has the
  same p = links x obstacles (solvers keep their set-up and warm start).
- ``both``: the paper's weighting and the damper rows.

``dd/dq``: d = |p - c| - r with p the point of the link nearest the obstacle's centre c;
``dd/dq_j = n . (e_z x (p - o_j))`` for the joints j up to the link (o_j the joint's
position, n the unit vector from c to p), 0 beyond.

Constants (file: ``influence_distance_mm`` d_i, ``safety_distance_mm`` d_s,
``damper_gain_mm_s`` xi) need 0 <= d_s < d_i and xi > 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import Circle

KINDS = ("fuzzy_weighting", "velocity_damper", "both")


@dataclass(frozen=True)
class FormulationSettings:
    """The ``[formulation]`` table, SI units: d_i, d_s in m; xi in m/s."""

    kind: str = "fuzzy_weighting"
    influence_distance: float = 0.08
    safety_distance: float = 0.01
    damper_gain: float = 0.05

    @property
    def weighted(self) -> bool:
        """True when the paper's fuzzy weighting shapes the cost."""
        return self.kind in ("fuzzy_weighting", "both")

    @property
    def damper(self) -> bool:
        """True when the QP gets the velocity-damper rows."""
        return self.kind in ("velocity_damper", "both")


def damper_rows(
    joints: np.ndarray,
    obstacles: tuple[Circle, ...],
    s: FormulationSettings,
    dt: float,
    delta: float,
    row_unit: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity-damper rows (module docstring) at one configuration.

    Parameters
    ----------
    joints : array (n + 1, 2)
        Joint positions (base first, end effector last), m.
    obstacles : tuple of Circle
        The obstacles (m).
    s : FormulationSettings
    dt : float
        Control step, s.
    delta : float
        The differential joint motion, rad (u multiplies it).
    row_unit : float
        Length unit of the rows, m.

    Returns
    -------
    C : array (n * k, n), d : array (n * k,)
        One row per (link, obstacle), link-major; in ``row_unit`` per unit u.
    """
    n = joints.shape[0] - 1
    rows, rhs = [], []
    for link in range(n):
        a, b = joints[link], joints[link + 1]
        ab = b - a
        for ob in obstacles:
            c = np.asarray(ob.centre, dtype=float)
            t = float(np.clip(np.dot(c - a, ab) / max(float(np.dot(ab, ab)), 1e-300), 0.0, 1.0))
            p = a + t * ab
            gap = p - c
            dist = float(np.linalg.norm(gap))
            d = dist - ob.radius
            if d >= s.influence_distance or dist == 0.0:
                rows.append(np.zeros(n))
                rhs.append(1.0)
                continue
            nrm = gap / dist
            grad = np.zeros(n)
            for j in range(link + 1):
                r = p - joints[j]
                grad[j] = nrm[0] * -r[1] + nrm[1] * r[0]
            shrink = s.damper_gain * dt * (d - s.safety_distance)
            shrink /= s.influence_distance - s.safety_distance
            rows.append(-grad * delta / row_unit)
            rhs.append(shrink / row_unit)
    C = np.array(rows, dtype=float).reshape(len(rows), n)
    return C, np.array(rhs, dtype=float)
