"""What runs inside a worker process: one job (replay or closed loop) -> its result tables.

Timing protocol (both modes), recorded in meta.json's ``timing_notes``:
- the solver object is made once per job; an untimed warm-up pass solves the first
  ``warmup_steps`` QPs of the reference sequence (compilation, JIT, first-call caches;
  default 10, -1 for the whole sequence), after which the solver is ``reset()``;
- replay: up to ``repeats`` timed passes over the whole sequence, in order, with the same
  object, ``reset()`` before each pass (set-up and warm start are forgotten, so every pass
  starts like a freshly started controller; imports and JIT stay warm). Passes stop early
  once the timed passes have taken ``pass_budget`` seconds of wall time in all (at least
  one pass; 0 = no budget): a solver whose pass takes seconds gains nothing from five of
  them but minutes of suite time. The ledger's ``repeats`` says how many ran;
- replay, interleaved (``run_interleaved``, ``bench run --interleave``): the replay jobs of
  one (scenario, profile) in one worker, each solver made, warmed up and reset as above;
  in each pass every solver solves step k before any solves step k+1;
- closed loop: one timed simulation (``scenarios.simulate`` calls ``solve`` once per step
  and never resets); the trajectory is the result, the replay gives the timing medians;
- ``gc.collect()`` before and ``gc.disable()`` during every timed pass;
- times are the adapters' own (``Solution.setup_time`` / ``solve_time``, around the
  library's calls); the harness adds none of its own to them.
Errors against the reference and residuals are computed after the timed passes.
"""

from __future__ import annotations

import gc
import os
import random
import sys
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import pandas as pd

import solvers
from bench.errors import SelectionError
from bench.plan.scenario_api import ScenarioAPI
from bench.plan.suites import Job
from bench.results import storage
from bench.results.judge import closed_loop_figures
from bench.results.rows import problem_rows, run_row, step_rows, trajectory_frame
from solvers import Solution, StepQP

#: the yardstick solver and the profile it is made with (re-exported from ``bench.results.storage``)
REFERENCE, REFERENCE_PROFILE = storage.REFERENCE, storage.REFERENCE_PROFILE


@dataclass
class QPSequence:
    """A recorded sequence of per-step QPs with the reference answer of each."""

    qps: list[StepQP]
    ref: list[Solution]

    @property
    def u_ref(self) -> list[np.ndarray | None]:
        return [s.u if s.ok else None for s in self.ref]


@dataclass
class JobSettings:
    repeats: int = 5
    warmup_steps: int = 10  # -1: the whole sequence
    pass_budget: float = 1.0  # s of timed passes after which no new pass starts; 0: none
    seed: int = 0
    blas_threads: int | None = 1  # limit BLAS/OpenMP threads in the worker (None: leave)


@dataclass
class JobResult:
    """Tables of one job (DataFrames in the storage schemas) and what the ledger needs."""

    steps: pd.DataFrame
    problems: pd.DataFrame | None = None
    trajectories: pd.DataFrame | None = None
    runs: pd.DataFrame | None = None
    repeats: int = 0
    info: dict[str, Any] = field(default_factory=dict)


def seed_everything(seed: int) -> None:
    """Seed the global generators a solver might draw from (the harness itself draws none)."""
    random.seed(seed)
    np.random.seed(seed % 2**32)


def reference_answers(qps: Sequence[StepQP]) -> list[Solution]:
    ref = solvers.make(REFERENCE, REFERENCE_PROFILE)
    return [ref.solve(qp) for qp in qps]


def _timed(fn):
    """Run ``fn()`` with the collector emptied and disabled (re-enabled afterwards)."""
    gc.collect()
    was = gc.isenabled()
    gc.disable()
    try:
        return fn()
    finally:
        if was:
            gc.enable()


def warm_up(solver: solvers.Solver, qps: Sequence[StepQP], steps: int) -> int:
    """Untimed pass over the first ``steps`` QPs (-1: all); then reset. Returns the count."""
    n = len(qps) if steps < 0 else min(steps, len(qps))
    for qp in qps[:n]:
        solver.solve(qp)
    solver.reset()
    return n


def run_replay(job: Job, seq: QPSequence, settings: JobSettings) -> JobResult:
    """Solve the recorded sequence ``repeats`` times in order with one solver object."""
    tol = solvers.get_profile(job.profile).tolerance
    solver = solvers.make(job.solver, job.profile)
    n_warm = warm_up(solver, seq.qps, settings.warmup_steps)
    passes: list[list[Solution]] = []
    spent = 0.0
    for _ in range(settings.repeats):
        if passes and settings.pass_budget > 0 and spent >= settings.pass_budget:
            break
        solver.reset()

        def one_pass() -> list[Solution]:
            return [solver.solve(qp) for qp in seq.qps]

        t0 = time.perf_counter()
        passes.append(_timed(one_pass))
        spent += time.perf_counter() - t0
    return _replay_result(job, seq, passes, tol, {"warmup_steps": n_warm, "pass_time": spent})


def _replay_result(
    job: Job, seq: QPSequence, passes: list[list[Solution]], tol: float, info: dict[str, Any]
) -> JobResult:
    """The steps rows of a replay job's timed passes (errors computed now, after timing)."""
    u_ref = seq.u_ref
    cache: dict = {}
    rows = [
        r
        for i, sols in enumerate(passes)
        for r in step_rows(job, seq.qps, sols, u_ref, i, tol, cache=cache)
    ]
    return JobResult(steps=pd.DataFrame(rows), repeats=len(passes), info=dict(info))


def run_interleaved(
    jobs: Sequence[Job], seq: QPSequence, settings: JobSettings
) -> list[JobResult | str]:
    """Replay jobs of one scenario, timed interleaved: in every pass each solver solves
    step k before any solves step k+1, so a drift of the machine (clock, load, thermals)
    during a pass falls on every solver alike. The solvers' order within a step rotates
    by one each step (no solver always runs right after the same one). Each solver is
    made, warmed up and reset as in ``run_replay``; all get the same number of passes,
    and the pass budget is the jobs' budgets together (``pass_budget`` x solvers).
    Returns one result per job, in the order of ``jobs``, each as ``run_replay``'s, or
    the traceback text of a solver that could not be made or warmed up (the others go on
    without it)."""
    seed_everything(settings.seed)
    if settings.blas_threads is not None:
        _limit_threads(settings.blas_threads)
    load_before = load_average()
    t0 = time.perf_counter()
    failed: dict[int, str] = {}
    made, n_warm, ok = [], [], []
    for i, j in enumerate(jobs):
        try:
            s = solvers.make(j.solver, j.profile)
            n_warm.append(warm_up(s, seq.qps, settings.warmup_steps))
            made.append(s)
            ok.append(i)
        except Exception:  # noqa: BLE001 - that job's error, as it would be alone
            failed[i] = traceback.format_exc(limit=20)
    passes: list[list[list[Solution]]] = [[] for _ in made]
    spent, budget = 0.0, settings.pass_budget * len(made)
    order = list(range(len(made)))
    for _ in range(settings.repeats if made else 0):
        if passes[0] and budget > 0 and spent >= budget:
            break
        for s in made:
            s.reset()

        def one_pass() -> list[list[Solution | None]]:
            sols: list[list[Solution | None]] = [[None] * len(seq.qps) for _ in made]
            for k, qp in enumerate(seq.qps):
                shift = k % len(order)
                for i in order[shift:] + order[:shift]:
                    sols[i][k] = made[i].solve(qp)
            return sols

        t1 = time.perf_counter()
        got = _timed(one_pass)
        spent += time.perf_counter() - t1
        for i in order:
            passes[i].append([s for s in got[i] if s is not None])
    load_after = load_average()
    pools, layer = thread_pools(), numba_threading_layer()
    out: list[JobResult | str] = []
    for i, job in enumerate(jobs):
        if i in failed:
            out.append(failed[i])
            continue
        at = ok.index(i)
        tol = solvers.get_profile(job.profile).tolerance
        res = _replay_result(
            job, seq, passes[at], tol, {"warmup_steps": n_warm[at], "pass_time": spent}
        )
        res.info.update(
            job_time=time.perf_counter() - t0,
            pid=os.getpid(),
            load_before=load_before,
            load_after=load_after,
            thread_pools=pools,
            numba_threading_layer=layer,
            interleaved=[j.job_id for j in jobs],
        )
        out.append(res)
    return out


def run_closed_loop(
    job: Job, api: ScenarioAPI, scenario: Any, seq: QPSequence, settings: JobSettings
) -> JobResult:
    """Let the solver drive its own simulation once (after a warm-up on ``seq``)."""
    tol = solvers.get_profile(job.profile).tolerance
    solver = solvers.make(job.solver, job.profile)
    n_warm = warm_up(solver, seq.qps, settings.warmup_steps)
    traj = _timed(lambda: api.simulate(scenario, solver))
    # the reference is exact and stateless: its own answers are their reference answers
    refs = list(traj.solutions) if job.solver == REFERENCE else reference_answers(traj.qps)
    own = QPSequence(qps=list(traj.qps), ref=refs)
    frame = trajectory_frame(traj, job.scenario, job.solver, job.profile, job.mode)
    fallback = frame["fallback"].tolist() if "fallback" in frame else None
    rows = step_rows(job, own.qps, list(traj.solutions), own.u_ref, 0, tol, fallback=fallback)
    return JobResult(
        steps=pd.DataFrame(rows),
        problems=problem_rows(job.scenario, job.solver, job.profile, job.mode, own),
        trajectories=frame,
        runs=run_row(
            traj.summary(),
            job.scenario,
            job.solver,
            job.profile,
            job.mode,
            judged=closed_loop_figures(traj),
        ),
        repeats=1,
        info={"warmup_steps": n_warm},
    )


def load_average() -> float:
    """The 1-minute load average of this machine (runnable processes; NaN where the
    platform has none): read before and after each job, so a report can tell a timing
    taken on a loaded machine."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return float("nan")


def thread_pools() -> list[dict[str, Any]]:
    """The BLAS/OpenMP pools loaded in this process and their thread counts, as
    threadpoolctl reports them (empty without threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return []
    keys = ("user_api", "internal_api", "prefix", "num_threads")
    return [{k: p.get(k) for k in keys} for p in threadpool_info()]


def numba_threading_layer() -> str | None:
    """The threading layer numba used in this process once a parallel function ran, else
    the configured one (``NUMBA_THREADING_LAYER``, numba's default ``default``); None when
    numba was never imported."""
    numba = sys.modules.get("numba")
    if numba is None:
        return None
    try:
        return str(numba.threading_layer())
    except ValueError:  # no parallel function has run in this process
        return str(getattr(numba.config, "THREADING_LAYER", "default"))


def run_job(
    job: Job, api: ScenarioAPI, scenario: Any, seq: QPSequence, settings: JobSettings
) -> JobResult:
    seed_everything(settings.seed)
    if settings.blas_threads is not None:
        _limit_threads(settings.blas_threads)
    load_before = load_average()
    t0 = time.perf_counter()
    if job.mode == "replay":
        res = run_replay(job, seq, settings)
    elif job.mode == "closed_loop":
        res = run_closed_loop(job, api, scenario, seq, settings)
    else:  # resolve() validates modes; this guards direct callers
        raise SelectionError.unknown("mode", job.mode, ("replay", "closed_loop"))
    res.info["job_time"] = time.perf_counter() - t0
    res.info["pid"] = os.getpid()
    res.info["load_before"], res.info["load_after"] = load_before, load_average()
    res.info["thread_pools"] = thread_pools()
    res.info["numba_threading_layer"] = numba_threading_layer()
    return res


_THREAD_LIMIT = None


def _limit_threads(n: int) -> None:
    """Limit BLAS/OpenMP pools to ``n`` threads for this process (threadpoolctl, if installed)."""
    global _THREAD_LIMIT
    from threadpoolctl import threadpool_limits

    _THREAD_LIMIT = threadpool_limits(limits=n)
