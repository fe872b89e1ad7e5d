"""The rows of the results tables, built from a job's solutions and trajectories.

One function per table of ``bench.results.storage`` (docs/RESULTS.md gives the columns):
``step_rows`` (steps), ``problem_rows`` (problems), ``trajectory_frame`` (trajectories),
``run_row`` (runs) and ``job_row`` (the ``jobs`` ledger). Values stay in SI units (s, m,
rad). The worker builds the first four, the runner the ledger row.
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import pandas as pd

from solvers import Solution, StepQP
from solvers.solution import Duals

from bench.results import metrics, qpb_criterion
from bench.plan.suites import Job

if TYPE_CHECKING:
    from bench.run.worker import QPSequence


def info_times(info: dict[str, Any]) -> str:
    """The adapter's extra timings (numeric ``*_time`` entries of ``Solution.info``, s) as a
    JSON object: e.g. CVXPY's per-step ``frontend_compile_time`` / ``unpack_time``, qpsolvers'
    ``build_time``, a network's one-off ``jit_compile_time`` on its first solve."""
    times = {
        k: float(v)
        for k, v in info.items()
        if k.endswith("_time")
        and k != "network_time"
        and isinstance(v, (int, float))
        and not isinstance(v, bool)
    }
    return json.dumps(times, sort_keys=True) if times else "{}"


def step_rows(
    job: Job,
    qps: Sequence[StepQP],
    sols: Sequence[Solution],
    u_ref: Sequence[np.ndarray | None],
    repeat: int,
    tolerance: float,
    fallback: Sequence[bool] | None = None,
    cache: dict | None = None,
) -> list[dict[str, Any]]:
    """Rows of steps.parquet for one pass. ``cache`` maps (step, u bytes, duals bytes) to
    errors so identical answers across repeats are checked once. ``tolerance`` is the
    profile's: the pass test's, and the active-set estimate's when a solver gave no duals."""
    rows = []
    cache = {} if cache is None else cache
    limits = qpb_criterion.thresholds(job.profile)
    for k, (qp, sol) in enumerate(zip(qps, sols)):
        u = sol.u if sol.ok else None
        duals = sol.duals if u is not None else None
        key = (k, None if u is None else u.tobytes(), _duals_key(duals))
        err = cache.get(key)
        if err is None:
            err = cache[key] = metrics.step_errors(qp, u, u_ref[k], duals, tolerance)
        info = sol.info if isinstance(sol.info, dict) else {}
        nt = info.get("network_time", math.nan)
        found = u is not None and qpb_criterion.claimed_success(sol.status.value, info)
        times = info_times(info)
        rows.append(
            {
                "scenario": job.scenario,
                "solver": job.solver,
                "profile": job.profile,
                "mode": job.mode,
                "step": k,
                "repeat": repeat,
                "status": sol.status.value,
                "setup_time": float(sol.setup_time),
                "solve_time": float(sol.solve_time),
                "call_time": float(sol.call_time)
                if math.isfinite(sol.call_time)
                else metrics.call_time(sol.setup_time, sol.solve_time, times),
                "native_time": metrics.native_time(sol.solve_time, times)[0],
                "iterations": math.nan if sol.iterations is None else float(sol.iterations),
                "u": [] if u is None else [float(x) for x in u],
                "err_u": err.err_u,
                "obj_gap": err.obj_gap,
                "eq_residual": err.eq_residual,
                "bound_violation": err.bound_violation,
                "stationarity": err.stationarity,
                "ineq_violation": err.ineq_violation,
                "complementarity": err.complementarity,
                "dual_residual": err.dual_residual,
                "duality_gap": err.duality_gap,
                **duals_columns(duals),
                "qpb_success": qpb_criterion.qpb_success(
                    found, err.primal_residual, err.dual_residual, err.duality_gap, limits
                ),
                "passed": metrics.passed(u is not None, err, tolerance),
                "fallback": bool(fallback[k]) if fallback is not None else False,
                "network_time": float(nt) if isinstance(nt, (int, float)) else math.nan,
                "raw_status": str(info.get("raw_status", "")),
                "info_times": times,
            }
        )
    return rows


#: the steps table's columns holding a step's multipliers (``solvers.Duals``'s fields)
DUAL_COLUMNS = ("dual_eq", "dual_lower", "dual_upper", "dual_rows")


def _duals_key(duals: Duals | None) -> bytes | None:
    if duals is None:
        return None
    return b"|".join(getattr(duals, f).tobytes() for f in ("eq", "lower", "upper", "rows"))


def duals_columns(duals: Duals | None) -> dict[str, list[float] | None]:
    """The ``DUAL_COLUMNS`` of one step: the multipliers as lists (null when none)."""
    if duals is None:
        return dict.fromkeys(DUAL_COLUMNS)
    return {
        "dual_eq": [float(x) for x in duals.eq],
        "dual_lower": [float(x) for x in duals.lower],
        "dual_upper": [float(x) for x in duals.upper],
        "dual_rows": [float(x) for x in duals.rows],
    }


def duals_of_row(row: Any) -> Duals | None:
    """The ``solvers.Duals`` of one steps.parquet row (None when it has none, or when
    the part was stored before the duals were)."""
    get = row.get if hasattr(row, "get") else lambda k, dflt=None: getattr(row, k, dflt)
    vals = [get(c) for c in DUAL_COLUMNS]
    if any(v is None for v in vals):
        return None
    eq, lower, upper, rows = (np.asarray(v, dtype=float) for v in vals)
    return Duals(eq=eq, lower=lower, upper=upper, rows=rows)


def problem_rows(
    scenario: str, source: str, profile: str, mode: str, seq: QPSequence
) -> pd.DataFrame:
    """Rows of problems.parquet: every QP of ``seq`` with its reference answer; ``qp_of_row``
    is the inverse."""
    rows = []
    for k, (qp, ref) in enumerate(zip(seq.qps, seq.ref)):
        d = qp.to_dict()
        rows.append(
            {
                "scenario": scenario,
                "source": source,
                "profile": profile,
                "mode": mode,
                "step": k,
                "n": qp.n,
                "m": qp.m,
                "p": qp.p,
                "G": d["G"],
                "uhat": d["uhat"],
                "A": [float(x) for x in np.asarray(qp.A).ravel()],
                "b": d["b"],
                "lb": d["lb"],
                "ub": d["ub"],
                # None (null) when the QP has no C, d fields; else row-major p*n and p
                "C": None if qp.C is None else [float(x) for x in np.asarray(qp.C).ravel()],
                "d": d.get("d"),
                "u_ref": [] if ref.u is None else [float(x) for x in ref.u],
                "ref_status": ref.status.value,
                "f_ref": math.nan if ref.u is None else qp.objective(ref.u),
            }
        )
    return pd.DataFrame(rows)


def qp_of_row(row: Any) -> StepQP:
    """The ``StepQP`` of one problems.parquet row (a namedtuple or mapping with its
    columns), through ``StepQP.from_dict``; a part stored before the rows existed (no
    ``C``/``d`` columns) gives a QP without rows."""
    get = row.get if hasattr(row, "get") else lambda k, dflt=None: getattr(row, k, dflt)
    n, m = int(get("n")), int(get("m"))
    d: dict[str, Any] = {k: get(k) for k in ("G", "uhat", "b", "lb", "ub")}
    d["A"] = np.asarray(get("A"), dtype=float).reshape(m, n)
    C, dd = get("C"), get("d")
    if C is not None and dd is not None:
        d["C"] = np.asarray(C, dtype=float).reshape(-1, n)
        d["d"] = np.asarray(dd, dtype=float)
    return StepQP.from_dict(d)


def trajectory_frame(
    traj: Any, scenario: str, solver: str, profile: str, mode: str
) -> pd.DataFrame:
    """``Trajectory.frame()`` with the key columns in front; enum values stored as text."""
    frame = traj.frame().copy()
    for col in frame.columns:
        if frame[col].dtype == object:
            frame[col] = frame[col].map(lambda v: getattr(v, "value", v))
    keys = pd.DataFrame(
        {"scenario": scenario, "solver": solver, "profile": profile, "mode": mode},
        index=frame.index,
    )
    return pd.concat([keys, frame], axis=1)


def run_row(
    summary: dict,
    scenario: str,
    solver: str,
    profile: str,
    mode: str,
    judged: dict | None = None,
) -> pd.DataFrame:
    """The runs-table row of one closed loop: the model's ``Trajectory.summary()`` and the
    independent judge's figures (``bench.results.judge.closed_loop_figures``). ``collisions`` is
    the judge's count where it judged the run, else the model's (``model_collisions``,
    always the model's); the judge's other columns are null where it did not judge."""
    per_link = [float(x) for x in summary.get("min_clearance_per_link", [])]
    j = judged or {}
    kinds = summary.get("fallback_kinds") or {}
    return pd.DataFrame(
        [
            {
                "scenario": scenario,
                "solver": solver,
                "profile": profile,
                "mode": mode,
                "steps": int(summary.get("steps", -1)),
                "max_path_error": float(summary["max_path_error"]),
                "rms_path_error": float(summary["rms_path_error"]),
                "min_clearance": float(summary["min_clearance"]),
                "min_clearance_per_link": per_link,
                "collisions": int(j.get("collisions", summary["collisions"])),
                "fallbacks": int(summary["fallbacks"]),
                "model_collisions": int(summary["collisions"]),
                "possible_collisions": j.get("possible_collisions"),
                "min_clearance_swept": j.get("min_clearance_swept", float("nan")),
                "judge_disagreements": j.get("judge_disagreements"),
                "fallback_kinds": ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())),
            }
        ]
    ).astype({"possible_collisions": "Int64", "judge_disagreements": "Int64"})


def job_row(
    job: Job,
    outcome: str,
    message: str,
    wall_time: float,
    repeats: int,
    worker_pid: int,
    timing: bool,
    finished: str,
    host: str = "",
    worker: str = "",
    load_before: float = math.nan,
    load_after: float = math.nan,
) -> dict[str, Any]:
    """The ``jobs.parquet`` ledger row of one finished job (any outcome); ``wall_time`` s.

    ``host``: the machine the job ran on (its host name); ``worker``: what ran it there
    (``local`` for the embedded runner, the Dask worker's address otherwise; empty when
    unknown). ``load_before`` / ``load_after``: the host's 1-minute load average (runnable
    processes) read in the worker just before and just after the job (NaN when the job
    returned no result)."""
    return {
        "job_id": job.job_id,
        "scenario": job.scenario,
        "solver": job.solver,
        "profile": job.profile,
        "mode": job.mode,
        "outcome": outcome,
        "message": message,
        "wall_time": wall_time,
        "repeats": repeats,
        "worker_pid": worker_pid,
        "timing": timing,
        "finished": finished,
        "host": host,
        "worker": worker,
        "load_before": float(load_before),
        "load_after": float(load_after),
    }
