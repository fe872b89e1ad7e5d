"""Print each covered solver's worst error against ``reference`` on the shared problem set.

    python -m tests.solvers.accuracy_table [--seed 0] [--profiles mid,high]

One Markdown table: solver, then per profile the worst max|u - u_ref| over the feasible
problems it solved (the problem set, and ``control_sequence`` through one solver), the
feasible problems it did not solve (status), and whether every
infeasible problem came back without a vector. Source of the figures in
``tests/solvers/solver_table.py`` and ``docs/SOLVERS.md``.
"""

from __future__ import annotations

import argparse
import warnings
from functools import lru_cache

import numpy as np

import solvers
from solvers import StepQP
from solvers.problems import control_sequence, feasible_problems, infeasible_problems
from tests.solvers.solver_table import covered


@lru_cache(maxsize=None)
def _runs(seed: int) -> list[list[tuple[str, StepQP, np.ndarray | None]]]:
    """Runs of (name, problem, reference u or None if infeasible): one run per problem of
    the set, then the control sequence as one run."""
    runs = [[(pname, qp)] for pname, qp in feasible_problems(seed)]
    runs.append([(f"step_{k}", qp) for k, qp in enumerate(control_sequence(seed))])
    return [[(p, qp, solvers.solve(qp, "reference").u) for p, qp in run] for run in runs]


def measure(name: str, profile: str, seed: int = 0) -> tuple[float, list[str], list[str]]:
    """(worst error over the solved feasible problems, the unsolved ones as
    'problem:status', the infeasible ones wrongly returned with a vector).

    Problems: ``feasible_problems(seed)``, each with a fresh solver, then
    ``control_sequence(seed)`` through one solver, warm-started as in a control loop
    (its infeasible step counts as an infeasible problem)."""
    worst, unsolved, wrong = 0.0, [], []
    for run in _runs(seed):
        solver = solvers.make(name, profile)
        for pname, qp, ref in run:
            sol = solver.solve(qp)
            if ref is None:
                if sol.ok:
                    wrong.append(pname)
            elif sol.ok:
                worst = max(worst, float(np.max(np.abs(sol.u - ref))))
            else:
                unsolved.append(f"{pname}:{sol.status.value}")
    for pname, qp in infeasible_problems(seed):
        if solvers.make(name, profile).solve(qp).ok:
            wrong.append(pname)
    return worst, unsolved, wrong


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--profiles", default="mid,high")
    args = ap.parse_args(argv)
    profs = args.profiles.split(",")
    warnings.simplefilter("ignore")
    print(
        "| solver | "
        + " | ".join(f"{p} max err | {p} unsolved" for p in profs)
        + " | infeasible ok |"
    )
    print("|---" * (1 + 2 * len(profs)) + "|---|")
    for name in covered():
        cells, all_wrong = [], set()
        for p in profs:
            worst, unsolved, wrong = measure(name, p, args.seed)
            shown = ", ".join(unsolved[:3]) + (
                f" and {len(unsolved) - 3} more" if len(unsolved) > 3 else ""
            )
            cells += [f"{worst:.1e}", shown or "-"]
            all_wrong.update(wrong)
        print(
            f"| {name} | "
            + " | ".join(cells)
            + f" | {'yes' if not all_wrong else 'NO: ' + ', '.join(sorted(all_wrong))} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
