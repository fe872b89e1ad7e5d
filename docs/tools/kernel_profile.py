"""Where the projection network's compiled step spends its time, against DAQP's own C time.

Cases: the paper suite (case_i, case_i_free, case_ii, case_ii_free; n = 3), the scale
family at n = 7 (seed 0) and the spatial arm panda_line (n = 7); each its reference closed
loop's StepQPs (``scenarios.simulate`` with ``reference``), timed warm (along the
sequence, as the adapter runs it) and cold (every step from lam = 0, no re-fit).

Method (one thread, the garbage collector off while timing):

1. The network: the ``projection-network`` adapter (profile ``--profile``) is run over the
   sequence; a wrapper around ``projection_kernel.solve_packed`` records, per step, the
   packed problem and a copy of the kernel's state array as the adapter handed it over
   (settings, warm-start flags and the previous answer already written: the warm-start
   choice is part of what is timed). Cold: the same copies with ``S_COLD = 1``, ``prime``
   off and ``dt`` the profile's first step.
2. Each recorded call is replayed on fresh copies of its state with its step cap
   (``max_steps``) forced to 0, 1, 2, 4 and the profile's own cap; every replay is timed
   ``--repeats`` times with ``perf_counter`` (the median kept) and gives (steps evaluated,
   seconds). The least-squares line ``time = a + b * steps`` over every replay of a case is
   the fixed cost ``a`` (the call's dispatch, the output-layer and metric set-up, the
   Cholesky factor of M, the warm-start re-fit, the first convergence check) and the cost
   per step ``b``; ``a`` is also given directly as the median time with the cap at 0.
   ``dispatch`` is a compiled function taking the same two arrays and doing nothing: the
   Python-to-numba floor inside ``a``.
3. ``steps`` is the network's evaluated steps at its own cap (median over the case), the
   kernel's time the median of the uncapped replays.
4. Flops per step are counted by hand from ``projection_kernel``'s loops (one multiply-add
   = 2 flops): a linearly implicit trial step forms ``M + h S_F`` (2 m^2), its Cholesky
   factor and two triangular solves (m^3 / 3 + 2 m^2), the output layer ``A^T lam`` and
   ``A u - b`` (4 m n) with the clip and dual value (~5 n + 3 m), and the accepted state's
   predicted change in u (2 m^2 + 2 m n); a step that changes the free set adds ``S_F``
   (3 n m (m + 1) / 2) and a factor (m^3 / 3), not counted. The fixed cost's flops are not
   counted.
5. DAQP: ``daqp.Model`` set up on the first step and updated per step (warm: its working
   set kept), or set up anew per step (cold); its own ``info`` gives the iterations and
   ``setup_time + solve_time`` (its C time; warm, the update's refresh is in setup_time).

The ratio is the network's uncapped kernel time over DAQP's C time (goal: within 2x).
Timings from a loaded machine move by tens of percent: rerun alone for figures.

    OMP_NUM_THREADS=1 python docs/tools/kernel_profile.py [--repeats 15] [--cases case_i,...]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import daqp  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

import scenarios  # noqa: E402
import solvers  # noqa: E402
from solvers.adapters.daqp import _data, _sense  # noqa: E402
from solvers.networks import projection_kernel as K  # noqa: E402

CASES = ("case_i", "case_i_free", "case_ii", "case_ii_free", "scale-7", "panda_line")
CAPS = (0, 1, 2, 4)
_CAP = K.FIELD["max_steps"]
_DT = K.FIELD["dt"]
_PRIME = K.FIELD["prime"]


@njit(cache=True)
def _nothing(q: np.ndarray, state: np.ndarray) -> tuple[int, int]:  # pragma: no cover
    return 0, 0


def steps_of(case: str) -> list[solvers.StepQP]:
    """The case's reference closed-loop StepQPs (``scale-7``: family scale, seed 0, n 7)."""
    sc = scenarios.generate("scale", 0, n=7) if case == "scale-7" else scenarios.load(case)
    return list(scenarios.simulate(sc, solvers.make("reference")).qps)


def record(qps: list[solvers.StepQP], profile: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """(packed problem, state copy as handed over) of every kernel call of the adapter."""
    calls: list[tuple[np.ndarray, np.ndarray]] = []
    real = K.solve_packed

    def spy(q: np.ndarray, state: np.ndarray) -> Any:
        calls.append((q, state.copy()))
        return real(q, state)

    net = solvers.make("projection-network", profile)
    net.solve(qps[0])  # compiles; this step's call is dropped below
    net.reset()
    calls.clear()
    K.solve_packed = spy
    try:
        for qp in qps:
            net.solve(qp)
    finally:
        K.solve_packed = real
    return calls


def _timed(fn: Any, q: np.ndarray, state: np.ndarray, repeats: int) -> tuple[float, int]:
    """Median seconds of ``fn(q, copy of state)`` and the steps it evaluated."""
    times, steps = [], 0
    for _ in range(repeats):
        st = state.copy()
        t0 = time.perf_counter()
        _, steps = fn(q, st)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), int(steps)


def network(calls: list[tuple[np.ndarray, np.ndarray]], cold: bool, repeats: int, dt0: float):
    """Per-case figures of the network (module docstring, 2-4)."""
    pts: list[tuple[int, float]] = []
    fixed, full, steps, disp = [], [], [], []
    for q, st0 in calls:
        st = st0.copy()
        if cold:
            st[K.S_COLD], st[_PRIME], st[_DT] = 1.0, 0.0, dt0
        own = int(st[_CAP])
        for cap in (*CAPS, own):
            st[_CAP] = cap
            t, s = _timed(K.solve_packed, q, st, repeats)
            pts.append((s, t))
            if cap == 0:
                fixed.append(t)
            if cap == own:
                full.append(t)
                steps.append(s)
        st[_CAP] = own
        disp.append(_timed(_nothing, q, st, repeats)[0])
    x = np.array([p[0] for p in pts], dtype=float)
    y = np.array([p[1] for p in pts])
    b, a = np.polyfit(x, y, 1)
    return {
        "steps": statistics.median(steps),
        "a": a,
        "b": b,
        "cap0": statistics.median(fixed),
        "time": statistics.median(full),
        "dispatch": statistics.median(disp),
    }


def daqp_native(qps: list[solvers.StepQP], cold: bool) -> dict[str, float]:
    """DAQP's median iterations and C time (setup + solve, s) along the sequence."""
    its, times = [], []
    model = None
    for qp in qps:
        d = _data(qp)
        if cold or model is None:
            model = daqp.Model()
            model.setup(d["H"], d["f"], d["A"], d["bupper"], d["blower"], _sense(qp.n, qp.m, qp.p))
        else:
            model.update(H=d["H"], f=d["f"], A=d["A"], bupper=d["bupper"], blower=d["blower"])
        _, _, flag, info = model.solve()
        its.append(info["iterations"])
        times.append(info["setup_time"] + info["solve_time"])
        if flag < 0:
            model = None
    return {"iterations": statistics.median(its), "time": statistics.median(times)}


def flops_per_step(n: int, m: int) -> int:
    """Flops of one network step (module docstring, 4)."""
    return 2 * m * m + m**3 // 3 + 2 * m * m + 4 * m * n + 5 * n + 3 * m + 2 * m * m + 2 * m * n


def conclusion(rows: list[dict[str, Any]]) -> str:
    """Which part of the network's time would close the gap to 2x DAQP."""
    lines = []
    for r in rows:
        if r["ratio"] <= 2.0:
            lines.append(f"- {r['case']} {r['mode']}: within 2x ({r['ratio']:.1f}x).")
            continue
        goal = 2.0 * r["daqp"]
        step_part = r["b"] * r["steps"]
        what = []
        if r["dispatch"] > goal:
            what.append(
                f"numba's dispatch of the call alone ({1e6 * r['dispatch']:.2f} us) "
                "exceeds the goal: only a call without it (a C entry, a batch) closes it"
            )
        elif r["a"] > goal:
            what.append(
                f"the fixed cost alone ({1e6 * r['a']:.2f} us, dispatch "
                f"{1e6 * r['dispatch']:.2f} us of it) exceeds the goal"
            )
        if step_part > r["a"]:  # of the kernel's time, the steps outweigh the fixed cost
            what.append(
                f"the steps ({r['steps']:.0f} x {1e6 * r['b']:.2f} us) outweigh the fixed "
                "cost: fewer steps (a better first step size or warm start) or a cheaper step"
            )
        else:
            what.append(
                f"the fixed cost outweighs the steps ({r['steps']:.0f} x "
                f"{1e6 * r['b']:.2f} us): set-up, M's factor and the warm-start re-fit"
            )
        lines.append(
            f"- {r['case']} {r['mode']}: {r['ratio']:.1f}x, goal "
            f"{1e6 * goal:.2f} us; " + "; ".join(what) + "."
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timings per replay")
    parser.add_argument("--profile", default="mid", help="tolerance profile (default mid)")
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated cases")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: must be at least 1, got {args.repeats}")
    cases = [c for c in args.cases.split(",") if c]
    bad = [c for c in cases if c not in CASES]
    if bad:
        parser.error(f"--cases: unknown {', '.join(bad)}; known: {', '.join(CASES)}")
    dt0 = float(solvers.make("projection-network", args.profile).cfg["dt"])
    rows = []
    for case in cases:
        qps = steps_of(case)
        calls = record(qps, args.profile)
        n, m = qps[0].n, qps[0].m
        for cold in (False, True):
            gc.collect()
            gc.disable()
            try:
                net = network(calls, cold, args.repeats, dt0)
                dq = daqp_native(qps, cold)
            finally:
                gc.enable()
            rows.append(
                {
                    "case": case,
                    "mode": "cold" if cold else "warm",
                    "n": n,
                    "m": m,
                    **net,
                    "daqp": dq["time"],
                    "daqp_it": dq["iterations"],
                    "ratio": net["time"] / dq["time"],
                }
            )
    us = 1e6
    print(f"profile {args.profile}, {args.repeats} timings per replay, medians; times in us")
    print(
        "| case | mode | n, m | net steps | net kernel | fixed a | cap 0 | dispatch "
        "| per step b | flops/step | DAQP it | DAQP C | net/DAQP |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['case']} | {r['mode']} | {r['n']}, {r['m']} | {r['steps']:.0f} | "
            f"{us * r['time']:.2f} | {us * r['a']:.2f} | {us * r['cap0']:.2f} | "
            f"{us * r['dispatch']:.2f} | {us * r['b']:.3f} | {flops_per_step(r['n'], r['m'])} | "
            f"{r['daqp_it']:.0f} | {us * r['daqp']:.2f} | {r['ratio']:.1f}x |"
        )
    print()
    print(conclusion(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
