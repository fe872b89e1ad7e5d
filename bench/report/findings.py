"""The findings a report opens with, each computed from the results with its numbers.

Every ``Finding`` carries the values behind its sentence (``values``, SI units: seconds,
counts, fractions) so a test can recompute them from the results files, and the anchor
of the table or figure that shows the detail (``link``). Replay findings use the replay
jobs (every solver on the same problems); closed-loop findings use each solver's own run.

"Passes every step" means: every replay job of the solver at that size finished, and
every (step, repeat) solve passed (``bench.results.metrics.passed``: within the profile's
tolerance of the reference, equality and bound residuals too). A *false optimum* is a
step a solver reported ``optimal`` whose answer did not pass. The exact solver is the
yardstick, never a contender for "fastest".
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from bench.results import claims as claims_mod
from bench.results import metrics
from bench.results.reader import Results, pooled

from .document import Heading
from .formats import us
from .groups import EXACT, NETWORK, SolverGroups
from .sections import motion
from .sections import safety as safety_mod

#: at most this many solvers are named in one finding; the rest are counted, with a link
MAX_NAMED = 8


@dataclass(frozen=True)
class Finding:
    """One line of the report's summary.

    Attributes
    ----------
    id : str
        Stable key, e.g. ``fastest_n3_mid``.
    text : str
        The sentence (Markdown inline markup: ``code``, **bold**, [links](#anchor)).
    values : dict
        The numbers behind it (SI units: s, fractions, counts; solver names).
    link : str
        Anchor of the table or figure with the detail ("" when none).
    """

    id: str
    text: str
    values: dict[str, Any] = field(default_factory=dict)
    link: str = ""


def scenario_sizes(res: Results) -> dict[str, int]:
    """Joints n of each scenario of the run, from its reference-driven trajectory (the
    ``q_<i>`` columns that hold values); scenarios without one are left out."""
    out = {}
    for name in res.scenario_names:
        tr = res.trajectory(name)
        if tr is None:
            continue
        out[name] = sum(1 for c in tr.columns if c.startswith("q_") and tr[c].notna().any())
    return out


def _named(items: list[str], link: str) -> str:
    """``a, b, c`` or ``a, ..., h and 3 more (table)``."""
    if len(items) <= MAX_NAMED:
        return ", ".join(items)
    return ", ".join(items[:MAX_NAMED]) + f" and [{len(items) - MAX_NAMED} more]({link})"


def _not_done(res: Results, mode: str, profile: str) -> pd.DataFrame:
    j = res.jobs
    return j[(j["mode"] == mode) & (j["profile"] == profile) & (j["outcome"] != "done")]


def replay_by_solver(res: Results, profile: str, scenarios: list[str]) -> pd.DataFrame:
    """Pooled replay summary (``bench.results.metrics.summarise_steps``) of ``scenarios``, one row
    per solver, with ``complete``: every replay job of the solver there finished and
    ``passes_all``: complete and success rate 1."""
    st = res.replay(profile)
    st = st[st["scenario"].isin(scenarios)]
    summ = metrics.summarise_steps(pooled(st))
    if summ.empty:
        return summ
    undone = _not_done(res, "replay", profile)
    bad = set(undone.loc[undone["scenario"].isin(scenarios), "solver"])
    done = res.replay(profile, "jobs")
    done = done[(done["outcome"] == "done") & done["scenario"].isin(scenarios)]
    n_done = done.groupby("solver")["scenario"].nunique()
    summ["complete"] = [
        s not in bad and int(n_done.get(s, 0)) == len(scenarios) for s in summ["solver"]
    ]
    summ["passes_all"] = summ["complete"] & (summ["success_rate"] >= 1.0)
    return summ


def fastest_native(
    ok: pd.DataFrame, best: Any, where: str, grp: dict[str, str], anchor: str, key: str
) -> Finding:
    """The fastest by native time (the library's own reported solve, else the compiled
    call) among the solvers passing every step (``ok``: ``replay_by_solver`` rows), beside
    the call-time leader ``best``: how much of the call-time ranking is call overhead."""
    nat = ok.sort_values(["p50_time", "solver"]).iloc[0]
    text = (
        f"Fastest passing every step at {where} by native time (the library's own reported "
        f"solve, else the compiled call): **{nat.solver}** ({grp[nat.solver]}), native p50 "
        f"{us(nat.p50_time)} us (its call p50 {us(nat.p50_call_time)} us)"
    )
    if nat.solver != best.solver:
        ratio = best.p50_time / nat.p50_time if nat.p50_time > 0 else float("inf")
        text += (
            f"; the call-time leader {best.solver}'s native p50 is {us(best.p50_time)} us "
            f"({ratio:.1f}x): its lead by call time is call overhead, not solver work"
        )
    return Finding(
        f"fastest_native_{key}",
        text + ".",
        {
            "solver": str(nat.solver),
            "p50_time": float(nat.p50_time),
            "p50_call_time": float(nat.p50_call_time),
            "call_leader": str(best.solver),
        },
        anchor,
    )


def fastest(res: Results, profile: str, groups: SolverGroups, anchor: str) -> list[Finding]:
    """Per problem size: the fastest solver (least p50 per-step call time, what a user pays:
    ``bench.results.metrics.call_time``) that passes every step, with its native p50 beside,
    and the fastest network with its ratio to that solver's call p50."""
    sizes = scenario_sizes(res)
    out = []
    for n in sorted(set(sizes.values())):
        names = [s for s, k in sizes.items() if k == n]
        summ = replay_by_solver(res, profile, names)
        if summ.empty:
            continue
        grp = {s: groups.group_of(s) for s in summ["solver"]}
        summ = summ[[grp[s] != EXACT for s in summ["solver"]]]
        ok = summ[summ["passes_all"]].sort_values(["p50_call_time", "solver"])
        steps = int(summ["steps"].max()) if len(summ) else 0
        which = ", ".join(names) if len(names) <= MAX_NAMED // 2 else f"{len(names)} scenarios"
        where = f"n = {n} ({steps} replay steps of {which}; profile {profile})"
        if ok.empty:
            best = None
            out.append(
                Finding(
                    f"fastest_n{n}_{profile}",
                    f"No solver passes every step at {where}.",
                    {"n": n, "solver": None, "passing": []},
                    anchor,
                )
            )
        else:
            best = ok.iloc[0]
            out.append(
                Finding(
                    f"fastest_n{n}_{profile}",
                    f"Fastest solver passing every step at {where}, by the time a user pays "
                    f"per call: **{best.solver}** ({grp[best.solver]}), call p50 "
                    f"{us(best.p50_call_time)} us, p95 {us(best.p95_call_time)} us per step "
                    f"(native time, the library's own reported solve or the compiled call: p50 "
                    f"{us(best.p50_time)} us)"
                    + f"; {len(ok)} of {len(summ)} solvers pass every step.",
                    {
                        "n": n,
                        "solver": str(best.solver),
                        "p50_call_time": float(best.p50_call_time),
                        "p95_call_time": float(best.p95_call_time),
                        "p50_time": float(best.p50_time),
                        "passing": sorted(ok["solver"]),
                    },
                    anchor,
                )
            )
            out.append(fastest_native(ok, best, where, grp, anchor, f"n{n}_{profile}"))
        nets = summ[[grp[s] == NETWORK for s in summ["solver"]]]
        if nets.empty:
            continue
        nok = nets[nets["passes_all"]].sort_values(["p50_call_time", "solver"])
        if nok.empty:
            top = nets.sort_values(["success_rate", "solver"], ascending=[False, True]).iloc[0]
            out.append(
                Finding(
                    f"fastest_network_n{n}_{profile}",
                    f"No network passes every step at n = {n}; the most successful, "
                    f"**{top.solver}**, passes {top.success_rate:.1%} of its solves.",
                    {"n": n, "solver": str(top.solver), "success_rate": float(top.success_rate)},
                    anchor,
                )
            )
            continue
        net = nok.iloc[0]
        ratio = float(net.p50_call_time / best.p50_call_time) if best is not None else float("nan")
        out.append(
            Finding(
                f"fastest_network_n{n}_{profile}",
                f"Fastest network passing every step at n = {n}: **{net.solver}**, call p50 "
                f"{us(net.p50_call_time)} us"
                + (
                    f", {ratio:.2f} times the call p50 of {best.solver}"
                    if best is not None and best.solver != net.solver
                    else ""
                )
                + ".",
                {
                    "n": n,
                    "solver": str(net.solver),
                    "p50_call_time": float(net.p50_call_time),
                    "ratio": ratio,
                },
                anchor,
            )
        )
    return out


def failed_steps(res: Results, profile: str, anchor: str) -> Finding:
    """Replay steps each solver did not pass (a step counts once, failed in any repeat)."""
    st = res.replay(profile)
    ps = metrics.per_step(st)
    fails = (~ps["passed"]).groupby(ps["solver"]).sum().astype(int)
    total = ps.groupby("solver").size()
    bad = fails[fails > 0]
    order = sorted(bad.index, key=lambda s: (-bad[s], s))
    counts = {str(s): (int(bad[s]), int(total[s])) for s in order}
    if not counts:
        text = f"Every solver passed every replay step it finished (profile {profile})."
    else:
        text = (
            f"{len(counts)} of {len(total)} solvers failed replay steps (profile {profile}; "
            "steps not passed / steps): "
            + _named([f"{s} {f}/{t}" for s, (f, t) in counts.items()], f"#{anchor}")
            + "."
        )
    return Finding(f"failed_steps_{profile}", text, {"failed": counts}, anchor)


def unfinished_jobs(res: Results, anchor: str) -> Finding:
    """The plan's jobs that did not finish: timed out, crashed or raised (ledger rows), or
    never ran (no ledger row: an interrupted run, a folder read mid-run)."""
    bad = res.jobs[res.jobs["outcome"] != "done"].sort_values(["outcome", "solver", "scenario"])
    counts = {str(k): int(v) for k, v in bad["outcome"].value_counts().sort_index().items()}
    missing = res.missing_jobs
    planned = len(res.planned_jobs)
    finished = int((res.jobs["outcome"] == "done").sum())
    if bad.empty and not missing:
        return Finding("unfinished_jobs", f"All {planned} jobs of the plan finished.", {}, anchor)
    parts = []
    if not bad.empty:
        jobs = [f"{r.solver} on {r.scenario} ({r.mode}, {r.outcome})" for r in bad.itertuples()]
        parts.append(
            f"{len(bad)} did not finish ("
            + ", ".join(f"{k} {v}" for k, v in counts.items())
            + "): "
            + _named(jobs, f"#{anchor}")
        )
    if missing:
        never = [_job_text(j) for j in missing]
        parts.append(f"{len(missing)} never ran (no ledger row): " + _named(never, f"#{anchor}"))
    return Finding(
        "unfinished_jobs",
        f"{finished} of the plan's {planned} jobs finished; " + "; ".join(parts) + ".",
        {
            "outcomes": counts,
            "jobs": sorted(bad["job_id"].astype(str)),
            "missing": missing,
            "planned": planned,
            "finished": finished,
        },
        anchor,
    )


def _job_text(job_id: str) -> str:
    """``solver on scenario (mode)`` for a job id ``scenario/solver/profile/mode``."""
    scenario, solver, _profile, mode = job_id.split("/")
    return f"{solver} on {scenario} ({mode})"


def false_optima(res: Results, profile: str, anchor: str) -> Finding:
    """Steps a solver reported ``optimal`` whose answer did not pass, replay and closed loop
    (a step counts once per job, whichever repeats claimed it)."""
    st = res.steps[res.steps["profile"] == profile]
    claim = st[(st["status"] == "optimal") & ~st["passed"]]
    per = claim.drop_duplicates(metrics.RUN_KEYS + ["step"]).groupby("solver").size()
    counts = {str(s): int(per[s]) for s in sorted(per.index, key=lambda s: (-per[s], s))}
    if not counts:
        text = f"No solver claimed a false optimum (profile {profile})."
    else:
        text = (
            f"{len(counts)} solvers claimed false optima (status `optimal`, answer outside the "
            f"tolerance; steps, replay and closed loop, profile {profile}): "
            + _named([f"{s} {c}" for s, c in counts.items()], f"#{anchor}")
            + "."
        )
    return Finding(f"false_optima_{profile}", text, {"false_optima": counts}, anchor)


def closed_loop(res: Results, profile: str, anchor: str) -> Finding | None:
    """Collisions and fallbacks of each solver's own closed loops, summed over scenarios."""
    runs = res.closed_loop(profile, "runs")
    if runs.empty:
        return None
    g = runs.groupby("solver").agg(
        collisions=("collisions", "sum"),
        fallbacks=("fallbacks", "sum"),
        scenarios=("scenario", "nunique"),
    )
    col = {str(s): int(v) for s, v in g["collisions"].items() if v > 0}
    fb = {str(s): int(v) for s, v in g["fallbacks"].items() if v > 0}
    clean = sorted(s for s in g.index if s not in col and s not in fb)
    n_sc = runs["scenario"].nunique()

    def listing(d: dict[str, int]) -> str:
        items = [f"{s} {v}" for s, v in sorted(d.items(), key=lambda kv: (-kv[1], kv[0]))]
        return _named(items, f"#{anchor}") if items else "none"

    judged, possible, disagree = _judged(runs)
    return Finding(
        f"closed_loop_{profile}",
        f"Closed loop (each solver drives its own arm; {n_sc} scenarios, profile {profile}): "
        f"{len(clean)} of {len(g)} solvers had no collision and no fallback. "
        f"Collision steps ({judged}): {listing(col)}. Fallback steps: {listing(fb)}."
        + (f" Possible collisions between steps: {listing(possible)}." if possible else "")
        + (
            f" FAILED CHECK: the judge's clearance differs from the model's on "
            f"{listing(disagree)} steps."
            if disagree
            else ""
        ),
        {"collisions": col, "fallbacks": fb, "clean": clean, "judge_disagreements": disagree},
        anchor,
    )


def _judged(runs: pd.DataFrame) -> tuple[str, dict[str, int], dict[str, int]]:
    """Who counted the collisions (the independent judge, at steps and between them, or
    the model's own clearance for runs the judge could not see), and per solver the
    possible collisions and the judge's disagreements with the model (steps)."""
    if "judge_disagreements" not in runs or runs["judge_disagreements"].isna().all():
        return "the model's own clearance at each step: not judged", {}, {}
    seen = runs.dropna(subset=["judge_disagreements"])
    who = "judged independently, at every step and between steps"
    if len(seen) < len(runs):
        who += f"; {len(runs) - len(seen)} runs not judged, by the model's clearance"

    def per_solver(col: str) -> dict[str, int]:
        t = seen.groupby("solver")[col].sum()
        return {str(k): int(v) for k, v in t.items() if v > 0}

    return who, per_solver("possible_collisions"), per_solver("judge_disagreements")


def safety(res: Results, profile: str, anchor: str) -> Finding | None:
    """Which formulation and which solver keep the arm safe (``bench.report.sections.safety``):
    None unless the closed-loop runs hold a scenario under several formulations."""
    a = safety_mod.analyse(res, profile)
    if a is None:
        return None
    text, values = safety_mod.finding_text(*a)
    return Finding(f"safety_{profile}", text, values, anchor)


def claims_held(verdicts: list[Any], anchor: str) -> Finding:
    """How many of the paper's judged claims hold on the reference-driven run."""
    held = sorted(v.claim.id for v in verdicts if v.match is True)
    failed = sorted(v.claim.id for v in verdicts if v.match is False)
    if not held and not failed:
        return Finding(
            "claims",
            "The paper's claims were not judged: this run holds none of their scenarios as "
            f"shipped ({', '.join(claims_mod.claim_scenarios([v.claim for v in verdicts]))}; "
            f"`python -m bench run --suite {claims_mod.PAPER_SUITE}` runs them).",
            {"held": [], "not_held": []},
            Heading(2, claims_mod.SECTION).anchor,  # no table then: the section's one line
        )
    return Finding(
        "claims",
        f"The paper's reported behaviour: {len(held)} of {len(held) + len(failed)} judged "
        f"claims hold on the reference-driven run; not holding: {', '.join(failed) or 'none'}.",
        {"held": held, "not_held": failed},
        anchor,
    )


def compute(
    res: Results,
    groups: SolverGroups,
    verdicts: list[Any] | None,
    anchors: dict[str, str],
) -> list[Finding]:
    """Every finding of a report, profile by profile, then the jobs and the claims.

    ``anchors``: keys ``solvers``, ``failures``, ``closed_loop``, ``jobs``, ``claims``
    -> the anchors of the tables each kind of finding links to.
    """
    out: list[Finding] = []
    for p in res.profiles:  # safety first: the benchmark's question
        sf = safety(res, p, anchors.get("safety", ""))
        if sf is not None:
            out.append(sf)
    for p in res.profiles:
        out += fastest(res, p, groups, anchors["solvers"])
        out.append(failed_steps(res, p, anchors["failures"]))
        out.append(false_optima(res, p, anchors["failures"]))
        cl = closed_loop(res, p, anchors["closed_loop"])
        if cl is not None:
            out.append(cl)
    out.append(unfinished_jobs(res, anchors["jobs"]))
    mq = motion.finding_text(res)
    if mq is not None:
        out.append(Finding("motion_quality", *mq, anchors.get("motion", motion.ANCHOR)))
    if verdicts:
        out.append(claims_held(verdicts, anchors["claims"]))
    return out


def as_text(f: Finding) -> str:
    """The finding's sentence with a link to its detail."""
    return f.text + (f" [detail](#{f.link})" if f.link else "")
