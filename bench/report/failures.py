"""Where something went wrong: one row per job with a collision, a fallback, a false
optimum or an unfinished outcome, each with the scenario file that reproduces it.

The reproducer is, first, a file the run kept for the job (``RESULTS/reproducers/<job
part name>.toml``) or for the scenario (``RESULTS/scenarios/<scenario>.toml``); else the
shipped scenario file when meta.json's sha256 matches it; else the source path meta.json
recorded. Links are relative to the report's folder when they can be.
"""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd

import scenarios
from bench.results import storage
from bench.results.meta import sha256
from bench.results.reader import Results
from scenarios import config as scenarios_config

from .document import Table

REPRODUCERS = "reproducers"
SCENARIO_FILES = "scenarios"
#: a link climbs at most this many folders, else it is absolute
MAX_UP = 3
#: rows of the per-job fault table at most (the per-scenario table has every scenario)
MAX_JOB_ROWS = 200
#: sections of their own for non-paper scenarios with a collision or unfinished job
MAX_SECTIONS = 10


def reproducer(res: Results, scenario: str, job_id: str) -> Path | None:
    """The file that reproduces ``job_id`` (see the module docstring), or None."""
    stem = Path(storage.part_name(job_id)).stem
    for p in (
        res.path / REPRODUCERS / f"{stem}.toml",
        res.path / SCENARIO_FILES / f"{scenario}.toml",
    ):
        if p.is_file():
            return p
    info = res.meta.get("scenarios", {}).get(scenario, {})
    if scenario in scenarios.names():
        shipped = scenarios_config.resolve(scenario)  # data/ or its literature folder
        if shipped.is_file() and info.get("sha256") in (None, sha256(shipped)):
            return shipped
    src = info.get("source")
    return Path(src) if src else None


def _link(path: Path | None, folder: Path) -> str:
    if path is None:
        return "-"
    try:
        rel = Path(os.path.relpath(Path(path).resolve(), Path(folder).resolve()))
    except ValueError:  # another drive
        rel = Path(path)
    if rel.parts[: MAX_UP + 1].count("..") > MAX_UP:
        rel = Path(path).resolve()  # far away: an absolute path reads better
    return f"[{rel.name}]({rel.as_posix()})"


def failure_rows(res: Results) -> pd.DataFrame:
    """One row per job with something wrong: scenario, solver, profile, mode, job_id and
    the counts ``collisions``, ``fallbacks``, ``false_optima`` (steps), ``outcome``."""
    keys = ["scenario", "solver", "profile", "mode"]
    jobs = res.jobs[keys + ["job_id", "outcome"]]
    st = res.steps
    fo = (
        st[(st["status"] == "optimal") & ~st["passed"]]
        .drop_duplicates(keys + ["step"])
        .groupby(keys)
        .size()
        .rename("false_optima")
    )
    runs = res.closed_loop(table="runs").set_index(keys)[["collisions", "fallbacks"]]
    df = jobs.set_index(keys).join(runs).join(fo).reset_index()
    df[["collisions", "fallbacks", "false_optima"]] = (
        df[["collisions", "fallbacks", "false_optima"]].fillna(0).astype(int)
    )
    bad = (
        (df["collisions"] > 0)
        | (df["fallbacks"] > 0)
        | (df["false_optima"] > 0)
        | (df["outcome"] != "done")
    )
    return df[bad].sort_values(keys).reset_index(drop=True)


def _solvers(d: pd.DataFrame, col: str) -> str:
    hit = d[d[col] > 0] if col != "outcome" else d[d["outcome"] != "done"]
    if hit.empty:
        return "-"
    if col == "outcome":
        return ", ".join(f"{r.solver} ({r.mode}, {r.outcome})" for r in hit.itertuples())
    per = hit.groupby("solver")[col].sum()
    return ", ".join(f"{s} {int(v)}" for s, v in sorted(per.items(), key=lambda kv: -kv[1]))


def scenarios_table(res: Results, folder: Path, anchor: str) -> Table | None:
    """One row per scenario where something failed: the solvers that collided, fell back
    or did not finish (by name), how many claimed false optima, and the scenario's
    reproducer file; None when nothing failed."""
    df = failure_rows(res)
    if df.empty:
        return None
    rows = []
    for sc, d in df.groupby("scenario", sort=False):
        fo = d[d["false_optima"] > 0]
        rows.append(
            [
                str(sc),
                _solvers(d, "collisions"),
                _solvers(d, "fallbacks"),
                _solvers(d, "outcome"),
                f"{fo['solver'].nunique()} solvers, {int(fo['false_optima'].sum())} steps"
                if len(fo)
                else "-",
                _link(reproducer(res, str(sc), str(d["job_id"].iloc[0])), folder),
            ]
        )
    return Table(
        f"Scenarios where something failed: {len(rows)} of {len(res.scenario_names)}",
        ["scenario", "collisions", "fallbacks", "not finished", "false optima", "reproducer"],
        rows,
        ["l"] * 6,
        "collisions, fallbacks: closed-loop steps per solver; false optima: steps reported "
        "`optimal` whose answer was outside the tolerance (replay and closed loop; per job in "
        "the table below); reproducer: the scenario file, to rerun a job with `python -m bench "
        "run --scenario FILE --solver SOLVER --profile PROFILE --out DIR`.",
        anchor=anchor,
    )


def serious(res: Results) -> list[str]:
    """Scenarios with a collision or an unfinished job, in the run's order (fallbacks and
    false optima are listed per scenario in ``scenarios_table``: a solver that always
    falls back would otherwise give every scenario a section)."""
    df = failure_rows(res)
    bad = set(df.loc[(df["collisions"] > 0) | (df["outcome"] != "done"), "scenario"])
    return [s for s in res.scenario_names if s in bad]


def failures_table(res: Results, folder: Path, anchor: str = "") -> Table | None:
    """``failure_rows`` as a table with each job's reproducer file (None when none)."""
    df = failure_rows(res)
    if df.empty:
        return None
    total = len(df)
    df = df.head(MAX_JOB_ROWS)
    rows = [
        [
            str(r.scenario),
            str(r.solver),
            str(r.profile),
            str(r.mode),
            str(r.outcome),
            str(r.collisions),
            str(r.fallbacks),
            str(r.false_optima),
            _link(reproducer(res, str(r.scenario), str(r.job_id)), folder),
        ]
        for r in df.itertuples()
    ]
    n_sc = failure_rows(res)["scenario"].nunique()
    shown = (
        f" (the first {len(df)}, by scenario; `--scenario` for the others)"
        if total > len(df)
        else ""
    )
    return Table(
        f"Jobs with a collision, a fallback, a false optimum or no result: {total} jobs on "
        f"{n_sc} of {len(res.scenario_names)} scenarios{shown}",
        [
            "scenario",
            "solver",
            "profile",
            "mode",
            "outcome",
            "collisions",
            "fallbacks",
            "false optima",
            "reproducer",
        ],
        rows,
        ["l"] * 5 + ["r"] * 3 + ["l"],
        "collisions, fallbacks: closed-loop steps; false optima: steps reported `optimal` "
        "whose answer was outside the tolerance; reproducer: the scenario file to rerun it "
        "with `python -m bench run --scenario FILE --solver SOLVER --profile PROFILE --out "
        "DIR`.",
        anchor=anchor,
    )
