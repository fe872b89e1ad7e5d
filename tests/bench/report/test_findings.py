"""The report's findings, each recomputed here from the results files it was computed from.

The shared small run is copied and given known faults: false optima and a failed step in
replay, collisions and fallbacks in a closed loop, a job that timed out. Each finding's
numbers are then checked against plain pandas on the parquet files (not through
``bench.results.metrics``), and the summary-only report is checked to open with them.
"""

from __future__ import annotations

import re

import pandas as pd
import pytest

from bench.cli import main as cli
from bench.report import build, findings, groups
from bench.results import claims, storage
from bench.results import reader as results
from tests.bench.report.test_build import md_tables, table_starting
from tests.bench.report_runs import copy_run, read_part, write_part

FALSE_OPTIMUM_STEPS = [3, 4, 5]


def _tamper(run):
    job = "case_i/osqp/mid/replay"
    st = read_part(run, "steps", job)
    sel = st["step"].isin(FALSE_OPTIMUM_STEPS)
    st.loc[sel, ["status", "passed", "err_u"]] = ["optimal", False, 1e-3]
    write_part(run, "steps", job, st)
    job = "case_i_free/osqp/mid/replay"
    st = read_part(run, "steps", job)
    sel = (st["step"] == 7) & (st["repeat"] == 1)
    st.loc[sel, ["status", "passed"]] = ["max_iter", False]
    write_part(run, "steps", job, st)
    job = "case_i/osqp/mid/closed_loop"
    runs = read_part(run, "runs", job)
    runs[["collisions", "fallbacks"]] = [2, 5]
    write_part(run, "runs", job, runs)
    job = "case_i_free/osqp/mid/closed_loop"
    for table in ("steps", "runs", "trajectories", "problems"):
        part = run / f"{table}.parquet" / storage.part_name(job)
        part.unlink(missing_ok=True)
    ledger = storage.Ledger(run)
    row = next(r for r in ledger.rows if r["job_id"] == job)
    ledger.add(dict(row, outcome="timed_out", message="time limit 1 s", repeats=0))
    return run


@pytest.fixture(scope="module")
def tampered(tmp_path_factory):
    run = _tamper(copy_run(tmp_path_factory.mktemp("findings") / "run"))
    res = results.read_results(run)
    verdicts = claims.evaluate_all(claims.load_claims(), lambda s: res.trajectory(s))
    fs = findings.compute(res, groups.load_groups(), verdicts, build.ANCHORS)
    return run, {f.id: f for f in fs}


def raw(run, table):
    return pd.read_parquet(run / f"{table}.parquet")


def test_fastest_passing_solver_and_network_from_the_steps(tampered):
    run, fs = tampered
    st = raw(run, "steps")
    rp = st[(st["mode"] == "replay") & (st["profile"] == "mid")]
    jobs = raw(run, "jobs")
    done = jobs[(jobs["mode"] == "replay") & (jobs["outcome"] == "done")]
    n_sc = rp["scenario"].nunique()
    p50 = {}
    for solver, d in rp.groupby("solver"):
        if solver == "reference" or not d["passed"].all():
            continue
        if done[done["solver"] == solver]["scenario"].nunique() != n_sc:
            continue
        # the ranking is on the stored call time (what a user pays), not the backend's alone
        p50[solver] = d.groupby(["scenario", "step"])["call_time"].median().median()
    f = fs["fastest_n3_mid"]
    assert f.values["passing"] == sorted(p50)
    best = min(p50, key=lambda s: (p50[s], s))
    assert f.values["solver"] == best and "osqp" not in p50  # osqp has false optima
    assert f.values["p50_call_time"] == pytest.approx(p50[best], rel=1e-12)
    assert f"**{best}**" in f.text and f"call p50 {p50[best] * 1e6:.1f} us" in f.text
    # beside it the fastest of the same passing solvers by native time, from the steps
    native = {
        solver: d.groupby(["scenario", "step"])["native_time"].median().median()
        for solver, d in rp.groupby("solver")
        if solver in p50
    }
    nat = fs["fastest_native_n3_mid"]
    fastest_native = min(native, key=lambda s: (native[s], s))
    assert nat.values["solver"] == fastest_native and nat.values["call_leader"] == best
    assert nat.values["p50_time"] == pytest.approx(native[fastest_native], rel=1e-12)
    # no network in this run: no network finding
    assert not any(k.startswith("fastest_network") for k in fs)


def test_failed_steps_and_false_optima_from_the_steps(tampered):
    run, fs = tampered
    st = raw(run, "steps")
    st = st[st["profile"] == "mid"]
    rp = st[st["mode"] == "replay"]
    failed = {}
    for solver, d in rp.groupby("solver"):
        per = d.groupby(["scenario", "step"])["passed"].all()
        if (~per).sum():
            failed[solver] = (int((~per).sum()), len(per))
    assert fs["failed_steps_mid"].values["failed"] == failed
    assert failed["osqp"][0] == len(FALSE_OPTIMUM_STEPS) + 1
    fo = st[(st["status"] == "optimal") & ~st["passed"]]
    counts = fo.drop_duplicates(["scenario", "solver", "mode", "step"]).groupby("solver").size()
    assert fs["false_optima_mid"].values["false_optima"] == counts.to_dict()
    # the max_iter step is a failure, not a false claim
    assert counts["osqp"] == len(FALSE_OPTIMUM_STEPS)
    assert f"osqp {counts['osqp']}" in fs["false_optima_mid"].text


def test_closed_loop_and_unfinished_jobs_from_runs_and_ledger(tampered):
    run, fs = tampered
    runs = raw(run, "runs")
    runs = runs[runs["mode"] == "closed_loop"]
    sums = runs.groupby("solver")[["collisions", "fallbacks"]].sum()
    f = fs["closed_loop_mid"]
    assert f.values["collisions"] == {s: v for s, v in sums["collisions"].items() if v}
    assert f.values["fallbacks"] == {s: v for s, v in sums["fallbacks"].items() if v}
    assert f.values["collisions"]["osqp"] == 2 and f.values["fallbacks"]["osqp"] == 5
    clean = sorted(s for s in sums.index if not sums.loc[s].any())
    assert f.values["clean"] == clean
    assert f"{len(clean)} of {len(sums)} solvers" in f.text
    jobs = raw(run, "jobs")
    bad = jobs[jobs["outcome"] != "done"]
    u = fs["unfinished_jobs"]
    assert u.values["jobs"] == sorted(bad["job_id"]) == ["case_i_free/osqp/mid/closed_loop"]
    assert u.values["outcomes"] == {"timed_out": 1}


def test_summary_only_report_opens_with_the_findings_and_lists_faults(tampered, tmp_path):
    run, fs = tampered
    out = tmp_path / "rep"
    assert cli.main(["report", str(run), "--out", str(out), "--summary-only"]) == 0
    md = (out / "report.md").read_text()
    heads = re.findall(r"^## (.+)$", md, flags=re.M)
    # "which solver for my arm" first (the deadline tables), then the findings
    assert heads[:2] == ["Which solver for my arm", "Findings"] and "Figures" not in heads
    body = md.split("## Findings", 1)[1].split("\n## ", 1)[0]
    for f in fs.values():
        assert findings.as_text(f) in body
    # the claims finding agrees with the claims the report would tabulate
    verdicts = claims.evaluate_all(
        claims.load_claims(), lambda s: results.read_results(run).trajectory(s)
    )
    held = sum(v.match is True for v in verdicts)
    judged = sum(v.match is not None for v in verdicts)
    assert f"{held} of {judged} judged claims hold" in fs["claims"].text
    # every job with a fault is listed with its scenario's file as its reproducer: the copy
    # the results folder kept (scenarios/<name>.toml), which replays it as run
    fail = md.split('<a id="failing-jobs"></a>', 1)[1].split("**Jobs that did not finish", 1)[0]
    rows = [r for r in fail.splitlines() if r.startswith("| case_i")]
    assert {tuple(r.split(" | ")[:4]) for r in rows} >= {
        ("| case_i", "osqp", "mid", "replay"),
        ("| case_i", "osqp", "mid", "closed_loop"),
        ("| case_i_free", "osqp", "mid", "closed_loop"),
    }
    assert all(re.search(r"\]\([^)]*scenarios/(data/)?case_i(_free)?\.toml\)", r) for r in rows), (
        rows
    )
    # and one row per scenario naming the solvers that collided, fell back, timed out
    per_sc = table_starting(md_tables(md), "Scenarios where something failed")
    by = {r["scenario"]: r for r in per_sc}
    assert by["case_i"]["collisions"] == "osqp 2" and by["case_i"]["fallbacks"] == "osqp 5"
    assert by["case_i_free"]["not finished"] == "osqp (closed_loop, timed_out)"
