"""The report's protocol warnings, its deadline section and the tails of its headline tables."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from bench import report
from bench.report.formats import pct, us
from bench.results import storage
from tests.bench.fakes import registered
from tests.bench.report.test_build import md_tables, plain, table_starting
from tests.bench.report_runs import copy_run, small_run
from tests.bench.run.test_runner import jobs_for, make_runner

SIDE_BY_SIDE = "run side by side**"
LOADED = "ran on a loaded machine**"


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    """The summary-only report of the shared run."""
    md = report.write_report(small_run(), tmp_path_factory.mktemp("rep"), summary_only=True)
    return md.read_text()


def _top(md: str) -> str:
    """What comes between the title and the report's introduction (the warnings)."""
    return md.split("\n# ", 1)[-1].split("Results folder", 1)[0]


@pytest.mark.parametrize("parallel", [1, 2])
def test_jobs_side_by_side_are_warned_about_at_the_top(tmp_path, parallel):
    jobs = jobs_for(["fake-exact", "reference"], modes=("replay",))
    with registered():
        make_runner(tmp_path / "run", jobs, parallel=parallel).run()
        md = report.write_report(tmp_path / "run", tmp_path / "rep", summary_only=True).read_text()
    assert md.startswith("# Benchmark report")
    if parallel == 2:
        assert "**Warning: timings from 2 jobs run side by side**" in _top(md)
        assert md.index(SIDE_BY_SIDE) < md.index("## Findings")
    else:
        assert SIDE_BY_SIDE not in md


def _set_load(run, values) -> None:
    """Rewrite the ledger's load_before / load_after with ``values`` (one per row)."""
    path = run / "jobs.parquet"
    jobs = pd.read_parquet(path)
    jobs["load_before"] = values
    jobs["load_after"] = 0.0
    storage.write_atomic(storage.to_table("jobs", jobs), path)


def test_a_loaded_machine_is_warned_about_with_its_job_count(tmp_path):
    run = copy_run(tmp_path / "run")
    n = len(pd.read_parquet(run / "jobs.parquet"))
    cpus = json.loads((run / "meta.json").read_text())["cpu_count"]
    _set_load(run, [0.0] * n)
    idle = report.write_report(run, tmp_path / "idle", summary_only=True).read_text()
    assert LOADED not in idle
    _set_load(run, [cpus + 1.5, cpus + 0.5] + [float(cpus)] * (n - 2))  # at the count: not loaded
    busy = report.write_report(run, tmp_path / "busy", summary_only=True).read_text()
    top = _top(busy)
    assert f"**Warning: 2 of {n} timing jobs ran on a loaded machine**" in top
    assert f"up to {cpus + 1.5:.1f}" in top
    # a ledger written before the load was recorded: no warning, no error
    jobs = pd.read_parquet(run / "jobs.parquet").drop(columns=["load_before", "load_after"])
    jobs.to_parquet(run / "jobs.parquet")
    old = report.write_report(run, tmp_path / "old", summary_only=True).read_text()
    assert LOADED not in old


def test_the_deadline_section_follows_the_solvers_at_a_glance(summary):
    assert (
        summary.index("Solvers at a glance")
        < summary.index("## Deadlines: which solver a 1 kHz or 10 kHz controller can use")
        < summary.index("## By scenario family and size")
    )
    rows = table_starting(
        md_tables(summary), "Deadlines, scenarios case_i, case_i_free, profile mid"
    )
    st = pd.read_parquet(small_run() / "steps.parquet")
    st = st[(st["mode"] == "replay") & (st["profile"] == "mid")]
    n = {len(u) for u in st["u"] if len(u)}
    assert len(n) == 1  # case_i and its free twin: one size, so no "all" rows
    size = n.pop()
    assert sorted(plain(r["solver"]) for r in rows) == sorted(st["solver"].unique())
    for r in rows:
        mine = st[st["solver"] == plain(r["solver"])]
        assert r["n"] == str(size)
        assert r["solves"] == str(len(mine))
        t, ok = mine["call_time"].to_numpy(dtype=float), mine["passed"].to_numpy(dtype=bool)
        for col, d in (("within 10 us", 1e-5), ("within 100 us", 1e-4), ("within 1 ms", 1e-3)):
            assert r[col] == pct(np.mean(ok & (t <= d))), (r["solver"], col)


def test_the_glance_table_shows_the_call_tails(summary):
    rows = table_starting(md_tables(summary), "Solvers at a glance")
    st = pd.read_parquet(small_run() / "steps.parquet")
    st = st[(st["mode"] == "replay") & (st["profile"] == "mid")]
    # per-step medians over repeats (steps of both scenarios pooled), then the tail
    med = st.groupby(["solver", "scenario", "step"])["call_time"].median()
    for r in rows:
        per_step = med.loc[plain(r["solver"])].to_numpy()
        assert r["call max (us)"] == us(per_step.max())
        assert r["call p99 (us)"] == us(np.quantile(per_step, 0.99))
