"""Per-call time of the direct adapters beside ``osqp`` and ``casadi-daqp``, on the paper
case's control sequence (``solvers.problems.control_sequence(0)``), one thread.

For each solver one instance is made (profile ``--profile``, default ``mid``) and fed the
sequence in order, ``--repeats`` times (a fresh instance each repeat). The solvers are
interleaved step by step (at step k every solver solves step k before any solves k + 1,
in an order rotated each step), so a change of machine load falls on all of them alike;
the garbage collector is off while timing. Two figures per solver, the median over every
step but the first of each repeat (the first sets up):

- ``call``: ``Solution.call_time``, the benchmark's call time (the same region for every
  solver: StepQP in to u and status out, the claim check excluded);
- ``native``: ``bench.results.metrics.native_time`` (the library's own reported solve time where
  it reports one, else the compiled call), with its source;
- ``outer``: the whole ``solver.solve(qp)`` wall time around it (the claim check included).

    OMP_NUM_THREADS=1 python docs/tools/direct_adapters_timing.py [--repeats 20]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one thread, before numpy loads a BLAS

import argparse  # noqa: E402
import gc  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import solvers  # noqa: E402
from bench.results.metrics import native_time  # noqa: E402
from bench.results.rows import info_times  # noqa: E402
from solvers.problems import control_sequence  # noqa: E402

SOLVERS = (
    "osqp",
    "casadi-daqp",
    "casadi-qrqp",
    "qpsolvers-daqp",
    "daqp",
    "proxqp",
    "piqp",
    "clarabel",
    "quadprog",
    "highs",
    "projection-network",
)


def sequence(scenario: str | None) -> list[solvers.StepQP]:
    """The QPs timed: ``control_sequence(0)``, or a scenario's reference closed loop."""
    if scenario is None:
        return list(control_sequence(0))
    import scenarios

    return scenarios.simulate(scenarios.load(scenario), solvers.make("reference")).qps


def measure(
    names: list[str], profile: str, repeats: int, seq: list[solvers.StepQP]
) -> dict[str, dict[str, Any]]:
    """Median call, native and outer seconds per solver, and the native time's source
    (module docstring)."""
    times: dict[str, dict[str, list[float]]] = {
        n: {"call": [], "native": [], "outer": []} for n in names
    }
    source: dict[str, str] = {}
    for _ in range(repeats):
        made = {n: solvers.make(n, profile) for n in names}
        gc.collect()
        gc.disable()
        try:
            for k, qp in enumerate(seq):
                order = names[k % len(names) :] + names[: k % len(names)]
                for n in order:
                    t0 = time.perf_counter()
                    sol = made[n].solve(qp)
                    dt = time.perf_counter() - t0
                    if k == 0:
                        continue  # set-up step
                    native, source[n] = native_time(sol.solve_time, info_times(sol.info))
                    times[n]["call"].append(sol.call_time)
                    times[n]["native"].append(native)
                    times[n]["outer"].append(dt)
        finally:
            gc.enable()
    return {
        n: {**{k: statistics.median(v) for k, v in times[n].items()}, "source": source[n]}
        for n in names
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20, help="passes over the sequence")
    parser.add_argument("--profile", default="mid", help="tolerance profile (default mid)")
    parser.add_argument("--solvers", default=",".join(SOLVERS), help="comma-separated solver names")
    parser.add_argument(
        "--scenario", default=None, help="time this scenario's reference closed loop instead"
    )
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: must be at least 1, got {args.repeats}")
    names = [n for n in args.solvers.split(",") if n]
    missing = [n for n in names if n not in solvers.available()]
    if missing:
        parser.error(f"--solvers: not available here: {', '.join(missing)}")
    seq = sequence(args.scenario)
    print(
        f"{args.scenario or 'control_sequence(0)'}, {len(seq) - 1} timed steps x "
        f"{args.repeats} repeats, "
        f"profile {args.profile}, medians in microseconds"
    )
    print("| solver | call (us) | native (us) | native is | outer (us) |")
    print("|---|---:|---:|---|---:|")
    for n, r in measure(names, args.profile, args.repeats, seq).items():
        us = {k: f"{1e6 * r[k]:.2f}" for k in ("call", "native", "outer")}
        print(f"| {n} | {us['call']} | {us['native']} | {r['source']} | {us['outer']} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
