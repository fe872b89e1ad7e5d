"""A focused report: the results restricted to some solvers, scenarios or scenario families.

The reference-driven trajectories (the paper figures' source) are kept for every selected
scenario whatever the solver selection; summaries (SGM ratios, "fastest") are then
relative to the selected solvers only, which the report's title says.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import pandas as pd

from bench.plan.suites import Job
from bench.results.reader import SOURCE, Results

from ..errors import ReportError
from .aggregate import scenario_family
from .groups import SolverGroups


def select(
    res: Results,
    groups: SolverGroups,
    solvers: Sequence[str] = (),
    scenarios: Sequence[str] = (),
    families: Sequence[str] = (),
) -> Results:
    """``res`` restricted to the named solvers (a solver name or a solver group such as
    ``active-set`` or ``network``), scenarios and scenario families; empty = all.

    Raises
    ------
    ReportError
        When a name matches nothing in the results (the message lists the valid ones).
    """
    all_solvers = sorted(res.jobs["solver"].unique())
    all_groups = sorted({groups.group_of(s) for s in all_solvers})
    keep_solvers = set(all_solvers)
    if solvers:
        keep_solvers = set()
        for s in solvers:
            hit = [x for x in all_solvers if x == s or groups.group_of(x) == s]
            if not hit:
                raise ReportError(
                    f"--solver {s!r}: not in the results; solvers: {', '.join(all_solvers)}; "
                    f"groups: {', '.join(all_groups)}"
                )
            keep_solvers |= set(hit)
    keep_sc = set(res.scenario_names)
    if scenarios:
        bad = [s for s in scenarios if s not in keep_sc]
        if bad:
            raise ReportError(
                f"--scenario {bad[0]!r}: not in the results; scenarios: "
                f"{', '.join(res.scenario_names)}"
            )
        keep_sc = set(scenarios)
    if families:
        fams = {n: scenario_family(res, n) for n in res.scenario_names}
        bad = [f for f in families if f not in fams.values()]
        if bad:
            raise ReportError(
                f"--family {bad[0]!r}: not in the results; families: "
                f"{', '.join(sorted(set(fams.values())))}"
            )
        keep_sc &= {n for n, f in fams.items() if f in families}
    if not keep_sc:
        raise ReportError("the selection leaves no scenario (--scenario and --family disjoint)")

    def pick(df: pd.DataFrame, source_too: bool = False) -> pd.DataFrame:
        if df.empty:
            return df
        sel = df["scenario"].isin(keep_sc)
        ok = df["solver"].isin(keep_solvers)
        if source_too:
            ok |= (
                (df["solver"] == SOURCE[0])
                & (df["profile"] == SOURCE[1])
                & (df["mode"] == SOURCE[2])
            )
        return df[sel & ok].reset_index(drop=True)

    meta = dict(res.meta)
    meta["scenarios"] = {k: v for k, v in res.meta.get("scenarios", {}).items() if k in keep_sc}
    if "jobs" in (res.meta.get("plan") or {}):  # the plan's jobs of the selection only
        planned = [Job.from_id(j) for j in res.meta["plan"]["jobs"]]
        meta["plan"] = {
            **res.meta["plan"],
            "jobs": [
                j.job_id for j in planned if j.scenario in keep_sc and j.solver in keep_solvers
            ],
        }
    return dataclasses.replace(
        res,
        meta=meta,
        jobs=pick(res.jobs),
        steps=pick(res.steps),
        trajectories=pick(res.trajectories, source_too=True),
        runs=pick(res.runs),
        _scenarios={},
    )


#: the ``bench run`` options that choose scenarios instead of the suite's
SCENARIO_OPTIONS = ("--scenario", "--family", "--seeds", "--n")
#: most scenario names a title lists
TITLE_NAMES = 3


def _given(argv: Sequence[str], option: str) -> list[str]:
    """Values of ``option`` in a recorded command line (``--opt V`` and ``--opt=V``)."""
    out = []
    for i, a in enumerate(argv):
        if a == option and i + 1 < len(argv):
            out.append(str(argv[i + 1]))
        elif a.startswith(option + "="):
            out.append(a.split("=", 1)[1])
    return out


def run_title(res: Results) -> str:
    """What the run measured, for the report's title: ``suite S`` only when the run used
    that suite's scenarios (its command, meta.json ``command``, chose none itself); else
    ``family F`` (with the seeds and n given), or the scenario(s) of a ``--scenario``
    selection by name (``scenario my_arm`` for one file)."""
    argv = [str(a) for a in res.meta.get("command") or []]
    suite = (res.meta.get("plan") or {}).get("suite", "?")
    family = _given(argv, "--family")
    if family:
        extra = [f"{o[2:]} {v[-1]}" for o in ("--seeds", "--n") if (v := _given(argv, o))]
        return f"family {family[-1]}" + (f" ({', '.join(extra)})" if extra else "")
    if _given(argv, "--scenario"):
        names = res.scenario_names
        if len(names) == 1:
            return f"scenario {names[0]}"
        if len(names) <= TITLE_NAMES:
            return f"scenarios {', '.join(names)}"
        return f"{len(names)} scenarios"
    return f"suite {suite}"
