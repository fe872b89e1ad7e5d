"""Adapter overhead: each adapter's ``solve`` against a bare loop over the same library calls.

    python -m bench.experiments.overhead [--solvers osqp,casadi-,...] [--profile mid]
        [--repeats 5] [--steps 320]
    python -m bench overhead ...              (the same, through the CLI)

For every adapter both loops solve the same sequence of step QPs: the paper's Case (i)
steps (``scenarios.simulate(scenarios.load("case_i"), reference).qps``) when the
``scenarios`` package provides them, else a slowly varying random n = 3 sequence
(``solvers.problems.drifting_sequence``). The bare loop makes the same set-up
and the same per-step library calls with the same settings and warm starts, on inputs
converted to the library's format beforehand (outside the timing); the adapter is timed
around ``Solver.solve(qp)``, so everything it adds (filling buffers from the StepQP,
status mapping, the ``Solution``) counts as overhead. The two are interleaved step by
step (alternating which goes first) so machine noise hits both; the first step (set-up)
is left out; the figure per repeat is the median over steps, the table shows the median
over repeats. Both answers are compared at each step (last column).
"""

from __future__ import annotations

import gc
import os
import platform
import statistics
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import solvers
from bench.arguments import OneLineParser
from bench.errors import SelectionError, UsageError
from solvers import StepQP
from solvers.adapters.base import BareLoop
from solvers.base import clock

TARGET = 0.25  # overhead the adapters aim to stay under


# --------------------------------------------------------------------------- bare loops
# The bare loops live beside the adapters they mirror (solvers.adapters.*); each library
# adapter's class names its loop in ``bare_loop``.
Bare = BareLoop


def bare_for(name: str) -> type[BareLoop]:
    """The bare loop of library adapter ``name``."""
    loop = solvers.solver_class(name).bare_loop
    if loop is None:
        raise SelectionError(
            f"overhead: no bare loop for solver {name!r} (family {solvers.family_of(name)})"
        )
    return loop


# --------------------------------------------------------------------------- measurement
def sequence(source: str, steps: int) -> tuple[list[StepQP], str]:
    """The step QPs to time, and a description of where they came from."""
    if source in ("auto", "scenario"):
        import scenarios

        qps = scenarios.simulate(scenarios.load("case_i"), solvers.make("reference")).qps
        return list(qps[:steps]), f"scenario case_i ({min(steps, len(qps))} of {len(qps)} steps)"
    from solvers.problems import drifting_sequence

    return drifting_sequence(
        0, n=3, m=2, steps=steps
    ), f"drifting_sequence(seed=0, n=3, m=2, steps={steps})"


def measure(name: str, qps: Sequence[StepQP], profile: str, repeats: int) -> dict[str, float]:
    """Median per-step seconds of the bare loop and of the adapter, and the largest
    difference between their answers."""
    bare_cls = bare_for(name)
    bare_reps, adapter_reps, diff = [], [], 0.0
    for r in range(repeats):
        solver = solvers.make(name, profile)
        bare = bare_cls(qps, solver)
        tb, ta = [], []
        gc.collect()
        gc.disable()
        try:
            for k, qp in enumerate(qps):
                if (k + r) % 2 == 0:
                    t0 = clock()
                    xb = bare.step(k)
                    t1 = clock()
                    sol = solver.solve(qp)
                    t2 = clock()
                    tb.append(t1 - t0)
                    ta.append(t2 - t1)
                else:
                    t0 = clock()
                    sol = solver.solve(qp)
                    t1 = clock()
                    xb = bare.step(k)
                    t2 = clock()
                    ta.append(t1 - t0)
                    tb.append(t2 - t1)
                if (xb is None) != (sol.u is None):
                    diff = np.inf
                elif xb is not None:
                    diff = max(diff, float(np.max(np.abs(np.asarray(xb) - sol.u))))
        finally:
            gc.enable()
        bare_reps.append(statistics.median(tb[1:]))
        adapter_reps.append(statistics.median(ta[1:]))
    return {
        "bare": statistics.median(bare_reps),
        "adapter": statistics.median(adapter_reps),
        "diff": diff,
    }


def casadi_call_costs(
    qps: Sequence[StepQP], plugin: str = "qrqp", repeats: int = 5
) -> dict[str, float]:
    """Median seconds per call of one ``casadi.conic`` solve, three ways: keyword call with
    NumPy arrays (CasADi converts each to a DM), keyword call with DMs made beforehand, and
    the buffer API the adapters use. Same QPs, interleaved, no warm start."""
    import casadi as ca

    from solvers.adapters.casadi import build_conic, quiet_options

    n, m = qps[0].n, qps[0].m
    hs = ca.Sparsity.diag(n)
    buf = build_conic(plugin, n, m, {"error_on_fail": False, **quiet_options(plugin)})
    fn = buf.fn
    args = [
        dict(
            h=ca.DM(hs, 2.0 * qp.G),
            g=-2.0 * qp.G * qp.uhat,
            a=np.array(qp.A),
            lba=qp.b,
            uba=qp.b,
            lbx=qp.lb,
            ubx=qp.ub,
        )
        for qp in qps
    ]
    dms = [{k: ca.DM(v) for k, v in a.items()} for a in args]
    flat = [
        dict(
            h=2.0 * qp.G,
            g=-2.0 * qp.G * qp.uhat,
            a=qp.A.T.ravel(),
            lba=qp.b,
            uba=qp.b,
            lbx=qp.lb,
            ubx=qp.ub,
        )
        for qp in qps
    ]

    def buffered_call(data: dict[str, np.ndarray]) -> None:
        for key, v in data.items():
            np.copyto(buf.inp[key], v)
        buf.evaluate()

    ways: dict[str, Callable[[int], Any]] = {
        "numpy keywords": lambda k: fn(**args[k]),
        "DM keywords": lambda k: fn(**dms[k]),
        "buffer": lambda k: buffered_call(flat[k]),
    }
    out = {}
    for way, call in ways.items():
        reps = []
        for _ in range(repeats):
            ts = []
            for k in range(len(qps)):
                t0 = clock()
                call(k)
                ts.append(clock() - t0)
            reps.append(statistics.median(ts))
        out[way] = statistics.median(reps)
    return out


def selected(spec: str | None) -> list[str]:
    """Adapters named by ``spec`` (comma-separated names or prefixes ending in '-'), or all."""
    own = solvers.names(family="library")
    if not spec:
        return own
    out = []
    for item in spec.split(","):
        hits = [n for n in own if n == item or (item.endswith("-") and n.startswith(item))]
        if not hits:
            raise UsageError(
                f"overhead --solvers {spec}: {item!r} matches no adapter; adapters: "
                f"{', '.join(own)}"
            )
        out += [h for h in hits if h not in out]
    return out


def main(argv: list[str] | None = None) -> int:

    ap = OneLineParser(prog="python -m bench overhead", description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--solvers",
        help="comma-separated adapter names, or prefixes such as 'casadi-' (default: all)",
    )
    ap.add_argument(
        "--profile", default="mid", help="tolerance profile for both loops (default mid)"
    )
    ap.add_argument("--repeats", type=int, default=5, help="fresh set-ups per adapter (default 5)")
    ap.add_argument(
        "--steps", type=int, default=320, help="steps of the sequence to use (default 320)"
    )
    ap.add_argument("--source", choices=("auto", "scenario", "drift"), default="auto")
    ap.add_argument(
        "--casadi-calls",
        action="store_true",
        help="instead: time one casadi.conic (qrqp) call with NumPy inputs, DM inputs and the "
        "buffer API",
    )
    args = ap.parse_args(argv)
    if args.repeats < 1 or args.steps < 3:
        ap.error("--repeats must be >= 1 and --steps >= 3")
    warnings.simplefilter(
        "ignore"
    )  # library chatter on inaccurate steps; statuses are compared instead
    names = [] if args.casadi_calls else selected(args.solvers)  # refused before the set-up
    qps, source = sequence(args.source, args.steps)
    if args.casadi_calls:
        print(
            f"# one casadi.conic('qrqp') call per step on {source}; medians. numpy keywords: "
            "CasADi converts"
            " each array to a DM; DM keywords: DMs made beforehand (not timed); buffer: copy into "
            "the bound"
            " arrays + evaluate"
        )
        for way, t in casadi_call_costs(qps, repeats=args.repeats).items():
            print(f"| {way:16s} | {t * 1e6:8.1f} us |")
        return 0
    print(
        f"# adapter overhead: {source}; profile {args.profile}; {args.repeats} repeats; medians "
        "per step"
    )
    print(
        f"# {platform.python_implementation()} {platform.python_version()}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs, {platform.platform()}"
    )
    print(f"# target: overhead <= {TARGET:.0%}")
    print(
        f"| {'solver':20s} | {'bare us':>9s} | {'adapter us':>10s} | {'overhead':>8s} | "
        f"{'+us':>6s} | {'max |du|':>8s} |"
    )
    print(f"|{'-' * 22}|{'-' * 11}|{'-' * 12}|{'-' * 10}|{'-' * 8}|{'-' * 10}|")
    for name in names:
        r = measure(name, qps, args.profile, args.repeats)
        over = r["adapter"] / r["bare"] - 1.0
        print(
            f"| {name:20s} | {r['bare'] * 1e6:9.1f} | {r['adapter'] * 1e6:10.1f} | {over:8.1%} | "
            f"{(r['adapter'] - r['bare']) * 1e6:6.1f} | {r['diff']:8.1e} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
