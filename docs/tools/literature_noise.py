"""The closed-loop error of the literature networks under noise injected into their
dynamics (settings ``noise``, ``noise_level``, ``noise_seed``;
``solvers/networks/literature.py``), as that literature tests it: per network, kind and
level, each network's own closed loop of a scenario, with the largest path error (mm),
the joint drift after the run (deg), the steps whose answer the loop refused (the
fallback applied instead) and the statuses.

    python docs/tools/literature_noise.py [--scenario lit_pa10_circle_rmp]
        [--levels 1e-4,1e-3,1e-2] [--seed 0]

Levels are in the units of each network's field (the rows' units, mm by default, for the
dual networks' row neurons; u's for their bound neurons and for the LVI network).
"""

from __future__ import annotations

import argparse
import math
from collections import Counter

import scenarios
import solvers
from bench.report.sections.literature import LITERATURE_NETWORKS, joint_drift


def run(scenario: str, name: str, settings: dict) -> list[str]:
    """One closed loop; the row of the table."""
    sc = scenarios.load(scenario)
    tr = scenarios.simulate(sc, solvers.make(name, profile="mid", **settings))
    f = tr.frame()
    statuses = Counter(str(s) for s in f["status"])
    return [
        name,
        settings.get("noise", "none"),
        f"{settings.get('noise_level', 0.0):g}",
        f"{f['path_error'].max() * 1e3:.4f}",
        f"{math.degrees(joint_drift(f)):.4f}",
        str(int(f["fallback"].sum())),
        ", ".join(f"{k} {v}" for k, v in statuses.most_common()),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="lit_pa10_circle_rmp")
    ap.add_argument("--levels", default="1e-4,1e-3,1e-2")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    levels = [float(v) for v in a.levels.split(",")]
    head = ["network", "noise", "level", "max path error (mm)", "drift (deg)", "fallbacks"]
    print("| " + " | ".join([*head, "statuses"]) + " |")
    print("|" + "---|" * (len(head) + 1))
    for name in LITERATURE_NETWORKS:
        rows = [run(a.scenario, name, {})]
        for kind in ("constant", "bounded"):
            for level in levels:
                cfg = {"noise": kind, "noise_level": level, "noise_seed": a.seed}
                rows.append(run(a.scenario, name, cfg))
        for r in rows:
            print("| " + " | ".join(r) + " |", flush=True)


if __name__ == "__main__":
    main()
