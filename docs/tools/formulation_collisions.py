"""Collisions of the exact reference's closed loops under formulation variants, judged.

For each generated scenario ``FAMILY`` seed in ``FIRST..LAST`` and each variant: the
judge's collision steps (``bench.results.judge.closed_loop_figures``: at every step and between
steps), the least swept clearance and the largest path error; then one line per variant
with the scenarios colliding, the collision steps, the least clearance and the path
error p50 / max (mm). The tables of docs/MODEL.md ("A weighting that avoids").

    PYTHONPATH=. python docs/tools/formulation_collisions.py pa10 0 9 \\
        fuzzy_weighting fuzzy_weighting+yield velocity_damper+soft
"""

from __future__ import annotations

import statistics
import sys

import scenarios
import solvers
from bench.results.judge import closed_loop_figures


def run(family: str, seed: int, variant: str) -> tuple[int, float, float]:
    """(collision steps, least swept clearance mm, largest path error mm) of one loop."""
    sc = scenarios.with_formulation(scenarios.generate(family, seed), variant)
    tr = scenarios.simulate(sc, solvers.make("reference"))
    f = closed_loop_figures(tr)
    assert f is not None
    return (
        int(f["collisions"]),
        f["min_clearance_swept"] * 1e3,
        tr.summary()["max_path_error"] * 1e3,
    )


def main(argv: list[str]) -> None:
    family, first, last, *variants = argv
    for v in variants:
        rows = [run(family, s, v) for s in range(int(first), int(last) + 1)]
        for s, (c, clear, err) in zip(range(int(first), int(last) + 1), rows):
            print(f"{family} {s} {v}: collisions {c}, clearance {clear:.1f} mm, error {err:.2f} mm")
        errs = [e for _, _, e in rows]
        print(
            f"{family} {first}-{last} {v}: colliding {sum(c > 0 for c, _, _ in rows)} / "
            f"{len(rows)}, collision steps {sum(c for c, _, _ in rows)}, least clearance "
            f"{min(cl for _, cl, _ in rows):.1f} mm, path error p50 "
            f"{statistics.median(errs):.2f} / max {max(errs):.2f} mm"
        )


if __name__ == "__main__":
    main(sys.argv[1:])
