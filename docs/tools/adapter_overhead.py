"""Call time against native time of the direct adapters, each timed alone, on case_i.

The StepQPs are case_i's reference closed loop (``scenarios.simulate`` with
``reference``; ``--scenario`` for another). Each solver (profile ``--profile``, default
``mid``) solves the whole sequence in order ``--repeats`` times, a fresh instance each
repeat, one solver after another (alone, not interleaved: the figure the adapter's own
Python costs), the garbage collector off while timing. Per solver, over every step but
the first of each repeat (the first sets up):

- ``call``: median ``Solution.call_time`` (StepQP handed over to u and status held: the
  region ``Solver.solve`` times for every solver, the claim check outside it);
- ``native``: median ``bench.results.metrics.native_time`` (the library's own reported time where
  it reports one, else the adapter's ``solve_time``);
- ``overhead``: the median of ``call - native`` per step, the adapter's Python and the
  library's Python binding together.

    OMP_NUM_THREADS=1 python docs/tools/adapter_overhead.py [--repeats 10] [--solvers daqp,piqp]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one thread, before numpy loads a BLAS

import argparse  # noqa: E402
import gc  # noqa: E402
import statistics  # noqa: E402

import scenarios  # noqa: E402
import solvers  # noqa: E402
from bench.results.metrics import native_time  # noqa: E402
from bench.results.rows import info_times  # noqa: E402

DIRECT = ("daqp", "proxqp", "piqp", "clarabel", "quadprog", "highs")


def measure(name: str, profile: str, repeats: int, qps: list[solvers.StepQP]) -> dict[str, float]:
    """Median call, native and call - native seconds of ``name`` (module docstring)."""
    call: list[float] = []
    native: list[float] = []
    for _ in range(repeats):
        solver = solvers.make(name, profile)
        gc.collect()
        gc.disable()
        try:
            for k, qp in enumerate(qps):
                sol = solver.solve(qp)
                if k:
                    call.append(sol.call_time)
                    native.append(native_time(sol.solve_time, info_times(sol.info))[0])
        finally:
            gc.enable()
    return {
        "call": statistics.median(call),
        "native": statistics.median(native),
        "overhead": statistics.median(c - n for c, n in zip(call, native)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10, help="passes over the sequence")
    parser.add_argument("--profile", default="mid", help="tolerance profile (default mid)")
    parser.add_argument("--solvers", default=",".join(DIRECT), help="comma-separated names")
    parser.add_argument("--scenario", default="case_i", help="scenario (default case_i)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: must be at least 1, got {args.repeats}")
    names = [n for n in args.solvers.split(",") if n]
    missing = [n for n in names if n not in solvers.available()]
    if missing:
        parser.error(f"--solvers: not available here: {', '.join(missing)}")
    qps = list(scenarios.simulate(scenarios.load(args.scenario), solvers.make("reference")).qps)
    print(
        f"{args.scenario}, {len(qps) - 1} timed steps x {args.repeats} repeats, profile "
        f"{args.profile}, each solver alone; medians in microseconds"
    )
    print("| solver | call | native | call - native |")
    print("|---|---:|---:|---:|")
    for name in names:
        r = measure(name, args.profile, args.repeats, qps)
        print(
            f"| {name} | {1e6 * r['call']:.2f} | {1e6 * r['native']:.2f} | "
            f"{1e6 * r['overhead']:.2f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
