"""The cost of scenario generation, per validity rule (scenarios/generate.py).

For each n, generates seeds 0..S-1 of a family and prints the candidates drawn, how many
each rule checked and rejected, and the time each rule took per check; "geometric" sums
the workspace rule (which includes loading the candidate's text) and the three obstacle
rules, i.e. everything but the free twin's closed loop.

    PYTHONPATH=. python docs/tools/generation_cost.py [FAMILY] [SEEDS] [N,N,...]
"""

from __future__ import annotations

import sys
import time
from collections import Counter

import scenarios
from scenarios.generate import RULES


def main(family: str = "scale", seeds: int = 20, ns: tuple[int, ...] = (3, 5, 7, 10)) -> None:
    print(f"family {family}, seeds 0-{seeds - 1}")
    print("n  candidates  rejected-by-rule  s/candidate(workspace)  s/check(twin)  geometric/s")
    for n in ns:
        secs: Counter = Counter()
        rejected: Counter = Counter()
        cands = twins = 0
        t0 = time.perf_counter()
        for seed in range(seeds):
            g = scenarios.generation(family, seed, n=n)
            cands += g.candidate + 1
            rejected.update(g.rejected)
            twins += g.candidate + 1 - g.rejected["workspace"]
            secs.update(g.rule_seconds)
        wall = time.perf_counter() - t0
        geometric = sum(secs[r] for r in RULES if r != "free_twin_tracks")
        obstacle = secs["start_clear"] + secs["path_clear"] + secs["difficulty"]
        print(
            f"{n:<3d}{cands:>10d}  {dict(rejected)!s:<40s}  {secs['workspace'] / cands:.2e}  "
            f"{secs['free_twin_tracks'] / max(twins, 1):.2e}  {cands / geometric:.0f}  "
            f"(wall {wall:.1f} s; obstacle rules {obstacle:.3f} s)"
        )


if __name__ == "__main__":
    a = sys.argv[1:]
    main(
        a[0] if a else "scale",
        int(a[1]) if len(a) > 1 else 20,
        tuple(int(x) for x in a[2].split(",")) if len(a) > 2 else (3, 5, 7, 10),
    )
