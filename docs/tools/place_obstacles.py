"""How the obstacles of case_i and case_ii were placed (docs/MODEL.md, gap 2).

The paper's figures, which showed the obstacles, are missing. This script places a circle
of fixed radius (50 mm) from the paper's narrative, in two stages:

1. On the *obstacle-free* run (reference solver, no avoidance policy involved), score each
   centre of a 5 mm grid by how far its danger-onset times (first time a link comes within
   d_min = 40 mm) are from the narrative's:
   - Case (i): inside the region the arm encloses at t = 0 ("surrounded by the robot");
     L2 and L3 come into danger at about 8 s; L1 not before.
   - Case (ii): to the right of the arm at t = 0; L3 is the first link in danger (the
     "most dangerous"); L2 comes into danger at about 6 s.
2. Keep only centres whose run *with avoidance* (the scenario's own policy, reference
   solver) is collision-free: the paper reports that the arm avoids the obstacle, and a
   placement that no motion of the arm can avoid would contradict it. Case (ii): the best
   stage-1 centre that passes. Case (i): no centre that matches stage 1 well can be
   avoided (the obstacle is trapped inside the shrinking region the arm encloses), so
   stage 2 scores, on a 10 mm grid of the centres where L2 and L3 both come into danger in
   the free run, the avoidance run's own onset times against the narrative (L2 and L3 at
   about 8 s), among the collision-free ones.

No solver under test is involved. Run: python docs/tools/place_obstacles.py
"""

from __future__ import annotations

import dataclasses

import numpy as np

import scenarios
import solvers
from scenarios.geometry import Circle, point_segment_distance

RADIUS = 0.05  # m, fixed: the paper gives no size
D_MIN = 0.04  # m, the paper's d_ob
GRID_10MM = np.stack(
    np.meshgrid(np.arange(-0.2, 0.8, 0.01), np.arange(0.0, 0.6, 0.01)), -1
).reshape(-1, 2)
GRID = np.stack(np.meshgrid(np.arange(-0.2, 0.8, 0.005), np.arange(0.0, 0.6, 0.005)), -1).reshape(
    -1, 2
)


def run(name: str, centre=None):
    sc = scenarios.load(name)
    if centre is not None:
        sc = dataclasses.replace(
            sc, obstacles=(Circle((float(centre[0]), float(centre[1])), RADIUS),)
        )
    return sc, scenarios.simulate(sc, solvers.make("reference"))


def clearances(sc, traj, centres) -> np.ndarray:
    """(T, n_links, K) clearance of every link to every candidate centre."""
    pts = np.array([sc.arm.joint_positions(s.q) for s in traj.steps])  # (T, n+1, 2)
    a, b = pts[:, :-1, None, :], pts[:, 1:, None, :]
    return point_segment_distance(centres[None, None], a, b) - RADIUS


def onsets(d: np.ndarray, ts: np.ndarray) -> np.ndarray:
    hit = d <= D_MIN  # (T, n, K)
    return np.where(hit.any(axis=0), ts[np.argmax(hit, axis=0)], np.inf)  # (n, K)


def inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    res = np.zeros(len(points), bool)
    for (x1, y1), (x2, y2) in zip(poly, np.roll(poly, -1, axis=0)):
        crosses = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        res ^= crosses & (x < xc)
    return res


def place(free_name, name, admissible, free_score, loop_score=None, tries=60, grid=GRID):
    sc, tr = run(free_name)
    ts = np.array([s.t for s in tr.steps])
    pts0 = sc.arm.joint_positions(sc.q0)
    cand = grid[admissible(grid, pts0)]
    d = clearances(sc, tr, cand)
    ok = (d[0] > D_MIN).all(axis=0)  # never start in danger
    cand, d = cand[ok], d[:, :, ok]
    on = onsets(d, ts)
    scores = free_score(on)
    order = np.argsort(scores, kind="stable")
    if loop_score is not None:
        order = order[np.isfinite(scores[order])]
    results = []
    for k in order[:tries]:
        sc2, tr2 = run(name, cand[k])
        summ = tr2.summary()
        if summ["collisions"]:
            continue
        extra = loop_score(tr2) if loop_score else 0.0
        results.append((scores[k] + extra, cand[k], on[:, k], summ["min_clearance_per_link"]))
        if loop_score is None:
            break
    return min(results, key=lambda r: r[0])


def danger_onset(tr, link, after=0.0):
    for s in tr.steps:
        if s.t >= after and s.danger[link]:
            return s.t
    return np.inf


if __name__ == "__main__":
    best = place(
        "case_i_free",
        "case_i",
        admissible=lambda c, pts: inside(c, pts),
        # stage 1 here only selects centres where L2 and L3 both come into danger (finite)
        free_score=lambda on: np.where(np.isfinite(on[1]) & np.isfinite(on[2]), 0.0, np.inf),
        loop_score=lambda tr: abs(danger_onset(tr, 1) - 8) + abs(danger_onset(tr, 2) - 8),
        tries=10_000,
        grid=GRID_10MM,
    )
    print(
        "case_i :",
        f"centre_mm = [{best[1][0] * 1e3:.1f}, {best[1][1] * 1e3:.1f}]",
        "score",
        round(best[0], 3),
        "free-run onsets s",
        best[2],
        "min clearance mm",
        np.round(np.array(best[3]) * 1e3, 1),
    )
    best = place(
        "case_ii_free",
        "case_ii",
        admissible=lambda c, pts: c[:, 0] > pts[-1][0] + RADIUS,
        free_score=lambda on: (
            np.abs(on[1] - 6) + np.where((np.argmin(on, axis=0) == 2) & (on[2] < on[1]), 0, 100)
        ),
    )
    print(
        "case_ii:",
        f"centre_mm = [{best[1][0] * 1e3:.1f}, {best[1][1] * 1e3:.1f}]",
        "score",
        round(best[0], 3),
        "free-run onsets s",
        best[2],
        "min clearance mm",
        np.round(np.array(best[3]) * 1e3, 1),
    )
