"""Which formulation, and which solver, keeps the arm safe: the ``safety`` suite's figures.

From a run's closed-loop jobs under several formulations (``bench.plan.formulations``; the
``safety`` suite): per formulation and solver, the share of scenarios that finish
collision-free (the runs table's ``collisions``: the independent judge's count, at every
step and between steps, ``bench.results.judge``), the least clearance (swept where judged), the
path error (p50 and max over the scenarios' largest errors), fallback and infeasible steps
and the p50 call time per step; per solver, its refused answers (steps whose answer the
loop did not apply: the fallback ran) and the *refusal collisions*: runs with refused
answers that collide where the exact reference on the same scenario and formulation does
not (the refusals, not the formulation, are then the cause).

The path-error goal: the largest path error is at most ``PATH_GOAL`` (1 mm) wherever the
scenario's obstacle-free twin (the same scenario without obstacles, driven by the
reference) clears every obstacle by at least the formulation's d_s. The twin is rebuilt
from the scenario the results folder kept and judged with the judge's own distances, at
its steps; where the folder holds no scenario the goal is not computable for it, and the
report says so.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pandas as pd

from bench.results.reader import Results

from ...errors import ReportError
from ..document import Block, Heading, Para, Table
from ..formats import NA, mm, pct, us
from ..writer import Writer
from .formulations import kind_of

#: the path-error goal where the free twin clears every obstacle by d_s (m)
PATH_GOAL = 1e-3
#: the section's heading (its anchor: ``ANCHOR``)
HEADING = "Safety by formulation and solver"
ANCHOR = Heading(2, HEADING).anchor
#: the exact solver every other's collisions are compared with
REFERENCE = "reference"


def runs_frame(res: Results, profile: str) -> pd.DataFrame:
    """One row per closed-loop run at ``profile``: the runs table's columns with the
    run's ``base`` scenario and formulation ``kind``, its ``infeasible`` steps (status
    ``infeasible``) and ``p50_call_time`` (s) from the steps table. Empty when the run has
    no closed-loop job."""
    runs = res.runs
    if runs.empty:
        return pd.DataFrame()
    runs = res.closed_loop(profile, "runs").copy()
    if runs.empty:
        return pd.DataFrame()
    kinds = [kind_of(res, str(s)) for s in runs["scenario"]]
    runs["base"] = [b for b, _ in kinds]
    runs["kind"] = [k for _, k in kinds]
    st = res.closed_loop(profile)
    g = st.groupby(["scenario", "solver"])
    infeasible = (st["status"] == "infeasible").groupby([st["scenario"], st["solver"]]).sum()
    p50 = g["call_time"].median()
    keys = list(zip(runs["scenario"], runs["solver"]))
    runs["infeasible"] = [int(infeasible.get(k, 0)) for k in keys]
    runs["p50_call_time"] = [float(p50.get(k, math.nan)) for k in keys]
    return runs.reset_index(drop=True)


def several_formulations(frame: pd.DataFrame) -> bool:
    """True when the closed-loop runs hold some base scenario under two or more kinds."""
    return not frame.empty and bool((frame.groupby("base")["kind"].nunique() > 1).any())


def _least_clearance(g: pd.DataFrame) -> float:
    swept = g["min_clearance_swept"].astype(float)
    vals = swept.where(swept.notna(), g["min_clearance"].astype(float))
    return float(vals.min())


def by_formulation(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per (kind, solver): ``scenarios``, ``collision_free`` (count), ``share``,
    ``least_clearance`` (m), ``p50_path_error`` / ``max_path_error`` (m, over the runs'
    largest errors), ``fallbacks`` and ``infeasible`` (steps), ``p50_call_time`` (s, the
    median of the runs' p50)."""
    rows = []
    for (kind, solver), g in frame.groupby(["kind", "solver"], sort=False):
        free = int((g["collisions"] == 0).sum())
        rows.append(
            {
                "kind": kind,
                "solver": solver,
                "scenarios": len(g),
                "collision_free": free,
                "share": free / len(g),
                "least_clearance": _least_clearance(g),
                "p50_path_error": float(g["max_path_error"].median()),
                "max_path_error": float(g["max_path_error"].max()),
                "fallbacks": int(g["fallbacks"].sum()),
                "infeasible": int(g["infeasible"].sum()),
                "p50_call_time": float(g["p50_call_time"].median()),
            }
        )
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    order = list(dict.fromkeys(frame["kind"]))
    out["_k"] = out["kind"].map(order.index)
    out["_r"] = out["solver"] != REFERENCE
    return out.sort_values(["_k", "_r", "solver"]).drop(columns=["_k", "_r"])


def refusals(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per solver: ``runs``, ``refused`` (steps whose answer was refused),
    ``runs_refused`` (runs with any), ``refusal_collisions`` (runs with refusals that
    collide where the reference's run of the same scenario, same kind, does not) and
    ``collisions_unexplained`` (colliding runs without refusals where the reference is
    clear: the solver's accepted answers drove it there)."""
    ref = frame[frame["solver"] == REFERENCE].set_index("scenario")["collisions"]
    rows = []
    for solver, g in frame.groupby("solver", sort=True):
        ref_clear = g["scenario"].map(lambda s: bool(s in ref.index and ref[s] == 0))
        hit = g["collisions"] > 0
        refused = g["fallbacks"] > 0
        rows.append(
            {
                "solver": solver,
                "runs": len(g),
                "refused": int(g["fallbacks"].sum()),
                "runs_refused": int(refused.sum()),
                "refusal_collisions": int((hit & refused & ref_clear).sum()),
                "collisions_unexplained": int((hit & ~refused & ref_clear).sum()),
            }
        )
    return pd.DataFrame(rows)


#: twin clearances already computed in this process, by the scenario's text (content)
_TWINS: dict[str, float] = {}


def twin_clearance(sc: Any) -> float:
    """The least clearance (m) of ``sc``'s obstacle-free twin, driven by the reference,
    to ``sc``'s obstacles, at its steps, by the judge's distances; +inf without obstacles."""
    import scenarios
    import solvers
    from bench.results.judge import body_of, link_clearances

    key = str(getattr(sc, "text", "") or "")
    if key and key in _TWINS:
        return _TWINS[key]
    body = body_of(sc)
    if body.centres.shape[0] == 0:
        return math.inf
    twin = dataclasses.replace(sc, obstacles=())
    tr = scenarios.simulate(twin, solvers.make(REFERENCE))
    qs = np.array([s.q for s in tr.steps] + [tr.final_q], dtype=float)
    d = link_clearances(body.batch_ends(qs), body.link_radius, body.centres, body.radii)
    out = float(np.min(d))
    if key:
        _TWINS[key] = out
    return out


def path_goal(
    res: Results, frame: pd.DataFrame, twins: dict[str, float | None] | None = None
) -> dict[str, Any]:
    """The path-error goal per kind: ``eligible`` scenarios (twin clearance >= d_s),
    ``runs`` and ``met`` (runs there with max path error <= ``PATH_GOAL``) per solver;
    ``not_computable`` lists the base scenarios without a kept scenario (or whose twin
    could not be driven), with the reason.

    ``twins``: base scenario -> twin clearance (m) or None, when already known (tests,
    or a caller that computed them); else computed here (one reference loop each).
    """
    twins = dict(twins or {})
    missing: dict[str, str] = {}
    d_s: dict[str, float] = {}
    first = frame.drop_duplicates("base").set_index("base")["scenario"]
    for base in dict.fromkeys(frame["base"]):
        sc = _scenario(res, str(first[base]))  # any variant: same arm, obstacles and d_s
        if sc is None:
            missing[base] = "the results folder keeps no scenario file for it"
            twins[base] = None
            continue
        d_s[base] = float(sc.formulation.safety_distance)
        if base not in twins:
            try:
                twins[base] = twin_clearance(sc)
            except Exception as exc:  # a twin the model refuses: reported, never guessed
                missing[base] = f"its obstacle-free twin could not be driven ({exc})"
                twins[base] = None
    per_kind: dict[str, Any] = {}
    for kind, g in frame.groupby("kind", sort=False):
        ok = [
            b
            for b in dict.fromkeys(g["base"])
            if twins.get(b) is not None and float(twins[b] or 0) >= d_s.get(b, math.inf)
        ]
        sel = g[g["base"].isin(ok)]
        per_solver = {
            str(s): (int((h["max_path_error"] <= PATH_GOAL).sum()), len(h))
            for s, h in sel.groupby("solver")
        }
        per_kind[str(kind)] = {"eligible": len(ok), "met": per_solver}
    return {"per_kind": per_kind, "not_computable": missing}


def _scenario(res: Results, name: str) -> Any:
    try:
        return res.scenario(name)
    except ReportError:  # no kept file, or one this checkout cannot load: not computable
        return None


def _cell_share(r: Any) -> str:
    return f"{pct(r.share)} ({r.collision_free}/{r.scenarios})"


def table(by: pd.DataFrame) -> Table:
    """The per-formulation, per-solver table (``by_formulation``)."""
    rows = [
        [
            f"`{r.kind}`",
            r.solver,
            _cell_share(r),
            mm(r.least_clearance),
            mm(r.p50_path_error),
            mm(r.max_path_error),
            str(r.fallbacks),
            str(r.infeasible),
            us(r.p50_call_time) if np.isfinite(r.p50_call_time) else NA,
        ]
        for r in by.itertuples()
    ]
    return Table(
        "Collision-free share, clearance, path error, fallbacks and time per formulation",
        [
            "formulation",
            "solver",
            "collision-free",
            "least clearance (mm)",
            "path error p50 (mm)",
            "path error max (mm)",
            "fallback steps",
            "infeasible steps",
            "p50 call time (us)",
        ],
        rows,
    )


def finding_text(
    by: pd.DataFrame, ref: pd.DataFrame, goal: dict[str, Any] | None
) -> tuple[str, dict[str, Any]]:
    """The finding's sentence and values: per kind the reference's collision-free share,
    least clearance and path error, and how many solvers finish every scenario clear;
    then the solvers whose refusals caused collisions; then the path goal."""
    parts: list[str] = []
    kinds: dict[str, Any] = {}
    values: dict[str, Any] = {"kinds": kinds, "refusals": {}, "path_goal": goal}
    for kind, g in by.groupby("kind", sort=False):
        r = g[g["solver"] == REFERENCE]
        all_clear = sorted(g.loc[g["share"] >= 1.0, "solver"])
        kinds[str(kind)] = {
            "reference_share": float(r["share"].iloc[0]) if len(r) else math.nan,
            "all_clear": all_clear,
            "solvers": len(g),
            "least_clearance": float(g["least_clearance"].min()),
            "fallbacks": int(g["fallbacks"].sum()),
            "infeasible": int(g["infeasible"].sum()),
        }
        head = (
            f"`{kind}`: the reference finishes {_cell_share(r.iloc[0])} collision-free "
            f"(least clearance {mm(float(r['least_clearance'].iloc[0]))} mm, path error p50 "
            f"{mm(float(r['p50_path_error'].iloc[0]))} / max "
            f"{mm(float(r['max_path_error'].iloc[0]))} mm)"
            if len(r)
            else f"`{kind}`: no reference run"
        )
        parts.append(f"{head}; {len(all_clear)} of {len(g)} solvers clear on every scenario")
    text = "Safety (closed loop, judged collisions): " + "; ".join(parts) + "."
    bad = ref[ref["refusal_collisions"] > 0]
    values["refusals"] = {
        str(r.solver): (int(r.refused), int(r.refusal_collisions)) for r in ref.itertuples()
    }
    if bad.empty:
        text += " No refused answer led to a collision the reference avoids."
    else:
        text += (
            " Refused answers that led to collisions the reference avoids (runs): "
            + (", ".join(f"{r.solver} {r.refusal_collisions}" for r in bad.itertuples()))
            + "."
        )
    if goal is not None:
        text += " " + goal_text(goal)
    return text, values


def goal_text(goal: dict[str, Any]) -> str:
    """The path-error goal in one sentence (``path_goal``)."""
    parts = []
    for kind, v in goal["per_kind"].items():
        ref = v["met"].get(REFERENCE)
        if not v["eligible"]:
            parts.append(f"`{kind}`: no scenario whose twin clears by d_s")
        elif ref is None:
            parts.append(f"`{kind}`: {v['eligible']} eligible, no reference run")
        else:
            parts.append(f"`{kind}`: reference {ref[0]}/{ref[1]}")
    text = f"Path error <= {mm(PATH_GOAL)} mm where the obstacle-free twin clears by d_s: " + (
        "; ".join(parts)
    )
    if goal["not_computable"]:
        text += (
            f"; not computable for {len(goal['not_computable'])} scenarios ("
            + "; ".join(sorted(set(goal["not_computable"].values())))
            + ")"
        )
    return text + "."


def blocks(by: pd.DataFrame, ref: pd.DataFrame, goal: dict[str, Any] | None) -> list[Block]:
    """The report's safety section: the table, the refusals, the path goal."""
    blocks: list[Block] = [
        Heading(2, HEADING),
        Para(
            "Closed loop, each solver driving its own arm; collisions judged independently "
            "at every step and between steps (a scenario is collision-free when no motion "
            "of its run collides); least clearance swept; path error over the scenarios' "
            "largest errors; p50 call time per step."
        ),
        table(by),
        Para(
            "Refused answers per solver (steps whose answer was not applied), and runs "
            "where they led to a collision the reference avoids on the same scenario."
        ),
        Table(
            "Refused answers per solver",
            ["solver", "runs", "refused steps", "runs with refusals", "refusal collisions"],
            [
                [
                    r.solver,
                    str(r.runs),
                    str(r.refused),
                    str(r.runs_refused),
                    str(r.refusal_collisions),
                ]
                for r in ref.itertuples()
            ],
        ),
    ]
    if goal is not None:
        blocks.append(Para(goal_text(goal)))
    return blocks


def analyse(
    res: Results, profile: str, twins: dict[str, float | None] | None = None
) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, Any]] | None:
    """(``by_formulation``, ``refusals``, ``path_goal``) of the closed-loop runs at
    ``profile``, or None when they do not hold a scenario under several formulations."""
    frame = runs_frame(res, profile)
    if not several_formulations(frame):
        return None
    return by_formulation(frame), refusals(frame), path_goal(res, frame, twins)


def section(w: Writer) -> None:
    """The report section (``build.SECTIONS``), per profile; nothing
    for a run without several formulations."""
    for p in w.res.profiles:
        a = analyse(w.res, p)
        if a is not None:
            w.add(*blocks(*a))
