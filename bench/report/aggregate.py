"""Tables that stay one screen long at any number of scenarios: solver x scenario-group
matrices (success, p50; p95 and max on demand) and the one-row-per-solver overview.

A scenario's *family* is the ``family`` its meta.json entry records (generated scenarios),
else its case (the name without the ``_free`` suffix, as ``Results.case_groups``); its
*size* is its joint count n (``findings.scenario_sizes``). Replay steps of the scenarios
of one column are pooled (``bench.results.reader.pooled``) before
``bench.results.metrics.summarise_steps``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd

from bench.results import metrics
from bench.results.reader import FREE_SUFFIX, Results, pooled

from .document import Table
from .findings import scenario_sizes
from .formats import count, pct, ratio, us
from .groups import SolverGroups


def scenario_family(res: Results, name: str) -> str:
    """The family of scenario ``name`` (see the module docstring)."""
    fam = res.meta.get("scenarios", {}).get(name, {}).get("family")
    if fam:
        return str(fam)
    return name[: -len(FREE_SUFFIX)] if name.endswith(FREE_SUFFIX) else name


def columns(res: Results) -> dict[str, list[str]]:
    """Column label -> its scenarios: one per family, one per size (when there are
    several), and ``all``."""
    out: dict[str, list[str]] = {}
    for name in res.scenario_names:
        out.setdefault(f"family {scenario_family(res, name)}", []).append(name)
    sizes = scenario_sizes(res)
    if len(set(sizes.values())) > 1:  # one size: its column would repeat "all"
        for n in sorted(set(sizes.values())):
            out[f"n = {n}"] = [s for s in res.scenario_names if sizes.get(s) == n]
    out["all"] = list(res.scenario_names)
    return out


def _summaries(res: Results, profile: str, cols: dict[str, list[str]]) -> dict[str, pd.DataFrame]:
    st = res.replay(profile)
    out = {}
    for label, names in cols.items():
        sel = st[st["scenario"].isin(names)]
        out[label] = (
            metrics.summarise_steps(pooled(sel)).set_index("solver")
            if not sel.empty
            else pd.DataFrame()
        )
    return out


#: matrix statistics: column of ``summarise_steps`` -> (title word, format)
STATS: dict[str, tuple[str, Callable]] = {
    "success_rate": ("success", pct),
    "p50_call_time": ("p50 call time (us, what a user pays)", us),
    "p95_call_time": ("p95 call time (us)", us),
    "p50_time": (
        "p50 native time (us: the library's own reported solve, else the compiled call)",
        us,
    ),
    "p95_time": ("p95 native time (us)", us),
    "max_time": ("max native time (us)", us),
}


def matrices(
    res: Results, profile: str, groups: SolverGroups, stats: list[str], anchor_prefix: str
) -> list[Table]:
    """One solver x (family, size, all) table per statistic of ``stats`` (replay)."""
    cols = columns(res)
    summ = _summaries(res, profile, cols)
    solvers = groups.by_group(res.jobs.loc[res.jobs["profile"] == profile, "solver"])
    out = []
    for stat in stats:
        word, fmt = STATS[stat]
        rows = []
        for g, names in solvers.items():
            for s in names:
                cells = []
                for label in cols:
                    d = summ[label]
                    v = d[stat].get(s, np.nan) if stat in d else np.nan
                    cells.append(fmt(v))
                rows.append([s, g] + cells)
        out.append(
            Table(
                f"Replay {word}, profile {profile}: solver x scenario family and size "
                f"({', '.join(f'{k}: {len(v)} scenarios' for k, v in cols.items())})",
                ["solver", "group"] + list(cols),
                rows,
                ["l", "l"] + ["r"] * len(cols),
                anchor=f"{anchor_prefix}-{stat.replace('_', '-')}-{profile}",
            )
        )
    return out


def overview(
    res: Results,
    profile: str,
    groups: SolverGroups,
    anchor: str,
    false_optima: dict[str, int],
) -> Table:
    """One row per solver: its group and front end, replay success, call p50 / p95 / p99 /
    max / SGM ratio (the ranking), native p50 / SGM ratio
    over every scenario, false optima, closed-loop collisions and fallbacks, unfinished
    jobs; sorted by group, then call-time SGM ratio."""
    st = res.replay(profile)
    summ = metrics.summarise_steps(pooled(st)).set_index("solver") if not st.empty else None
    runs = res.closed_loop(profile, "runs")
    cl = runs.groupby("solver")[["collisions", "fallbacks"]].sum()
    jobs = res.jobs[res.jobs["profile"] == profile]
    undone = jobs[jobs["outcome"] != "done"].groupby("solver").size()
    rows = []
    for g, names in groups.by_group(jobs["solver"]).items():

        def key(s: str) -> tuple[float, str]:
            v = summ["sgm_call_ratio"].get(s, np.nan) if summ is not None else np.nan
            return (np.inf if not np.isfinite(v) else float(v), s)

        for s in sorted(names, key=key):

            def val(c: str, s: str = s) -> float:
                if summ is None or s not in summ.index:
                    return np.nan
                return float(summ[c].to_numpy(dtype=float)[summ.index.get_loc(s)])

            rows.append(
                [
                    s,
                    g,
                    groups.split(s)[0],
                    pct(val("success_rate")),
                    us(val("p50_call_time")),
                    us(val("p95_call_time")),
                    us(val("p99_call_time")),
                    us(val("max_call_time")),
                    ratio(val("sgm_call_ratio")),
                    us(val("p50_time")),
                    us(val("p50_front_end_time")),
                    ratio(val("sgm_ratio")),
                    str(false_optima.get(s, 0)),
                    count(cl["collisions"].get(s, np.nan)),
                    count(cl["fallbacks"].get(s, np.nan)),
                    str(int(undone.get(s, 0))),
                ]
            )
    return Table(
        f"Solvers at a glance, profile {profile}: replay over every scenario, closed-loop "
        "totals; by group, then call-time SGM ratio (the time a user pays)",
        [
            "solver",
            "group",
            "front end",
            "success",
            "call p50 (us)",
            "call p95 (us)",
            "call p99 (us)",
            "call max (us)",
            "call SGM ratio",
            "native p50 (us)",
            "front end p50 (us)",
            "native SGM ratio",
            "false optima",
            "collisions",
            "fallbacks",
            "jobs not done",
        ],
        rows,
        ["l", "l", "l"] + ["r"] * 13,
        "success, call p50 / p95 / p99 / max (what a user pays per step; the tail is what a "
        "controller's deadline meets), call SGM ratio (the ranking), native p50 (the "
        "library's own reported solve time, else the compiled call), front end p50 and both "
        "SGM ratios as in the full replay "
        "tables; false "
        "optima: steps (replay and closed loop) reported `optimal` whose answer was outside "
        "the tolerance; collisions, fallbacks: steps, summed over the solver's closed loops "
        "(- : no closed loop).",
        anchor=anchor,
    )
