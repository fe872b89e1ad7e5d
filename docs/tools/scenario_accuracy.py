"""Library solvers' accuracy on the shipped scenarios' own steps (docs/SOLVERS.md).

The problem set of ``tests.solvers.accuracy_table`` is random; this measures the per-step
QPs of ``case_i`` and ``case_ii`` (replayed with ``reference`` in the loop, as in
``bench.experiments.work_precision``), every ``--every``-th step, through one solver instance per
scenario in order (warm-started as in a control loop). Per solver and scenario: the worst
max|u - u_ref| over the steps it solved, and how many it did not solve.

``--row-unit-m`` multiplies A and b by 1e-3 first, i.e. writes the equality rows in metres
as before commit ff049e2 (same solutions), to compare the two scalings in one run.

Run (from the repository root):
    python -m docs.tools.scenario_accuracy [--profile mid] [--every 1] [--row-unit-m]
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import scenarios
import solvers
from solvers import StepQP
from tests.solvers.solver_table import covered


def steps(case: str, every: int, scale: float) -> list[tuple[StepQP, np.ndarray]]:
    """(QP, reference u) for every ``every``-th step of ``case``, rows multiplied by ``scale``."""
    qps = scenarios.simulate(scenarios.load(case), solvers.make("reference")).qps[::every]
    out = []
    for qp in qps:
        q = StepQP(G=qp.G, uhat=qp.uhat, A=qp.A * scale, b=qp.b * scale, lb=qp.lb, ub=qp.ub)
        out.append((q, solvers.solve(q, "reference").u))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="mid")
    ap.add_argument("--every", type=int, default=1, help="use every k-th step (default 1: all)")
    ap.add_argument(
        "--row-unit-m", action="store_true", help="equality rows in metres (before ff049e2)"
    )
    args = ap.parse_args(argv)
    if args.every < 1:
        ap.error(f"--every must be >= 1, got {args.every}")
    warnings.simplefilter("ignore")
    scale = 1e-3 if args.row_unit_m else 1.0
    cases = {c: steps(c, args.every, scale) for c in ("case_i", "case_ii")}
    a = [float(np.abs(qp.A).max()) for run in cases.values() for qp, _ in run]
    print(
        f"profile {args.profile}, every {args.every} step(s), rows in "
        f"{'m' if args.row_unit_m else 'mm'} "
        f"(max |A_ij| per step {min(a):.2g} to {max(a):.2g})\n"
    )
    print("| solver | " + " | ".join(f"{c} max err | {c} unsolved" for c in cases) + " |")
    print("|---" * (1 + 2 * len(cases)) + "|")
    for name in covered():
        cells = []
        for run in cases.values():
            s = solvers.make(name, args.profile)
            worst, unsolved = 0.0, 0
            for qp, ref in run:
                sol = s.solve(qp)
                if sol.ok:
                    worst = max(worst, float(np.max(np.abs(sol.u - ref))))
                else:
                    unsolved += 1
            cells += [f"{worst:.1e}", f"{unsolved}/{len(run)}" if unsolved else "-"]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
