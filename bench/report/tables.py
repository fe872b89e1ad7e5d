"""The report's tables, built from a results folder (``bench.results.reader.Results``).

Numbers are written with the fixed formats of ``bench.report.formats`` (so two runs diff
line by line). Rows are sorted by a stated key with the solver name as the tie-break; the
best value of each ranked column is in bold (every row that shows it, ties included).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from bench.results import metrics
from bench.results.reader import Results, pooled

from .document import Bullets, Table
from .formats import count, iters, mm, pct, ratio, sci, us


@dataclass(frozen=True)
class Column:
    header: str
    key: str  # column of the frame
    fmt: Callable[[Any], str]
    best: str | None = None  # "min", "max" or None (not ranked)


def _ranked_table(title: str, df: pd.DataFrame, cols: Sequence[Column], note: str = "") -> Table:
    """``df`` rows (already sorted) as a Table, the best of each ranked column in bold."""
    rows = [[c.fmt(r[c.key]) for c in cols] for _, r in df.iterrows()]
    for j, c in enumerate(cols):
        if c.best is None:
            continue
        vals = pd.to_numeric(df[c.key], errors="coerce").to_numpy(dtype=float)
        ok = np.isfinite(vals)
        if not ok.any():
            continue
        target = c.fmt(np.nanmin(vals[ok]) if c.best == "min" else np.nanmax(vals[ok]))
        for i, row in enumerate(rows):
            if ok[i] and row[j] == target:
                row[j] = f"**{row[j]}**"
    return Table(
        title, [c.header for c in cols], rows, ["l" if c.fmt is str else "r" for c in cols], note
    )


# ------------------------------------------------------------------ solver tables

REPLAY_COLUMNS = [
    Column("solver", "solver", str),
    Column("success", "success_rate", pct, "max"),
    Column("call p50 (us)", "p50_call_time", us, "min"),
    Column("call p95 (us)", "p95_call_time", us, "min"),
    Column("call p99 (us)", "p99_call_time", us, "min"),
    Column("call max (us)", "max_call_time", us, "min"),
    Column("call SGM ratio", "sgm_call_ratio", ratio, "min"),
    Column("native p50 (us)", "p50_time", us, "min"),
    Column("native p95 (us)", "p95_time", us, "min"),
    Column("native p99 (us)", "p99_time", us, "min"),
    Column("native max (us)", "max_time", us, "min"),
    Column("front end p50 (us)", "p50_front_end_time", us),
    Column("native SGM ratio", "sgm_ratio", ratio, "min"),
    Column("err median", "median_err_u", sci, "min"),
    Column("err max", "max_err_u", sci, "min"),
    Column("max eq res", "max_eq_residual", sci, "min"),
    Column("max bound viol", "max_bound_violation", sci, "min"),
    Column("max row viol", "max_ineq_violation", sci, "min"),
    Column("iter median", "median_iterations", iters, "min"),
    Column("set-up total (us)", "total_setup_time", us, "min"),
    Column("repeats", "repeats", count),
]

CLOSED_LOOP_COLUMNS = [
    Column("solver", "solver", str),
    Column("outcome", "outcome", str),
    Column("success", "success_rate", pct, "max"),
    Column("call p50 (us)", "p50_call_time", us, "min"),
    Column("native p50 (us)", "p50_time", us, "min"),
    Column("path err max (mm)", "max_path_error", mm, "min"),
    Column("path err RMS (mm)", "rms_path_error", mm, "min"),
    Column(
        "min clearance (mm)", "min_clearance", mm
    ),  # not ranked: more is not better once > d_min
    Column("collisions", "collisions", count, "min"),
    Column("fallbacks", "fallbacks_run", count, "min"),
]

REPLAY_NOTE = (
    "success: share of (step, repeat) solves within the profile's tolerance of the reference "
    "(error, "
    "equality, bound and C u <= d row residuals); times: per-step median over repeats, then "
    "percentiles over steps; "
    "call: the time a user pays per step (steps column `call_time`: the whole adapter call, "
    "from handing over the StepQP to holding u and the status, the same region for every "
    "solver, any set-up that step needed included, the claim check excluded), the ranking; "
    "native: the library's own reported solve time where it reports one, else the compiled "
    "call (`native_time`); "
    "front end p50: per-step work of CVXPY (compile + unpack) or qpsolvers (problem build and "
    "backend set-up) outside the backend solve; SGM ratio: shifted "
    "geometric mean of per-step time (shift {shift:g} us, a step failed in any repeat "
    "counted at {pen:g} s) over the fastest solver's, on call time and on native time; "
    "err: max|u - u_ref| per step (the reference "
    "is the "
    "yardstick: 0 by definition); set-up total: sum over steps of the per-step median set-up "
    "time; repeats: "
    "timed passes (the harness stops starting passes after its per-job time budget)."
)


def _not_done(res: Results, keys: dict[str, str]) -> pd.DataFrame:
    """Ledger rows of jobs matching ``keys`` that did not finish (no steps stored)."""
    j = res.jobs
    sel = np.ones(len(j), dtype=bool)
    for k, v in keys.items():
        sel &= (j[k] == v).to_numpy()
    return j[sel & (j["outcome"] != "done").to_numpy()]


def replay_table(
    res: Results, scenario: str | None, profile: str, note: bool = True
) -> Table | None:
    """Replay (identical problems for every solver) of one scenario, or overall (None)."""
    steps = res.replay(profile)
    if scenario is not None:
        steps = steps[steps["scenario"] == scenario]
        summ = res.replay(profile, "summary")
        summ = summ[summ["scenario"] == scenario]
    else:
        summ = metrics.summarise_steps(pooled(steps))
    if summ.empty and _not_done(res, {"profile": profile, "mode": "replay"}).empty:
        return None
    df = summ.sort_values(["sgm_call_ratio", "solver"]).copy()
    keys = {"profile": profile, "mode": "replay"} | ({"scenario": scenario} if scenario else {})
    failed = _not_done(res, keys)
    extra = failed.drop_duplicates("solver")[["solver", "outcome"]].sort_values("solver")
    extra = extra[~extra["solver"].isin(df["solver"])]
    rows = df.copy()
    if len(extra):
        pad = pd.DataFrame(
            {"solver": [f"{s} ({o})" for s, o in zip(extra["solver"], extra["outcome"])]}
        )
        rows = pd.concat([rows, pad], ignore_index=True)
    where = scenario or "all scenarios"
    title = (
        f"Replay, {where}, profile {profile} (tolerance {res.tolerance(profile):.0e}): "
        f"{len(df)} solvers, sorted by call-time SGM ratio (the time a user pays)"
    )
    text = (
        REPLAY_NOTE.format(shift=metrics.SHIFT_S * 1e6, pen=metrics.FAILURE_PENALTY_S)
        if note
        else ""
    )
    return _ranked_table(title, rows, REPLAY_COLUMNS, text)


#: the steps-summary columns a closed-loop table shows beside its runs row
CLOSED_LOOP_TIMES = ["success_rate", "p50_call_time", "p50_time"]


def closed_loop_frame(res: Results, scenario: str | None, profile: str) -> pd.DataFrame:
    """One row per solver: the closed loop's runs row, its steps summary and its outcome;
    over all scenarios (None) sums collisions/fallbacks, max path error, min clearance."""
    jobs = res.closed_loop(profile, "jobs")
    runs = res.closed_loop(profile, "runs")
    summ = res.closed_loop(profile, "summary")
    if scenario is not None:
        jobs, runs, summ = (x[x["scenario"] == scenario] for x in (jobs, runs, summ))
    if jobs.empty:
        return pd.DataFrame()
    outcome = jobs.groupby("solver")["outcome"].agg(
        lambda s: (
            "done"
            if (s == "done").all()
            else ", ".join(sorted(f"{k} {v}" for k, v in s.value_counts().items()))
        )
    )
    r = runs.groupby("solver").agg(
        max_path_error=("max_path_error", "max"),
        rms_path_error=("rms_path_error", "max"),
        min_clearance=("min_clearance", "min"),
        collisions=("collisions", "sum"),
        fallbacks_run=("fallbacks", "sum"),
    )
    if scenario is None:
        steps = res.closed_loop(profile)
        s = metrics.summarise_steps(pooled(steps)).set_index("solver")[CLOSED_LOOP_TIMES]
    else:
        s = summ.set_index("solver")[CLOSED_LOOP_TIMES]
    out = pd.DataFrame({"outcome": outcome}).join(r).join(s).reset_index()
    return out.rename(columns={"index": "solver"})


def closed_loop_table(
    res: Results, scenario: str | None, profile: str, note: bool = True
) -> Table | None:
    df = closed_loop_frame(res, scenario, profile)
    if df.empty:
        return None
    df = df.assign(
        _c=df["collisions"].fillna(np.inf),
        _f=df["fallbacks_run"].fillna(np.inf),
        _e=df["max_path_error"].fillna(np.inf),
    )
    df = df.sort_values(["_c", "_f", "_e", "solver"])
    where = scenario or "all scenarios"
    title = (
        f"Closed loop, {where}, profile {profile}: each solver drives its own simulation, "
        "sorted by collisions, fallbacks, max path error"
    )
    text = (
        (
            "path err: end effector to desired path (overall tables: the worst scenario's max and "
            "RMS); min clearance: least link-obstacle distance (inf: no obstacle); "
            "collisions: steps with a link inside an obstacle; fallbacks: steps whose answer was "
            "not applied "
            "(the scenario's fallback motion was applied instead, see docs/MODEL.md); success and "
            "call and backend p50 as in the replay table, on the solver's own problems."
        )
        if note
        else ""
    )
    return _ranked_table(title, df, CLOSED_LOOP_COLUMNS, text)


def failed_jobs_table(res: Results) -> Table | None:
    bad = res.jobs[res.jobs["outcome"] != "done"].sort_values(
        ["scenario", "solver", "profile", "mode"]
    )
    missing = res.missing_jobs
    if bad.empty and not missing:
        return None
    rows = [
        [
            str(r.scenario),
            str(r.solver),
            str(r.profile),
            str(r.mode),
            str(r.outcome),
            (str(r.message).strip().splitlines() or [""])[-1][:160],
        ]
        for r in bad.itertuples()
    ]
    rows += [  # the plan's jobs with no ledger row
        [*(j.split("/")[i] for i in (0, 1, 2, 3)), "not run", "no ledger row; finish with --resume"]
        for j in missing
    ]
    return Table(
        f"Jobs that did not finish: {len(rows)} of the plan's {len(res.planned_jobs)}",
        ["scenario", "solver", "profile", "mode", "outcome", "why (last line)"],
        rows,
        ["l"] * 6,
    )


# ------------------------------------------------------------------ environment


def environment_bullets(res: Results) -> Bullets:
    m = res.meta
    plan = m.get("plan", {})
    dirty = {True: " (with uncommitted changes)", False: "", None: ""}.get(m.get("git_dirty"), "")
    blas = m.get("blas")
    if isinstance(blas, list):
        blas = "; ".join(
            f"{b.get('internal_api')} {b.get('version')} ({b.get('prefix')}, "
            f"{b.get('num_threads')} threads)"
            for b in blas
        )
    items = [
        f"command: `{' '.join(m.get('command', []))}`",
        f"git commit: `{m.get('git_commit')}`{dirty}",
        f"suite: {plan.get('suite')}; repeats: {m.get('repeats')}; warm-up steps: "
        f"{m.get('warmup_steps')} (-1: a whole pass); "
        f"seed: {plan.get('seed')}; timeout: {plan.get('timeout')} s per job; jobs side by side: "
        f"{plan.get('parallel')}",
        f"machine: {m.get('cpu_model')}, {m.get('cpu_count')} CPUs; {m.get('platform')}; Python "
        f"{m.get('python')}",
        f"BLAS / OpenMP (parent process; workers limited to 1 thread): {blas}",
        f"started {m.get('started')}, finished {m.get('finished')}"
        + (" (interrupted)" if m.get("interrupted") else ""),
        "job outcomes: "
        + (
            ", ".join(f"{k} {v}" for k, v in sorted(m.get("outcomes", {}).items()))
            or "none recorded"
        ),
    ]
    if m.get("resumed"):
        items.append(f"resumed {len(m['resumed'])} time(s)")
    items.append(_constraints_line(m.get("constraints")))
    return Bullets(items)


def _constraints_line(c: object) -> str:
    """Whether the run's packages were the tested versions (meta.json ``constraints``)."""
    if not isinstance(c, dict):
        return "package versions: not checked against constraints.txt (older results)"
    if not c.get("file"):
        return "package versions: no constraints.txt beside the code (an installed package)"
    differs = c.get("differs") or {}
    if not differs:
        return f"package versions: as {c['file']} (sha256 {str(c.get('sha256'))[:12]})"
    listed = ", ".join(f"{n} {v[1]} (pinned {v[0]})" for n, v in sorted(differs.items()))
    return f"package versions: {len(differs)} differ from {c['file']}: {listed}"


def packages_table(res: Results) -> Table:
    pk = res.meta.get("packages", {})
    return Table(
        "Package versions",
        ["distribution", "version"],
        [[k, str(v)] for k, v in sorted(pk.items())],
        ["l", "l"],
    )


def solvers_table(res: Results) -> Table:
    sol = res.meta.get("solvers", {})
    used = set(res.jobs["solver"]) | {"reference"}
    rows = [
        [name, ", ".join(d.get("packages", [])), d.get("how", "")]
        for name, d in sorted(sol.items())
        if name in used
    ]
    return Table(
        f"Solvers: {len(rows)}, how each is set up and warm-started",
        ["solver", "packages", "set-up / warm start"],
        rows,
        ["l", "l", "l"],
    )


def _settings_text(d: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(d.items())) or "(solver defaults)"


def tolerance_tables(res: Results) -> list[Table]:
    profs = res.meta.get("profiles", {})
    used = res.profiles
    t1 = Table(
        "Tolerance profiles (solvers/profiles.toml)",
        ["profile", "tolerance", "used in this run"],
        [[p, f"{tol:.0e}", "yes" if p in used else "no"] for p, tol in sorted(profs.items())],
        ["l", "r", "l"],
    )
    sol = res.meta.get("solvers", {})
    names = sorted(set(res.jobs["solver"]) & set(sol))
    rows = [
        [n] + [_settings_text(sol[n].get("settings", {}).get(p, {})) for p in used] for n in names
    ]
    t2 = Table(
        "Tolerance mapping: each profile's parameters per solver",
        ["solver"] + [f"profile {p}" for p in used],
        rows,
        ["l"] * (1 + len(used)),
    )
    return [t1, t2]


def unavailable_table(res: Results) -> Table | None:
    un = res.meta.get("unavailable_solvers", {})
    if not un:
        return None
    return Table(
        f"Solvers not available on this machine: {len(un)}",
        ["solver", "why"],
        [[k, str(v)[:200]] for k, v in sorted(un.items())],
        ["l", "l"],
    )


def scenarios_table(res: Results) -> Table:
    rows = []
    for name in res.scenario_names:
        info = res.meta.get("scenarios", {}).get(name, {})
        sc = res.scenario(name)
        obs = (
            "; ".join(
                f"centre ({', '.join(f'{c * 1e3:g}' for c in o.centre)}) mm, "
                f"r {o.radius * 1e3:g} mm"
                for o in sc.obstacles  # every coordinate: a sphere's z too
            )
            or "none"
        )
        rows.append(
            [
                name,
                str(info.get("steps", sc.steps)),
                f"{sc.control.dt:g}",
                obs,
                f"{sc.weighting.d_min * 1e3:g}",
                sc.weighting.policy,
                str(info.get("sha256", ""))[:12],
            ]
        )
    return Table(
        "Scenarios",
        [
            "scenario",
            "steps",
            "step (s)",
            "obstacles",
            "d_min (mm)",
            "weighting policy",
            "file sha256",
        ],
        rows,
        ["l", "r", "r", "l", "r", "l", "l"],
    )
