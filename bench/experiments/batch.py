"""Batch mode: ``python -m bench batch`` (or ``python -m bench.experiments.batch``).

K episodes of one family are advanced in lockstep and each control step's K QPs are solved
in one call: the network by its compiled ``solve_batch`` (one numba call parallel across
the K problems), each per-call solver by ``Solver.solve_batch``'s plain loop over
``solve`` (the baseline), and the network by that same loop too. Throughput = QPs solved
over the wall time of the calls, per solver and mode (``MODES``), for every K and n of the
settings. The network's batched call is timed three ways: as a user of its arrays pays it
(``batched``: the call and reading ``u`` and ``status``, the claim decision included, no
``Solution`` built), with every one of its K Solutions read (``materialised``), and its
compiled part alone (``core``: ``run_batch``); a looping solver's whole calls
(``loop``: every ``Solution`` and its claim check). The baseline is the best per-call
solver of the same run. A benchmark, not a test.

The arena (``arena`` in the settings) puts the strongest batched baselines beside it: the
``daqp`` adapter's compiled loop over DAQP's C API (``compiled``, on 1 and ``threads``
threads), CasADi's ``Function.map(K, "thread", threads)`` over casadi-daqp's and
casadi-qrqp's conic (``map``), proxsuite's ``solve_in_parallel`` (``parallel``;
``batch_contenders``); one left out (not installed, no such feature) is named with the
reason in summary.md and meta.json. Two workloads (``WORKLOADS``): the lockstep episodes,
and the same QPs shuffled across slots and steps (``cold``: independent QPs). Every row
records its threads and the threading layer / wait policy of the run (``wait_policy``),
and the library's own time per QP where it reports one (``native_us_per_qp``; the
network's: its compiled call). The summary states the two goals (``goals``: the network's
compiled step within 2x of DAQP's own C time per step; its batch at least the daqp
compiled loop's QPs/s at K = 4096, n = 7 on ``threads`` threads) and whether this run's
figures meet them. The shipped settings take a few minutes on 2 cores; ``--quick``
(``QUICK``) about a minute.

Episodes: seeds 0 .. S-1 of the family at each n, each the reference's closed loop
(``scenarios.simulate``), replayed, so every solver gets the same QPs; a batch's episode e
plays seed e mod S, its first ``steps`` control steps. The network warm-starts slot e
from its own previous step (as a controller per episode would); a looping solver carries
its warm start from one QP of the call to the next, as its ``solve_batch`` does. Each
answer is held against the reference's (``ok``: optimal and max |u - u_ref| within the
profile's tolerance).

Settings: ``bench/experiments/batch.toml`` (validated; ``--settings FILE`` for another),
any key replaced by its option. Output (``--out``, created): ``throughput.csv`` (one row
per workload, n, K, solver, mode, threads; columns ``COLUMNS``, docs/NETWORKS.md section
7), ``summary.md`` (the tables printed, the goals) and ``meta.json`` (settings, host,
threads, wait policy, contenders left out, versions). Written into a
results folder's ``batch/`` (``--out RESULTS/batch``), ``bench report RESULTS`` adds its
section (``bench.report.sections.batch``).
"""

from __future__ import annotations

import gc
import json
import math
import sys
import time
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

import solvers
from bench.arguments import OneLineParser
from bench.errors import DataFileError, OptionError, SelectionError
from solvers import Solver, StepQP
from solvers.batch import BatchSolutions

#: the shipped settings file
SETTINGS_FILE = Path(__file__).with_name("batch.toml")
#: the columns of throughput.csv, in order
COLUMNS = (
    "n",
    "k",
    "solver",
    "mode",
    "steps",
    "qps",
    "seconds",
    "qps_per_s",
    "us_per_qp",
    "ok_share",
    "threads",
    "workload",
    "native_us_per_qp",
    "wait_policy",
)
#: the two workloads: K episodes in lockstep (slot k's QP follows its last), and the same
#: QPs shuffled across slots and steps (independent QPs: no slot's QP follows its last,
#: so a warm start starts from an unrelated problem)
WORKLOADS = ("lockstep", "cold")
#: the batched forms the arena measures, by solver name (``arena`` in batch.toml): the
#: daqp adapter's compiled batch, CasADi's map over a conic, proxsuite's parallel solve
ARENA = {"daqp": "compiled", "casadi-daqp": "map", "casadi-qrqp": "map", "proxqp": "parallel"}
#: the largest K and steps accepted (memory: K x steps QPs are held at once)
MAX_K, MAX_STEPS, MAX_SEEDS = 65_536, 10_000, 4096


@dataclass(frozen=True)
class BatchSettings:
    """The batch benchmark's settings (``batch.toml``; key meanings there)."""

    family: str
    n: tuple[int, ...]
    k: tuple[int, ...]
    seeds: int
    steps: int
    network: str
    baselines: tuple[str, ...]
    profile: str
    repeats: int
    workloads: tuple[str, ...]
    arena: tuple[str, ...]
    threads: int
    loop_k_max: int


def _ints(src: str, key: str, v: Any, lo: int, hi: int) -> tuple[int, ...]:
    items = v if isinstance(v, list) else [v]
    if not items or not all(
        isinstance(x, int) and not isinstance(x, bool) and lo <= x <= hi for x in items
    ):
        raise DataFileError.bad_key(src, key, v, f"integers in [{lo}, {hi}]")
    return tuple(items)


def load_settings(path: Path = SETTINGS_FILE, **over: Any) -> BatchSettings:
    """Read and validate a settings file; ``over`` replaces keys (None: keep the file's).

    Raises
    ------
    ValueError
        Naming the file, the key and the value, for a missing, unknown or bad key, an
        unknown family, solver or profile.
    """
    src = str(path)
    try:
        raw = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise DataFileError(f"{src}: cannot read the settings ({exc})") from None
    raw.update({k: v for k, v in over.items() if v is not None})
    fields = set(BatchSettings.__dataclass_fields__)
    unknown = sorted(set(raw) - fields)
    missing = sorted(fields - set(raw))
    if unknown or missing:
        raise DataFileError(f"{src}: unknown key(s) {unknown}, missing key(s) {missing}")
    import scenarios

    if raw["family"] not in scenarios.families():
        raise DataFileError.bad_key(src, "family", raw["family"], f"one of {scenarios.families()}")
    available = set(solvers.available())
    names = raw["baselines"] if isinstance(raw["baselines"], list) else [raw["baselines"]]
    for key, vals in (("network", [raw["network"]]), ("baselines", names)):
        bad = [v for v in vals if v not in available]
        if bad or not vals:
            raise DataFileError(f"{src}: key {key!r}: solver(s) {bad or vals} not available here")
    from solvers.profiles import profiles

    if raw["profile"] not in profiles():
        raise DataFileError.bad_key(src, "profile", raw["profile"], f"one of {sorted(profiles())}")
    workloads = _names(src, "workloads", raw["workloads"], WORKLOADS)
    arena = _names(src, "arena", raw["arena"], tuple(ARENA))
    return BatchSettings(
        family=raw["family"],
        n=_ints(src, "n", raw["n"], 2, 20),
        k=_ints(src, "k", raw["k"], 1, MAX_K),
        seeds=_ints(src, "seeds", raw["seeds"], 1, MAX_SEEDS)[0],
        steps=_ints(src, "steps", raw["steps"], 2, MAX_STEPS)[0],
        network=raw["network"],
        baselines=tuple(names),
        profile=raw["profile"],
        repeats=_ints(src, "repeats", raw["repeats"], 1, 100)[0],
        workloads=workloads,
        arena=arena,
        threads=_ints(src, "threads", raw["threads"], 1, 64)[0],
        loop_k_max=_ints(src, "loop_k_max", raw["loop_k_max"], 1, MAX_K)[0],
    )


def _names(src: str, key: str, v: Any, valid: tuple[str, ...]) -> tuple[str, ...]:
    items = v if isinstance(v, list) else [v]
    bad = [x for x in items if x not in valid]
    if bad or (key == "workloads" and not items):
        raise DataFileError.bad_key(src, key, v, f"among {list(valid)}")
    return tuple(items)


def episodes(
    family: str, n: int, seeds: int, steps: int
) -> tuple[list[list[StepQP]], list[list[np.ndarray | None]]]:
    """The QPs and the reference's answers of the first ``steps`` control steps of seeds
    0 .. seeds-1 of ``family`` at ``n`` joints (the reference's closed loop, replayed);
    ``steps`` is cut to the shortest episode's length."""
    import scenarios

    qps: list[list[StepQP]] = []
    refs: list[list[np.ndarray | None]] = []
    for seed in range(seeds):
        tr = scenarios.simulate(scenarios.generate(family, seed, n=n), solvers.make("reference"))
        qps.append(tr.qps)
        refs.append([s.u for s in tr.solutions])
    steps = min([steps] + [len(q) for q in qps])
    if steps < 2:
        raise OptionError(f"batch: {family} at n = {n} gives {steps} step(s); need 2 or more")
    return [q[:steps] for q in qps], [r[:steps] for r in refs]


def ok_count(sols: Sequence[Any], refs: Sequence[np.ndarray | None], tol: float) -> int:
    """How many answers (objects with ``status`` and ``u``: Solutions) are ``optimal``
    with max |u - u_ref| within ``tol`` of the reference's answer (None: it has none)."""
    return sum(
        1
        for s, r in zip(sols, refs)
        if s.status is solvers.Status.OPTIMAL
        and s.u is not None
        and r is not None
        and float(np.max(np.abs(s.u - r))) <= tol
    )


def ok_count_arrays(batch: BatchSolutions, refs: Sequence[np.ndarray | None], tol: float) -> int:
    """``ok_count`` from a batch's arrays (``status``, ``u``), no Solution read: the same
    rule; a NaN row (no solution) or a missing reference is never within ``tol``."""
    u = batch.u
    have = np.array([r is not None for r in refs], dtype=bool)
    nan = np.full(u.shape[1], np.nan)
    ref = np.array([nan if r is None else r for r in refs]).reshape(u.shape)
    with np.errstate(invalid="ignore"):
        err = np.max(np.abs(u - ref), axis=1, initial=0.0)
    optimal = batch.mask(solvers.Status.OPTIMAL)
    return int(np.count_nonzero(optimal & have & (err <= tol)))


#: what each mode times (docs/NETWORKS.md section 7 and the report say the same)
MODES = {
    "batched": "solve_batch, then its arrays u, status and the optimal mask read (no "
    "Solution built)",
    "materialised": "solve_batch, then every one of its K Solutions read",
    "core": "run_batch alone: the network's compiled part (stacking, the parallel kernel "
    "with the claim residuals; arrays out, no claim decision, no Solution)",
    "loop": "Solver.solve_batch: the plain loop over solve (K whole calls, every Solution)",
    "compiled": "the daqp adapter's solve_batch: one compiled loop over DAQP's C function "
    "daqp_quadprog (solvers/adapters/daqp_compiled.py), warm-started per slot, its arrays "
    "read as in batched",
    "map": "CasADi's Function.map(K, 'thread', T) over the adapter's conic: its buffers "
    "filled from the K problems, one evaluation, x read (no per-problem status: an answer "
    "is judged by its distance to the reference alone)",
    "parallel": "proxsuite's proxqp.dense.solve_in_parallel over a BatchQP of K QPs with "
    "the adapter's settings (init, then update per slot; bounds as rows), x read",
}


class Plan(NamedTuple):
    """One measured entry of the arena: a solver, how it is called, on how many threads."""

    solver: str
    mode: str
    threads: int  # 0: the solver's own choice (the network: numba's, or 1 for small K)


class Answers(NamedTuple):
    """A contender's answers without a status of their own (map, parallel): (K, n)."""

    u: np.ndarray


def measure(
    entry: Plan,
    qps: list[list[StepQP]],
    refs: list[list[np.ndarray | None]],
    profile: str,
    repeats: int,
) -> dict[str, Any]:
    """One arena entry over the batches ``qps[t]`` (K QPs each): the median pass's wall
    time over the calls of steps 1 .. T-1 (step 0, untimed, compiles and sets up), the
    QPs per second, the share of those answers within the tolerance of the reference
    (median pass; counted after each call's timing) and the library's own time per QP
    where it reports one (``native_us_per_qp``; NaN else). ``entry.mode``: one of
    ``MODES``, which says what each times."""
    totals, oks, natives = [], [], []
    for _ in range(repeats):
        call, count_ok, native, tol = _mode(entry, profile, qps[0])
        # the first step untimed: it compiles or loads kernels and sets the solver up
        call(qps[0])
        total, ok, own = 0.0, 0, 0.0
        # Python's cyclic collector off while timing (as timeit and the overhead study do):
        # with K x steps problems alive, its passes would land on whichever call made the
        # objects that triggered them
        gc.collect()
        gc.disable()
        try:
            for batch, ref in zip(qps[1:], refs[1:]):
                t0 = time.perf_counter()
                out = call(batch)
                spent = time.perf_counter() - t0
                total += spent
                ok += count_ok(out, ref, tol)
                own += native(out, spent)
                del out
        finally:
            gc.enable()
        totals.append(total)
        oks.append(ok)
        natives.append(own)
    i = sorted(range(repeats), key=lambda j: totals[j])[repeats // 2]
    count = sum(len(b) for b in qps[1:])
    return {
        "seconds": totals[i],
        "qps": count,
        "qps_per_s": count / totals[i],
        "us_per_qp": 1e6 * totals[i] / count,
        "ok_share": oks[i] / count,
        "native_us_per_qp": 1e6 * natives[i] / count,
    }


def _no_native(out: Any, spent: float) -> float:
    return math.nan


def _solve_times(out: Any, spent: float) -> float:
    """A network's Solutions' ``solve_time`` summed (s): its compiled call alone."""
    return float(sum(s.solve_time for s in out))


def _reported(out: Any, spent: float) -> float:
    """The library's own solve times of a batch's Solutions, summed (s; NaN if none)."""
    return float(sum(s.info.get("backend_reported_solve_time", math.nan) for s in out))


def _mode(
    entry: Plan, profile: str, first: list[StepQP]
) -> tuple[Callable[[list[StepQP]], Any], Callable[..., int], Callable[[Any, float], float], float]:
    """The timed call of ``entry`` (``MODES``), how its answers are counted ok, its native
    time (s) from an answer and the call's time, and the tolerance answers are held to."""
    name, mode = entry.solver, entry.mode
    k, n, m = len(first), first[0].n, first[0].m
    if mode in ("map", "parallel"):
        from .batch_contenders import CasadiMap, ProxParallel

        tol = solvers.make(name, profile).tolerance
        fn: Any = (
            CasadiMap(name, profile, k, n, m, entry.threads)
            if mode == "map"
            else ProxParallel(profile, k, n, m, entry.threads)
        )
        return (lambda qps: Answers(fn(qps))), _answers_ok, _no_native, tol
    over = {"batch_threads": entry.threads} if mode == "compiled" else {}
    solver = solvers.make(name, profile, **over)
    tol = solver.tolerance
    native = {"library": _reported, "network": _solve_times}.get(solver.family, _no_native)
    if mode == "batched":  # a network's arrays carry no time of its compiled call alone
        native = _no_native
    if mode in ("batched", "compiled"):

        def arrays(qps: list[StepQP]) -> BatchSolutions:
            out = solver.solve_batch(qps)
            out.u, out.status, out.mask(solvers.Status.OPTIMAL)  # what a controller reads
            return out

        return arrays, ok_count_arrays, native, tol
    if mode == "materialised":
        return (lambda qps: list(solver.solve_batch(qps))), ok_count, native, tol
    if mode == "core":
        # the network's native time is its compiled call (the run's own clock)
        return solver.run_batch, _core_ok, (lambda run, spent: run.time), tol  # type: ignore[attr-defined]
    if mode == "loop":
        # the base class's solve_batch (the plain loop) bound to the solver
        return (lambda qps: Solver.solve_batch(solver, qps)), ok_count, native, tol
    raise SelectionError.not_one_of("batch", "mode", mode, sorted(MODES))


def _answers_ok(out: Answers, refs: Sequence[np.ndarray | None], tol: float) -> int:
    """Answers without a status (``Answers``): within ``tol`` of the reference (NaN rows,
    no answer, and missing references never are)."""
    have = np.array([r is not None for r in refs], dtype=bool)
    nan = np.full(out.u.shape[1], np.nan)
    ref = np.array([nan if r is None else r for r in refs]).reshape(out.u.shape)
    with np.errstate(invalid="ignore"):
        err = np.max(np.abs(out.u - ref), axis=1, initial=0.0)
    return int(np.count_nonzero(have & (err <= tol)))


def _core_ok(run: Any, refs: Sequence[np.ndarray | None], tol: float) -> int:
    """``ok_count`` of a ``run_batch`` result, its converged outputs taken as optimal
    (counted after the timing: the core mode times the compiled part alone)."""
    from solvers.networks import projection_kernel as K

    answers = [
        SimpleNamespace(
            status=solvers.Status.OPTIMAL if o == K.CONVERGED else solvers.Status.ERROR,
            u=run.u[i],
        )
        for i, o in enumerate(run.outcome.tolist())
    ]
    return ok_count(answers, refs, tol)


def plan(settings: BatchSettings) -> tuple[list[Plan], dict[str, str]]:
    """The arena's entries, in order (the network's modes first), and the contenders
    left out with the reason (a solver or a library feature not available here)."""
    net = settings.network
    out = [Plan(net, "batched", 0), Plan(net, "materialised", 0)]
    if hasattr(solvers.solver_class(net), "run_batch"):
        out.append(Plan(net, "core", 0))
    out.append(Plan(net, "loop", 1))
    skipped: dict[str, str] = {}
    available = set(solvers.available())
    for name in settings.arena:
        mode = ARENA[name]
        why = "" if name in available else f"solver {name!r} not available here"
        if not why and mode == "compiled":
            from solvers.adapters import daqp_compiled

            why = daqp_compiled.REASON
        if not why and mode == "parallel":
            from .batch_contenders import has_solve_in_parallel

            why = has_solve_in_parallel()
        if why:
            skipped[f"{name} {mode}"] = why
            continue
        threads = sorted({1, settings.threads}) if mode == "compiled" else [settings.threads]
        out += [Plan(name, mode, t) for t in threads]
    out += [Plan(b, "loop", 1) for b in settings.baselines if b != net]
    return out, skipped


def _workload(
    batches: list[list[StepQP]], answers: list[list[np.ndarray | None]], workload: str
) -> tuple[list[list[StepQP]], list[list[np.ndarray | None]]]:
    """The batches of ``workload`` (``WORKLOADS``): as given (lockstep), or every QP of
    every step shuffled across slots and steps (cold; a fixed seed, so reruns match)."""
    if workload == "lockstep":
        return batches, answers
    k, steps = len(batches[0]), len(batches)
    order = np.random.default_rng(0).permutation(k * steps)
    flat_q = [q for b in batches for q in b]
    flat_r = [r for a in answers for r in a]
    qs = [flat_q[i] for i in order]
    rs = [flat_r[i] for i in order]
    return [qs[t * k : (t + 1) * k] for t in range(steps)], [
        rs[t * k : (t + 1) * k] for t in range(steps)
    ]


def run(
    settings: BatchSettings, log: Any = None, skipped: dict[str, str] | None = None
) -> list[dict[str, Any]]:
    """Every (workload, n, K, arena entry) of ``settings``; rows with the columns of
    ``COLUMNS``. numba runs on ``settings.threads`` threads (at most its maximum); the
    per-call loops only up to K = ``loop_k_max`` (their time per QP does not depend on K).
    ``skipped`` receives the contenders left out and why."""
    import numba

    # numba.config's names are set at import (no stubs): read with getattr
    most = int(getattr(numba.config, "NUMBA_NUM_THREADS", settings.threads))
    numba.set_num_threads(min(settings.threads, most))
    entries, left_out = plan(settings)
    if skipped is not None:
        skipped.update(left_out)
    rows: list[dict[str, Any]] = []
    for n in settings.n:
        eps, refs = episodes(settings.family, n, settings.seeds, settings.steps)
        steps, s = len(eps[0]), len(eps)
        for k in settings.k:
            lock = [[eps[e % s][t] for e in range(k)] for t in range(steps)]
            lock_ref = [[refs[e % s][t] for e in range(k)] for t in range(steps)]
            for workload in settings.workloads:
                batches, answers = _workload(lock, lock_ref, workload)
                for entry in entries:
                    if entry.mode == "loop" and k > settings.loop_k_max:
                        continue
                    r = measure(entry, batches, answers, settings.profile, settings.repeats)
                    threads = entry.threads or _threads(entry.solver, settings.profile, k)
                    row = {"n": n, "k": k, "solver": entry.solver, "mode": entry.mode}
                    rows.append(
                        {**row, "steps": steps, **r, "threads": threads, "workload": workload}
                    )
                    if log:
                        log(
                            f"{workload} n={n} K={k} {entry.solver} {entry.mode} x{threads}: "
                            f"{r['qps_per_s']:.0f} QPs/s ({r['us_per_qp']:.2f} us/QP, "
                            f"ok {r['ok_share']:.3f})"
                        )
    policy = wait_policy()
    for row in rows:
        row["wait_policy"] = policy
    return rows


def wait_policy() -> str:
    """numba's threading layer (configured and, once a parallel call ran, the one in use)
    and the OpenMP / TBB wait settings of the environment, as one line."""
    import os

    import numba

    used: str
    try:
        used = numba.threading_layer()
    except ValueError:  # no parallel function has run yet
        used = "none run"
    env = ", ".join(
        f"{v}={os.environ.get(v, 'unset')}" for v in ("OMP_WAIT_POLICY", "KMP_BLOCKTIME")
    )
    layer = getattr(numba.config, "THREADING_LAYER", "default")
    return f"numba layer {layer} (used: {used}); {env}"


def _threads(name: str, profile: str, k: int) -> int:
    """The threads a batched call of K problems runs on: numba's, or 1 below the
    solver's ``batch_threads_min``."""
    import numba

    lowest = solvers.make(name, profile).settings.get("batch_threads_min", 1)
    return numba.get_num_threads() if k >= lowest else 1


def with_defaults(df: Any) -> Any:
    """``df`` with the columns added since the first tables filled in for a table written
    before them: workload lockstep (the only one then), no native time, policy unrecorded."""
    fill = {"workload": "lockstep", "native_us_per_qp": math.nan, "wait_policy": "unrecorded"}
    return df.assign(**{c: v for c, v in fill.items() if c not in df.columns})


def ratios(df: Any, network: str) -> Any:
    """Per (workload, n, K): the network's throughput in each mode (batched with arrays
    read, with every Solution read, its compiled core, its own loop), the best looping
    per-call solver (name, throughput) and each batched mode's ratio to it. The loops run
    up to ``loop_k_max`` only (their time per QP does not depend on K): a larger K is held
    against the loops of the largest K measured below it."""
    import pandas as pd

    df = with_defaults(df)
    out = []
    for (workload, n, k), g in df.groupby(["workload", "n", "k"], sort=True):
        net = g[g["solver"] == network].set_index("mode")
        loops = df[(df["workload"] == workload) & (df["n"] == n) & (df["mode"] == "loop")]
        loops = loops[(loops["solver"] != network) & (loops["k"] <= k)]
        others = loops[loops["k"] == loops["k"].max()] if not loops.empty else loops
        if not {"batched", "materialised"} & set(net.index) or others.empty:
            continue
        best = others.loc[others["qps_per_s"].idxmax()]
        b = float(best["qps_per_s"])

        def rate(mode: str) -> float | None:
            return float(net.at[mode, "qps_per_s"]) if mode in net.index else None

        def ratio(mode: str) -> float | None:
            r = rate(mode)
            return None if r is None else r / b

        def ok(mode: str) -> float | None:
            return float(net.at[mode, "ok_share"]) if mode in net.index else None

        out.append(
            {
                "workload": str(workload),
                "n": int(n),
                "k": int(k),
                "batched_qps_per_s": rate("batched"),
                "materialised_qps_per_s": rate("materialised"),
                "core_qps_per_s": rate("core"),
                "network_loop_qps_per_s": rate("loop"),
                "best_loop_solver": str(best["solver"]),
                "best_loop_qps_per_s": b,
                "ratio": ratio("batched"),
                "materialised_ratio": ratio("materialised"),
                "core_ratio": ratio("core"),
                "batched_ok_share": ok("batched"),
                "materialised_ok_share": ok("materialised"),
                "best_loop_ok_share": float(best["ok_share"]),
            }
        )
    return pd.DataFrame(out)


#: the ratios table's header (markdown and the report), one entry per column
HEADER = (
    "workload",
    "n",
    "K",
    "batched, arrays read (QPs/s)",
    "batched, every Solution read",
    "compiled core",
    "network looped",
    "best per-call solver",
    "its QPs/s (looped)",
    "arrays / best",
    "Solutions / best",
    "core / best",
    "ok arrays / Solutions / best",
)


def table_rows(rt: Any) -> list[list[str]]:
    """The ratios table's cells (``HEADER``), as text."""

    def num(x: Any, fmt: str) -> str:
        return "-" if x is None or x != x else format(x, fmt)

    return [
        [
            str(r.workload),
            str(r.n),
            str(r.k),
            num(r.batched_qps_per_s, ",.0f"),
            num(r.materialised_qps_per_s, ",.0f"),
            num(r.core_qps_per_s, ",.0f"),
            num(r.network_loop_qps_per_s, ",.0f"),
            str(r.best_loop_solver),
            num(r.best_loop_qps_per_s, ",.0f"),
            num(r.ratio, ".2f"),
            num(r.materialised_ratio, ".2f"),
            num(r.core_ratio, ".2f"),
            f"{num(r.batched_ok_share, '.3f')} / {num(r.materialised_ok_share, '.3f')} / "
            f"{num(r.best_loop_ok_share, '.3f')}",
        ]
        for r in rt.itertuples()
    ]


def _md(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def markdown(rt: Any) -> str:
    """The ratios table as Markdown, with what each mode times under it."""
    lines = _md(HEADER, table_rows(rt))
    lines.append("")
    lines += [f"- {mode}: {what}" for mode, what in MODES.items()]
    return "\n".join(lines)


def arena(df: Any) -> tuple[list[str], list[list[str]]]:
    """The arena table: per (workload, n, K) one cell per entry (solver, mode, threads, in
    the run's order): QPs/s and, in brackets, the share of answers within tolerance."""
    df = with_defaults(df)
    keys = list(dict.fromkeys(zip(df["solver"], df["mode"], df["threads"])))
    header = ["workload", "n", "K"] + [f"{s} {m} x{t}" for s, m, t in keys]
    rows = []
    for (workload, n, k), g in df.groupby(["workload", "n", "k"], sort=True):
        cells = g.set_index(["solver", "mode", "threads"])
        row = [str(workload), str(n), str(k)]
        for key in keys:
            if key in cells.index:
                r = cells.loc[key]
                row.append(f"{float(r['qps_per_s']):,.0f} ({float(r['ok_share']):.2f})")
            else:
                row.append("-")
        rows.append(row)
    return header, rows


#: the goals the arena states (and whether its own figures meet them)
GOAL_STEP = "the network's compiled step within 2x of DAQP's own C time per step"
GOAL_BATCH = "the network's batch at least the daqp compiled loop's QPs/s on the same threads"
#: where the batch goal is judged
GOAL_K, GOAL_N = 4096, 7


def goals(df: Any, network: str, threads: int) -> list[dict[str, Any]]:
    """Both goals per workload, from the run's own rows: the step goal at each n, at the
    smallest K measured (the network's compiled call per QP, ``native_us_per_qp`` of its
    ``loop`` row, against DAQP's own C time per QP, that of the ``daqp`` adapter's loop
    row: its ``daqp.Model`` warm along the slots' QPs, or else of the compiled batch on
    one thread); the batch goal at K = ``GOAL_K``, n =
    ``GOAL_N`` (the network's ``batched`` QPs/s against the daqp ``compiled`` loop's on
    ``threads``). ``met``: True / False, None where the run lacks a figure (``why``)."""
    df = with_defaults(df)
    out: list[dict[str, Any]] = []

    def pick(g: Any, solver: str, mode: str, t: int | None = None) -> Any:
        h = g[(g["solver"] == solver) & (g["mode"] == mode)]
        return h if t is None else h[h["threads"] == t]

    for workload in sorted(set(df["workload"])):
        w = df[df["workload"] == workload]
        for n in sorted(set(w["n"])):
            g = w[(w["n"] == n) & (w["k"] == w[w["n"] == n]["k"].min())]
            net, floor = pick(g, network, "loop"), pick(g, "daqp", "loop")
            if floor.empty:
                floor = pick(g, "daqp", "compiled", 1)
            row = {"goal": GOAL_STEP, "workload": workload, "n": int(n), "k": int(g["k"].iloc[0])}
            row.update(network=math.nan, floor=math.nan, ratio=math.nan, met=None, why="")
            figures = [float(x["native_us_per_qp"].iloc[0]) for x in (net, floor) if not x.empty]
            if len(figures) < 2 or any(math.isnan(x) for x in figures):
                row["why"] = "no network loop or daqp native time in this run"
            else:
                a, b = figures
                row.update(network=a, floor=b, ratio=a / b, met=a <= 2.0 * b)
            out.append(row)
        g = w[(w["n"] == GOAL_N) & (w["k"] == GOAL_K)]
        net, floor = pick(g, network, "batched"), pick(g, "daqp", "compiled", threads)
        row = {"goal": GOAL_BATCH, "workload": workload, "n": GOAL_N, "k": GOAL_K}
        row.update(network=math.nan, floor=math.nan, ratio=math.nan, met=None, why="")
        if net.empty or floor.empty:
            row["why"] = f"K = {GOAL_K}, n = {GOAL_N} on {threads} threads not in this run"
        else:
            a, b = float(net["qps_per_s"].iloc[0]), float(floor["qps_per_s"].iloc[0])
            row.update(network=a, floor=b, ratio=a / b, met=a >= b)
        out.append(row)
    return out


#: the goals table's header
GOALS_HEADER = ("goal", "workload", "n", "K", "network", "daqp floor", "ratio", "met")


def goal_rows(gs: Sequence[dict[str, Any]]) -> list[list[str]]:
    """The goals table's cells: the step goal in us per QP (network / DAQP's C time),
    the batch goal in QPs/s (network / daqp compiled loop)."""

    def num(x: float, fmt: str) -> str:
        return "-" if x != x else format(x, fmt)

    out = []
    for g in gs:
        step = g["goal"] == GOAL_STEP
        unit = " us/QP" if step else " QPs/s"
        fmt = ".3f" if step else ",.0f"
        met = g["why"] if g["met"] is None else ("met" if g["met"] else "missed")
        out.append(
            [
                "step within 2x of DAQP's C time" if step else "batch >= daqp compiled loop",
                str(g["workload"]),
                str(g["n"]),
                str(g["k"]),
                num(g["network"], fmt) + ("" if g["network"] != g["network"] else unit),
                num(g["floor"], fmt) + ("" if g["floor"] != g["floor"] else unit),
                num(g["ratio"], ".2f"),
                met,
            ]
        )
    return out


#: ``--quick``: a run of about a minute that still judges both goals (K = 4096, n = 7)
QUICK: dict[str, Any] = {"n": [3, 7], "k": [1, 16, 4096], "steps": 4, "seeds": 4, "repeats": 1}


def summary(df: Any, settings: BatchSettings, skipped: dict[str, str]) -> str:
    """The run's text (summary.md): the arena, the network against the best loop, the
    goals with whether this run's figures meet them, the contenders left out."""
    import numba

    steps = int(df["steps"].iloc[0]) if len(df) else 0
    head, rows = arena(df)
    gs = goals(df, settings.network, settings.threads)
    lines = [
        f"# batch mode: family {settings.family}, {settings.seeds} seeds, {steps} steps, "
        f"profile {settings.profile}, threads {settings.threads} (numba "
        f"{numba.get_num_threads()}), {wait_policy()}",
        "",
        "## Arena: QPs/s (share of answers within tolerance)",
        "",
        *_md(head, rows),
        "",
        f"## {settings.network} against the best per-call loop",
        "",
        markdown(ratios(df, settings.network)),
        "",
        "## Goals (from this run's figures)",
        "",
        *_md(GOALS_HEADER, goal_rows(gs)),
    ]
    lines += [""] + [f"- left out: {what}: {why}" for what, why in skipped.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:

    from bench.results import meta

    ap = OneLineParser(prog="python -m bench batch", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("results/batch"), help="output folder")
    ap.add_argument("--settings", type=Path, default=SETTINGS_FILE, help="settings TOML")
    ints = lambda s: [int(x) for x in s.split(",") if x.strip()]  # noqa: E731
    names = lambda s: [x.strip() for x in s.split(",") if x.strip()]  # noqa: E731
    ap.add_argument("--n", type=ints, help="joint counts, e.g. 3,7,20")
    ap.add_argument("--k", type=ints, help="batch sizes, e.g. 1,16,256,4096")
    ap.add_argument("--seeds", type=int, help="distinct episodes per n")
    ap.add_argument("--steps", type=int, help="control steps per episode")
    ap.add_argument("--family", help="scenario family")
    ap.add_argument("--network", help="the batched solver")
    ap.add_argument("--baselines", type=names, help="per-call solvers, comma-separated")
    ap.add_argument("--profile", help="tolerance profile")
    ap.add_argument("--repeats", type=int, help="timed passes (median kept)")
    ap.add_argument("--workloads", type=names, help="lockstep and/or cold, comma-separated")
    ap.add_argument("--arena", type=names, help="batched contenders, e.g. daqp,proxqp")
    ap.add_argument("--threads", type=int, help="threads of the parallel contenders")
    ap.add_argument("--loop-k-max", dest="loop_k_max", type=int, help="largest K looped")
    ap.add_argument(
        "--quick", action="store_true", help=f"the short run: {QUICK} (options still win)"
    )
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    args = ap.parse_args(list(argv) if argv is not None else None)
    over = {k: getattr(args, k) for k in BatchSettings.__dataclass_fields__}
    if args.quick:
        over = {**QUICK, **{k: v for k, v in over.items() if v is not None}}
    try:
        settings = load_settings(args.settings, **over)
    except ValueError as exc:
        ap.error(str(exc))
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        ap.error(f"--out {args.out}: cannot create it ({exc})")
    import numba
    import pandas as pd

    t0 = time.perf_counter()
    # timed alone (one entry after another), nothing side by side; the load said at both ends
    protocol = meta.timing_protocol("alone", 1, True, None)
    log = None if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    skipped: dict[str, str] = {}
    rows = run(settings, log, skipped)
    df = pd.DataFrame(rows, columns=list(COLUMNS))
    df.to_csv(args.out / "throughput.csv", index=False)
    text = summary(df, settings, skipped) + f"\n\n# total {time.perf_counter() - t0:.0f} s"
    (args.out / "summary.md").write_text(text + "\n")
    packages = {"numpy", "numba"}
    for name in (settings.network, *settings.baselines, *settings.arena):
        packages.update(solvers.solver_class(name).packages)
    info = {
        "command": "python -m bench batch " + " ".join(argv or sys.argv[1:]),
        "settings": asdict(settings),
        "settings_file": str(args.settings),
        "numba_threads": numba.get_num_threads(),
        "wait_policy": wait_policy(),
        "timing_protocol": {
            **protocol,
            "load_at_end": meta.timing_protocol("alone", 1, True, None)["load_at_start"],
        },
        "skipped": skipped,
        "host": meta.host_info(),
        "versions": meta.package_versions(sorted(packages)),
        "seconds": time.perf_counter() - t0,
        "utc": meta.utc_now(),
    }
    (args.out / "meta.json").write_text(json.dumps(info, indent=2, default=str) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
