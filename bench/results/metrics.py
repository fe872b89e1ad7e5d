"""Accuracy and time metrics: pure functions of (qp, u, reference) and of the steps table.

Per step (``step_errors``, ``passed``): the error of a solver's ``u`` against the
reference answer ``u_ref`` of the same QP, and independent residuals from
``solvers.kkt``; the solver's own stopping rule is never trusted. With the solver's
multipliers (``solvers.Duals``) also qpbenchmark's dual residual and duality gap, and the
stationarity from those multipliers (without them: from the active-set estimate at the
profile's tolerance; ``solvers.kkt.stationarity``).

Per run (``summarise_steps``): one row per (scenario, solver, profile, mode) with time
percentiles, success rate, the shifted geometric mean of per-step time normalised to the
best solver (qpbenchmark style), and the worst violations. The reports use these. Two
per-step times: ``call_time`` (``Solution.call_time``: what a user pays for the step,
the same region for every solver, from handing over the StepQP to holding u and the
status; the headline) and ``native_time`` (the library's own reported solve time where it
reports one, else the compiled call: ``native_time()``).

Units: times in seconds, ``u`` dimensionless (see ``solvers.problem``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
import pandas as pd

from solvers import StepQP, kkt
from solvers.solution import Duals

from bench.errors import OptionError, SelectionError

#: Shift of the shifted geometric mean, seconds. The solves here take 1 us to 2 ms, so
#: the shift is chosen on the microsecond scale: 10 us (qpbenchmark's shift of 10 was for
#: times in seconds and would flatten every difference here).
SHIFT_S = 10e-6

#: Time a failed step counts as in the shifted geometric mean, seconds. qpbenchmark counts
#: a failure at its time limit; here 1 s: three orders of magnitude above the slowest
#: successful per-step solve seen (IPOPT, about 1 ms), so failures weigh heavily but finitely.
FAILURE_PENALTY_S = 1.0

#: Per-step work a front end does around the backend's solve, from ``info_times`` (s):
#: CVXPY's parameter application / canonicalisation and result unpacking, qpsolvers'
#: conversion and backend set-up. Added to ``solve_time`` it is what one step costs.
#: (``compile_time`` is CVXPY's per-step key in results stored before it was renamed
#: ``frontend_compile_time``; a network's one-off numba time is ``jit_compile_time``, not here.)
FRONT_END_KEYS = ("frontend_compile_time", "compile_time", "unpack_time", "build_time")

#: ``info_times`` key of the whole library call when an adapter times it as one (s):
#: qpsolvers' ``solve_problem`` (its conversion, the backend's set-up and solve and the
#: answer's unpacking), which is more than ``build_time + solve_time`` by the wrapper's own
#: bookkeeping. Where it is present it is the call time; else the parts are summed.
WHOLE_CALL_KEY = "wall_time"

#: Columns that identify one run (one job) in the steps table.
RUN_KEYS = ["scenario", "solver", "profile", "mode"]


@dataclass(frozen=True)
class StepErrors:
    """Errors of one candidate ``u``; NaN where undefined (no ``u``, or no reference)."""

    err_u: float  # max |u - u_ref|
    obj_gap: float  # |f(u) - f(u_ref)| / max(1, |f(u_ref)|)
    eq_residual: float  # max |A u - b|
    bound_violation: float  # max violation of lb <= u <= ub
    stationarity: float  # solvers.kkt.stationarity (cost-gradient units)
    ineq_violation: float = 0.0  # max violation of C u <= d (units of C u; 0 without rows)
    complementarity: float = 0.0  # max nu_j (d_j - C_j u), solvers.kkt (0 without rows)
    dual_residual: float = math.nan  # qpbenchmark's, from the solver's duals (NaN: none)
    duality_gap: float = math.nan  # qpbenchmark's, from the solver's duals (NaN: none)

    @property
    def primal_residual(self) -> float:
        """qpbenchmark's primal residual: the largest of the three violations."""
        return max(self.eq_residual, self.bound_violation, self.ineq_violation)


_NAN_ERRORS = StepErrors(math.nan, math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)


def step_errors(
    qp: StepQP,
    u: np.ndarray | None,
    u_ref: np.ndarray | None,
    duals: Duals | None = None,
    active_tol: float = 1e-9,
) -> StepErrors:
    """Errors of ``u`` (shape (n,) or None) for ``qp`` against ``u_ref`` (shape (n,) or None).

    ``duals``: the solver's multipliers (None: it gave none); ``active_tol``: the distance
    under which the active-set estimate counts a bound or row as active when there are no
    duals (the profile's tolerance; ``solvers.kkt.stationarity``).
    """
    if u is None:
        return _NAN_ERRORS
    u = np.asarray(u, dtype=float)
    res = kkt.residuals(qp, u, active_tol=active_tol)
    stat, dres, gap = res.stationarity, math.nan, math.nan
    if duals is not None:
        stat = kkt.stationarity(qp, u, duals, active_tol)
        dres = kkt.dual_residual(qp, u, duals)
        gap = kkt.duality_gap(qp, u, duals)
    if u_ref is None:
        err_u = obj_gap = math.nan
    else:
        u_ref = np.asarray(u_ref, dtype=float)
        err_u = float(np.max(np.abs(u - u_ref)))
        f_ref = qp.objective(u_ref)
        obj_gap = abs(qp.objective(u) - f_ref) / max(1.0, abs(f_ref))
    return StepErrors(
        err_u,
        float(obj_gap),
        res.equality,
        res.bound,
        stat,
        res.inequality,
        res.complementarity,
        dres,
        gap,
    )


def passed(has_solution: bool, errors: StepErrors, tolerance: float) -> bool:
    """A step passes when the solver returned a vector whose error against the reference
    and whose equality, bound and inequality-row (``C u <= d``) residuals are all within
    ``tolerance`` (absolute; a row violation counts like a bound violation).

    Without a reference (NaN ``err_u``) nothing can pass: NaN comparisons are false.
    """
    if not has_solution:
        return False
    return bool(
        errors.err_u <= tolerance
        and errors.eq_residual <= tolerance
        and errors.bound_violation <= tolerance
        and errors.ineq_violation <= tolerance
    )


def shifted_geometric_mean(times: Iterable[float], shift: float = SHIFT_S) -> float:
    """exp(mean(log(t + shift))) - shift, for times in seconds (NaN for an empty input)."""
    t = np.asarray(list(times), dtype=float)
    if t.size == 0:
        return math.nan
    if np.any(t < 0) or not np.all(np.isfinite(t)):
        raise OptionError.must_be(
            "shifted_geometric_mean: times", t[~(np.isfinite(t) & (t >= 0))][:3], "finite and >= 0"
        )
    return float(np.exp(np.mean(np.log(t + shift))) - shift)


def front_end_time(info_times: str) -> float:
    """Sum of the ``FRONT_END_KEYS`` entries of one step's ``info_times`` JSON (s; 0 if none)."""
    if not info_times or info_times == "{}":
        return 0.0
    times = json.loads(info_times)
    return float(sum(times.get(k, 0.0) for k in FRONT_END_KEYS))


def call_time(setup_time: float, solve_time: float, info_times: str) -> float:
    """The time a user pays for one step (s): the whole library call as a user makes it.

    Everything between handing the library the step's data and holding ``u``: the
    library's front end (CVXPY's parameter application and unpacking, qpsolvers'
    conversion and backend set-up, both paid at every step), the backend's solve, and the
    one-off set-up on the step that pays it (OSQP's ``setup``, CVXPY's first compilation,
    CasADi's ``conic`` build). This project's own adapter work (filling buffers, mapping
    statuses, the claim check) is not in it: ``bench.experiments.overhead`` measures it
    apart. A network's one-off numba compilation (``jit_compile_time``) is not in it
    either (it is reported apart).

    Parameters
    ----------
    setup_time, solve_time : float
        The step's ``Solution.setup_time`` and ``Solution.solve_time`` (s).
    info_times : str
        The step's ``info_times`` JSON (``bench.results.rows.info_times``).

    Returns
    -------
    float
        ``setup_time`` plus the whole call (``WHOLE_CALL_KEY`` when the adapter timed it)
        or else ``solve_time`` plus the ``FRONT_END_KEYS`` entries (s).
    """
    times = json.loads(info_times) if info_times and info_times != "{}" else {}
    whole = times.get(WHOLE_CALL_KEY)
    if isinstance(whole, (int, float)) and math.isfinite(whole):
        return float(setup_time) + float(whole)
    front = float(sum(times.get(k, 0.0) for k in FRONT_END_KEYS))
    return float(setup_time) + float(solve_time) + front


#: ``Solution.info`` keys holding a library's own reported solve time (s), in order of
#: preference: the direct adapters' and CVXPY's ``backend_reported_solve_time``, OSQP's
#: ``run_time`` (its update, solve and polish)
NATIVE_KEYS = ("backend_reported_solve_time", "osqp_run_time")
#: what ``native_time`` is when the library reports no time of its own: the adapter's
#: ``solve_time``, the compiled call alone (a network's kernel, CasADi's ``evaluate()``,
#: the library's solve function)
NATIVE_FALLBACK = "compiled call"


def native_time(solve_time: float, info_times: str) -> tuple[float, str]:
    """A step's native time (s) and where it comes from: the library's own reported solve
    time (the first of ``NATIVE_KEYS`` in the step's ``info_times`` JSON), else
    ``solve_time`` (``NATIVE_FALLBACK``). A reported 0 is no report: CVXPY gives 0.0 for
    backends whose time it does not read (PIQP, ProxQP), and a ranking against 0 is
    meaningless."""
    times = json.loads(info_times) if info_times and info_times != "{}" else {}
    for key in NATIVE_KEYS:
        v = times.get(key)
        if isinstance(v, (int, float)) and math.isfinite(v) and v > 0:
            return float(v), key
    return float(solve_time), NATIVE_FALLBACK


def native_times(steps: pd.DataFrame) -> pd.Series:
    """The ``native_time`` of every row of a steps table (s): the stored column where it
    holds a positive value, else ``solve_time`` (a steps table stored before the column
    existed, or a stored 0: no report, ``native_time``)."""
    if steps.empty:
        return pd.Series([], dtype=float, index=steps.index)
    stored = (
        pd.to_numeric(steps["native_time"], errors="coerce")
        if "native_time" in steps
        else pd.Series(np.nan, index=steps.index)
    )
    return stored.where(stored > 0).fillna(steps["solve_time"]).astype(float)


def call_times(steps: pd.DataFrame) -> pd.Series:
    """The ``call_time`` of every row of a steps table (s): the stored column where it
    holds a value, else ``call_time`` recomputed from the row's set-up, solve and
    ``info_times`` (a steps table stored before the column existed)."""
    if steps.empty:
        return pd.Series([], dtype=float, index=steps.index)
    stored = (
        pd.to_numeric(steps["call_time"], errors="coerce")
        if "call_time" in steps
        else pd.Series(np.nan, index=steps.index)
    )
    missing = stored.isna().to_numpy()
    if missing.any():
        sub = steps.loc[missing]
        info = sub["info_times"] if "info_times" in sub else pd.Series("{}", index=sub.index)
        setup = sub["setup_time"] if "setup_time" in sub else pd.Series(0.0, index=sub.index)
        stored = stored.copy()
        stored.loc[missing] = [
            call_time(a, b, c) for a, b, c in zip(setup, sub["solve_time"], info)
        ]
    return stored.astype(float)


#: the two per-step times every summary gives: the time a user pays (headline) and the
#: native time (the library's own reported solve, else the compiled call: ``native_time``)
TIME_COLUMNS = ("call_time", "native_time")


def per_step(steps: pd.DataFrame) -> pd.DataFrame:
    """Collapse repeats: one row per (run, step) with the median solve, call (``call_times``)
    and set-up time over repeats, and ``passed`` true only if the step passed in every
    repeat."""
    steps = steps.assign(call_time=call_times(steps), native_time=native_times(steps))
    g = steps.groupby(RUN_KEYS + ["step"], sort=True, observed=True)
    out = g.agg(
        call_time=("call_time", "median"),
        native_time=("native_time", "median"),
        solve_time=("solve_time", "median"),
        setup_time=("setup_time", "median"),
        iterations=("iterations", "median"),
        passed=("passed", "all"),
        repeats=("repeat", "nunique"),
    )
    return out.reset_index()


def summarise_steps(
    steps: pd.DataFrame,
    shift: float = SHIFT_S,
    failure_penalty: float = FAILURE_PENALTY_S,
) -> pd.DataFrame:
    """One row per (scenario, solver, profile, mode) of the steps table (``steps.parquet``).

    Columns:
      ``steps`` distinct steps, ``repeats`` timed repeats (max over steps),
      ``success_rate`` fraction of (step, repeat) rows that passed,
      ``solved_rate`` fraction whose status carried a vector,
      ``p50_time, p95_time, p99_time, max_time`` of the per-step median native time
      (``native_times``: the library's own reported solve time, else the compiled call;
      s), ``p50_call_time, p95_call_time, p99_call_time,
      max_call_time`` likewise of the per-step median call time (``call_times``: what a
      user pays, the headline),
      ``total_setup_time`` sum over steps of the per-step median set-up time (s),
      ``median_iterations``,
      ``sgm_time`` shifted geometric mean of the per-step median native time, a step that
      did not pass in every repeat counted at ``failure_penalty`` (s), ``shift`` (s),
      ``sgm_ratio`` ``sgm_time`` divided by the least ``sgm_time`` among solvers with the
      same (scenario, profile, mode): 1.0 is the fastest (native time),
      ``sgm_call_time``, ``sgm_call_ratio`` the same on the call time (the headline
      ranking),
      ``max_err_u, max_obj_gap, max_eq_residual, max_bound_violation, max_stationarity,
      max_ineq_violation, max_complementarity`` over rows with a vector (NaN when none; the
      last two 0 for a steps table stored before the rows existed), ``median_err_u``
      likewise, ``fallbacks`` steps where the closed loop applied its fallback,
      ``p50_front_end_time`` median over rows of ``front_end_time`` (s; 0 for adapters
      whose front end does nothing per step beyond the timed call).
    """
    if steps.empty:
        return pd.DataFrame(columns=RUN_KEYS + ["steps", "sgm_time", "sgm_ratio"])
    ps = per_step(steps)
    ps["penalised"] = np.where(ps["passed"], ps["native_time"], failure_penalty)
    ps["penalised_call"] = np.where(ps["passed"], ps["call_time"], failure_penalty)
    g = steps.groupby(RUN_KEYS, sort=True, observed=True)
    solved = steps["status"].isin(["optimal", "inaccurate"])
    out = pd.DataFrame(
        {
            "steps": g["step"].nunique(),
            "repeats": g["repeat"].nunique(),
            "success_rate": g["passed"].mean(),
            "solved_rate": solved.groupby(
                [steps[k] for k in RUN_KEYS], sort=True, observed=True
            ).mean(),
            "max_err_u": g["err_u"].max(),
            "median_err_u": g["err_u"].median(),
            "max_obj_gap": g["obj_gap"].max(),
            "max_eq_residual": g["eq_residual"].max(),
            "max_bound_violation": g["bound_violation"].max(),
            "max_stationarity": g["stationarity"].max(),
            "fallbacks": g["fallback"].sum() if "fallback" in steps else 0,
        }
    )
    for col in ("ineq_violation", "complementarity"):
        out[f"max_{col}"] = g[col].max() if col in steps else 0.0
    if "info_times" in steps:
        fe = steps["info_times"].map(front_end_time)
        out["p50_front_end_time"] = fe.groupby(
            [steps[k] for k in RUN_KEYS], sort=True, observed=True
        ).median()
    else:
        out["p50_front_end_time"] = 0.0
    pg = ps.groupby(RUN_KEYS, sort=True, observed=True)
    out["p50_time"] = pg["native_time"].quantile(0.50)
    out["p95_time"] = pg["native_time"].quantile(0.95)
    out["p99_time"] = pg["native_time"].quantile(0.99)
    out["max_time"] = pg["native_time"].max()
    out["p50_call_time"] = pg["call_time"].quantile(0.50)
    out["p95_call_time"] = pg["call_time"].quantile(0.95)
    out["p99_call_time"] = pg["call_time"].quantile(0.99)
    out["max_call_time"] = pg["call_time"].max()
    out["total_setup_time"] = pg["setup_time"].sum()
    out["median_iterations"] = pg["iterations"].median()
    out["sgm_time"] = pg["penalised"].apply(lambda t: shifted_geometric_mean(t, shift))
    out["sgm_call_time"] = pg["penalised_call"].apply(lambda t: shifted_geometric_mean(t, shift))
    out["shift"] = shift
    out = out.reset_index()
    where = out.groupby(["scenario", "profile", "mode"], observed=True)
    out["sgm_ratio"] = out["sgm_time"] / where["sgm_time"].transform("min")
    out["sgm_call_ratio"] = out["sgm_call_time"] / where["sgm_call_time"].transform("min")
    return out


def performance_ratios(steps: pd.DataFrame, time: str = "call_time") -> pd.DataFrame:
    """Dolan-More ratios: one row per (scenario, profile, mode, step, solver) of ``steps``.

    A problem is one (scenario, profile, mode, step); each solver's time on it is its
    per-step median over repeats (``per_step``) of ``time`` (one of ``TIME_COLUMNS``: the
    call time a user pays, the default, or the backend's ``solve_time``). ``ratio`` is
    that time divided by the least time among solvers that passed the problem in every
    repeat; a solver that did not pass gets ``inf`` (above every other ratio), as does
    every solver of a problem none passed.
    """
    if time not in TIME_COLUMNS:
        raise SelectionError.not_one_of("performance_ratios", "time", time, TIME_COLUMNS)
    keys = ["scenario", "profile", "mode", "step"]
    if steps.empty:
        return pd.DataFrame(columns=keys + ["solver", time, "passed", "ratio"])
    ps = per_step(steps)
    ok_time = ps[time].where(ps["passed"])
    best = ok_time.groupby([ps[k] for k in keys], observed=True).transform("min")
    # a solve reported as 0 s (below the clock's resolution) would make ratios infinite
    ratio = ps[time].clip(lower=1e-9) / best.clip(lower=1e-9)
    ps["ratio"] = np.where(ps["passed"] & best.notna(), ratio, math.inf)
    return ps[keys + ["solver", time, "passed", "ratio"]].reset_index(drop=True)


#: the call-time deadlines of ``deadline_shares`` (s): 10 us, 100 us, 1 ms, a 100 kHz,
#: 10 kHz and 1 kHz controller's whole step
DEADLINES = (1e-5, 1e-4, 1e-3)


def deadline_column(deadline: float) -> str:
    """The column of ``deadline_shares`` for ``deadline`` s: ``within_10us`` etc."""
    return f"within_{deadline * 1e6:g}us"


def deadline_shares(
    steps: pd.DataFrame,
    deadlines: Sequence[float] = DEADLINES,
    by: Sequence[str] = ("solver",),
) -> pd.DataFrame:
    """Per group of ``by``: the share of solves whose call finished within each deadline
    and whose answer passed (``passed``), i.e. which solver a controller with that period
    can use, its failures and late answers alike counted against it.

    Every row of ``steps`` is one solve (every step of every repeat: a deadline is missed
    by the slow solves, which a per-step median would hide). The call time is
    ``call_times`` (s); a row without one counts as late. Returns the ``by`` columns,
    ``solves`` (rows) and one column per deadline (``deadline_column``), fractions in
    [0, 1], sorted by ``by``.
    """
    cols = [deadline_column(d) for d in deadlines]
    if steps.empty:
        return pd.DataFrame(columns=[*by, "solves", *cols])
    t = call_times(steps).to_numpy(dtype=float)
    passed = steps["passed"].fillna(False).astype(bool).to_numpy()
    hits = pd.DataFrame({c: passed & (t <= d) for c, d in zip(cols, deadlines)}, index=steps.index)
    keys = [steps[k] for k in by]
    g = hits.groupby(keys, sort=True, observed=True)
    out = g.mean()
    out.insert(0, "solves", g.size())
    return out.reset_index()
