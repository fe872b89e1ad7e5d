"""The report's formulation section: the same scenarios and solvers under each formulation.

A run with the formulation axis (``python -m bench run --formulation ...`` or the
``formulations`` suite) holds each base scenario under several kinds (``fuzzy_weighting``,
``velocity_damper``, ``both``; docs/MODEL.md and ``scenarios.formulation``). This section
puts them side by side, per profile:

- an overview per (base scenario, kind): how many solvers' closed loops collided, fell
  back, and the least clearance over them;
- closed loop per (base scenario, solver) x kind: min clearance (mm), collisions, max path
  error (mm), joint-velocity smoothness (the largest change of a joint's velocity between
  consecutive steps, max_k,i |dq_k,i - dq_k-1,i| / dt, deg/s), fallbacks and the p50
  per-step solve time on the solver's own problems (us);
- replay per (base scenario, solver): success and p50 per kind, and the p50 ratio of each
  kind with rows to ``fuzzy_weighting`` (the cost of the rows on the same path).

Every figure comes from the stored runs, trajectories and ``bench.results.metrics`` summaries.
A run without the axis (one kind per base scenario) gets no section.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pandas as pd

from bench.results.reader import Results
from scenarios import FORMULATIONS as KINDS

from ..document import Block, Heading, Para, Table
from ..formats import NA, count, mm, pct, ratio, us
from ..writer import Writer

#: the kind a scenario has when meta.json records none (results from before the axis)
DEFAULT_KIND = "fuzzy_weighting"


def kind_of(res: Results, scenario: str) -> tuple[str, str]:
    """(base scenario, formulation kind) of a scenario of the run: the kind meta.json
    records for it, else the ``@kind`` suffix of its name, else ``fuzzy_weighting``."""
    base, _, suffix = scenario.partition("@")
    recorded = res.meta.get("scenarios", {}).get(scenario, {}).get("formulation")
    return base, str(recorded or suffix or DEFAULT_KIND)


def axis(res: Results) -> pd.DataFrame:
    """One row per scenario of the run: ``scenario, base, kind``; only the base scenarios
    that appear under more than one kind (empty frame: the run has no formulation axis)."""
    rows = [(s, *kind_of(res, s)) for s in res.scenario_names]
    df = pd.DataFrame(rows, columns=["scenario", "base", "kind"])
    if df.empty:
        return df
    several = df.groupby("base")["kind"].transform("nunique") > 1
    return df[several].reset_index(drop=True)


def smoothness(traj: pd.DataFrame | None) -> float:
    """The largest change of a joint's velocity between consecutive steps, rad/s:
    max over k, i of |dq_k,i - dq_k-1,i| / dt (``dq_<i>`` the applied increments, rad; dt
    from the ``t`` column, s). NaN without a trajectory or with fewer than two steps."""
    if traj is None or len(traj) < 2:
        return math.nan
    cols = sorted(
        (c for c in traj.columns if re.fullmatch(r"dq_\d+", str(c))), key=lambda c: int(c[3:])
    )
    t = traj["t"].to_numpy(dtype=float)
    dt = float(np.median(np.diff(t)))
    if not cols or not dt > 0:
        return math.nan
    dq = traj[cols].to_numpy(dtype=float)
    return float(np.nanmax(np.abs(np.diff(dq, axis=0)))) / dt


def closed_loop_frame(res: Results, profile: str) -> pd.DataFrame:
    """One row per (base, solver, kind) of the closed-loop jobs at ``profile``: the run's
    ``min_clearance, collisions, max_path_error, fallbacks`` (runs table, SI), its
    ``smoothness`` (rad/s) and ``p50_time`` (s, on its own problems: the p50 call time,
    what a user pays per step, ``bench.results.metrics.call_time``)."""
    ax = axis(res)
    runs = res.runs
    if ax.empty or runs.empty:
        return pd.DataFrame()
    runs = res.closed_loop(profile, "runs").merge(ax, on="scenario")
    sel = res.closed_loop(profile, "summary")
    p50 = {
        (str(sc), str(so)): float(t)
        for sc, so, t in zip(sel["scenario"], sel["solver"], sel["p50_call_time"])
    }
    keys = [(str(sc), str(so)) for sc, so in zip(runs["scenario"], runs["solver"])]
    out = runs.assign(
        smoothness=[smoothness(res.trajectory(sc, so, profile, "closed_loop")) for sc, so in keys],
        p50_time=[p50.get(k, math.nan) for k in keys],
    )
    return out.reset_index(drop=True)


def replay_frame(res: Results, profile: str) -> pd.DataFrame:
    """The replay summaries (``bench.results.metrics.summarise_steps``) at ``profile`` of the
    scenarios on the axis, with their ``base`` and ``kind``."""
    ax = axis(res)
    summ = res.summary
    if ax.empty or summ.empty:
        return pd.DataFrame()
    s = res.replay(profile, "summary")
    return s.merge(ax, on="scenario").reset_index(drop=True)


def _kinds(df: pd.DataFrame) -> list[str]:
    present = set(df["kind"])
    return [k for k in KINDS if k in present] + sorted(present - set(KINDS))


def _deg(x: float) -> str:
    return f"{math.degrees(float(x)):.3f}" if np.isfinite(x) else NA


def overview_table(cl: pd.DataFrame, profile: str) -> Table:
    """Per (base, kind): solvers, collision-free solvers, collision steps, solvers with
    fallbacks, least min clearance over solvers."""
    rows = []
    order = _kinds(cl)
    groups = [(str(b), str(k), g) for (b, k), g in cl.groupby(["base", "kind"])]
    for base, kind, g in sorted(groups, key=lambda x: (x[0], order.index(x[1]))):
        rows.append(
            [
                str(base),
                str(kind),
                count(len(g)),
                count((g["collisions"] == 0).sum()),
                count(g["collisions"].sum()),
                count((g["fallbacks"] > 0).sum()),
                mm(g["min_clearance"].min()),
                mm(g["min_clearance"].median()),
            ]
        )
    return Table(
        f"Formulations, closed loop, profile {profile}: collisions per formulation over the "
        "solvers",
        [
            "scenario",
            "formulation",
            "solvers",
            "collision-free",
            "collision steps (all solvers)",
            "solvers with fallbacks",
            "min clearance (mm)",
            "median of min clearance (mm)",
        ],
        rows,
        ["l", "l", "r", "r", "r", "r", "r", "r"],
        "collision-free: solvers whose closed loop kept every link outside every obstacle; "
        "collision steps: steps with a link inside an obstacle, summed over solvers; min "
        "clearance: least link-obstacle distance over the solvers' runs.",
    )


def closed_loop_table(cl: pd.DataFrame, base: str, profile: str) -> Table:
    """Per solver x kind (rows grouped by solver) for one base scenario."""
    g = cl[cl["base"] == base]
    order = _kinds(cl)
    g = g.assign(_k=g["kind"].map(order.index)).sort_values(["solver", "_k"])
    r: Any  # one row of the frame
    rows = []
    for r in g.itertuples():
        rows.append(
            [
                str(r.solver),
                str(r.kind),
                mm(r.min_clearance),
                count(r.collisions),
                mm(r.max_path_error),
                _deg(r.smoothness),
                count(r.fallbacks),
                us(r.p50_time),
            ]
        )
    return Table(
        f"{base}, closed loop, profile {profile}: each solver under each formulation",
        [
            "solver",
            "formulation",
            "min clearance (mm)",
            "collisions",
            "path err max (mm)",
            "max velocity change (deg/s)",
            "fallbacks",
            "call p50 (us)",
        ],
        rows,
        ["l", "l", "r", "r", "r", "r", "r", "r"],
        "max velocity change: the largest change of a joint's velocity between consecutive "
        "steps (smaller is smoother); fallbacks: steps whose answer was not applied; call p50: "
        "median per-step call time (what a user pays, the library's front end included) on "
        "the solver's own problems.",
    )


def replay_table(rp: pd.DataFrame, base: str, profile: str) -> Table:
    """Per solver: success and p50 under each kind, and each row-carrying kind's p50 over
    the fuzzy_weighting p50 (the same path, with and without the rows)."""
    g = rp[rp["base"] == base]
    order = _kinds(rp)
    with_rows = [k for k in order if k != DEFAULT_KIND]
    header = ["solver"]
    for k in order:
        header += [f"success {k}", f"call p50 {k} (us)"]
    if DEFAULT_KIND in order:
        header += [f"p50 {k} / {DEFAULT_KIND}" for k in with_rows]
    rows = []
    r: Any  # one summary row
    for solver, s in g.groupby("solver", sort=True):
        by: dict[str, Any] = {str(r.kind): r for r in s.itertuples()}
        row = [str(solver)]
        for k in order:
            r = by.get(k)
            row += [pct(r.success_rate), us(r.p50_call_time)] if r is not None else [NA, NA]
        if DEFAULT_KIND in order:
            ref = by.get(DEFAULT_KIND)
            for k in with_rows:
                r = by.get(k)
                if r is None or ref is None or not ref.p50_call_time > 0:
                    row.append(NA)
                else:
                    row.append(ratio(r.p50_call_time / ref.p50_call_time))
        rows.append(row)
    return Table(
        f"{base}, replay, profile {profile}: every solver on the reference's sequence of each "
        "formulation",
        header,
        rows,
        None,
        "success: share of solves within the profile's tolerance of the reference (error, "
        "equality, bound and row residuals); p50: median per-step call time (what a user "
        "pays); the ratios: "
        "p50 with the velocity-damper rows over p50 without them (each formulation replays "
        "its own reference-driven sequence of the same path).",
    )


def blocks(res: Results) -> list[Block]:
    """The formulation section's blocks (empty when the run has no formulation axis)."""
    ax = axis(res)
    if ax.empty:
        return []
    blocks: list[Block] = [
        Heading(2, "Formulations side by side"),
        Para(
            "The same scenarios and solvers with obstacle avoidance posed three ways: "
            "`fuzzy_weighting` (the paper: the fuzzy rules move the cost's weights), "
            "`velocity_damper` (uniform weights, one inequality row per link-obstacle pair "
            "limiting how fast the clearance may shrink) and `both` (the weighting and the "
            "rows); docs/MODEL.md. Scenarios: "
            + ", ".join(f"`{s}` ({k})" for s, k in zip(ax["scenario"], ax["kind"]))
            + "."
        ),
    ]
    for p in res.profiles:
        cl = closed_loop_frame(res, p)
        if not cl.empty:
            blocks.append(overview_table(cl, p))
            blocks += [closed_loop_table(cl, b, p) for b in dict.fromkeys(cl["base"])]
        rp = replay_frame(res, p)
        if not rp.empty:
            blocks += [replay_table(rp, b, p) for b in dict.fromkeys(rp["base"])]
    return blocks


def section(w: Writer) -> None:
    """The formulation kinds side by side (``build.SECTIONS``); nothing for a run with
    one kind per scenario."""
    w.add(*blocks(w.res))
