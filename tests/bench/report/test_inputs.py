"""bench report on folders that are incomplete or hostile: a ledger short of its plan, no
stored step, names and meta.json text that carry markup, a scenario not the shipped one."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from bench.report import write_report
from bench.report.findings import unfinished_jobs
from bench.results import storage
from bench.results.meta import sha256
from bench.results.reader import read_results
from tests.bench.report_runs import REPO, copy_run


def _set_ledger(run: Path, change) -> None:
    df = pd.read_parquet(run / "jobs.parquet")
    storage.write_atomic(storage.to_table(storage.JOBS, change(df)), run / "jobs.parquet")


def _plan(run: Path) -> list[str]:
    return json.loads((run / "meta.json").read_text())["plan"]["jobs"]


@pytest.mark.parametrize("dropped", [1, 4])
def test_the_report_counts_the_plans_jobs_and_names_those_never_run(tmp_path, dropped):
    """A folder read mid-run (or interrupted): ledger rows missing for some planned jobs."""
    run = copy_run(tmp_path / "run")
    gone = [j for j in _plan(run) if not j.endswith("/replay")][:dropped]
    _set_ledger(run, lambda df: df[~df["job_id"].isin(gone)])
    res = read_results(run)
    f = unfinished_jobs(res, "failing-jobs")
    planned = len(_plan(run))
    assert f.text.startswith(f"{planned - dropped} of the plan's {planned} jobs finished")
    assert f"{dropped} never ran" in f.text
    assert f.values["missing"] == gone
    md = write_report(run, tmp_path / "rep", summary_only=True).read_text()
    assert "All " not in md.split("## Findings", 1)[1].split("\n## ", 1)[0]
    for job in gone:
        scenario, solver, profile, mode = job.split("/")
        assert f"| {scenario} | {solver} | {profile} | {mode} | not run |" in md


def test_a_folder_where_every_job_timed_out_gets_a_report_that_says_so(tmp_path):
    run = copy_run(tmp_path / "run")

    def timed_out(df):
        return df.assign(outcome="timed_out", parts="{}", repeats=0)

    _set_ledger(run, timed_out)
    md = write_report(run, tmp_path / "rep", animate=False).read_text()
    n = len(_plan(run))
    assert f"0 of the plan's {n} jobs finished; {n} did not finish (timed_out {n})" in md
    assert "No step was stored" in md
    assert (tmp_path / "rep" / "report.html").is_file()


# ---------------------------------------------------------------- scenarios of the user's


@pytest.fixture(scope="module")
def user_run(tmp_path_factory) -> Path:
    """A run of two user files given by relative path: ``mine`` and a ``case_i`` that is
    not the shipped one (a 4 s path, not 16 s), both copies of the shipped case_i's text."""
    root = tmp_path_factory.mktemp("user")
    text = (REPO / "scenarios" / "data" / "case_i.toml").read_text()
    assert "duration_s = 16.0" in text
    text = text.replace("duration_s = 16.0", "duration_s = 4.0")
    (root / "case_i.toml").write_text(text)
    (root / "mine.toml").write_text(text.replace('name = "case_i"', 'name = "mine"', 1))
    cmd = [sys.executable, "-m", "bench", "run", "--suite", "quick"]
    cmd += ["--scenario", "mine.toml,case_i.toml", "--solver", "reference", "--mode", "replay"]
    cmd += ["--profile", "mid", "--repeats", "1", "--out", "run", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    subprocess.run(cmd, cwd=root, env=env, check=True, capture_output=True, timeout=300)
    return root / "run"


@pytest.fixture
def user_copy(user_run, tmp_path) -> Path:
    out = tmp_path / "elsewhere" / "run"
    shutil.copytree(user_run, out)
    return out


def _edit_meta(run: Path, scenario: str, **info) -> dict:
    path = run / "meta.json"
    m = json.loads(path.read_text())
    m["scenarios"][scenario].update(info)
    path.write_text(json.dumps(m))
    return m


def test_a_folder_is_read_from_anywhere_with_its_own_scenario_files(user_copy):
    """meta.json holds ``--scenario`` as typed (a path relative to the run's directory)."""
    assert json.loads((user_copy / "meta.json").read_text())["scenarios"]["mine"]["source"] == (
        "mine.toml"
    )
    res = read_results(user_copy)
    assert res.scenario("mine").name == "mine"
    write_report(user_copy, user_copy.parent / "rep", summary_only=True)


def test_a_meta_json_source_outside_the_folder_is_never_read(user_copy, tmp_path):
    foreign = tmp_path / "foreign.toml"
    foreign.write_text('secret_key = "hunter2"\n')
    _edit_meta(user_copy, "mine", source=str(foreign), sha256=None)
    md = write_report(user_copy, user_copy.parent / "rep", summary_only=True).read_text()
    assert "hunter2" not in md and "secret_key" not in md
    assert read_results(user_copy).scenario("mine").name == "mine"


def test_a_meta_json_source_naming_another_scenario_does_not_swap_it(user_copy):
    other = REPO / "scenarios" / "data" / "case_ii.toml"
    m = _edit_meta(user_copy, "mine", source=str(other), sha256=sha256(other))
    sc = read_results(user_copy).scenario("mine")
    assert sc.name == "mine" and sc.steps == m["scenarios"]["mine"]["steps"]


def test_the_papers_claims_are_judged_only_on_the_shipped_scenario(user_copy, tmp_path):
    md = write_report(user_copy, user_copy.parent / "rep", summary_only=True).read_text()
    assert "judged claims hold" not in md
    assert "The paper's claims were not judged" in md
    assert not read_results(user_copy).is_shipped("case_i")
    assert read_results(copy_run(tmp_path / "shipped")).is_shipped("case_i")


# ---------------------------------------------------------------- markup in the folder's text

EVIL = "<img src=x onerror=alert(1)> [x](JavaScript:alert%281%29)\n# pwned"


def test_text_from_meta_json_and_the_ledger_is_text_in_both_reports(tmp_path):
    run = copy_run(tmp_path / "run")
    path = run / "meta.json"
    m = json.loads(path.read_text())
    m["cpu_model"] = EVIL
    m["command"] = [EVIL]
    m["timing_notes"] = [EVIL]
    m["packages"] = {**m["packages"], "numpy": EVIL}
    solver = next(iter(m["solvers"]))
    m["solvers"][solver]["how"] = EVIL
    path.write_text(json.dumps(m))
    job = next(j for j in _plan(run) if j.endswith("/closed_loop") and "/reference/" not in j)

    def crashed(df):
        at = df["job_id"] == job
        df.loc[at, ["outcome", "message", "parts"]] = ["crashed", EVIL, "{}"]
        return df

    _set_ledger(run, crashed)
    md = write_report(run, tmp_path / "rep", animate=False).read_text()
    page = (tmp_path / "rep" / "report.html").read_text()
    assert md.count("onerror=alert") >= 5  # every field above was written
    outside_code = re.sub(r"(`+).*?\1", "", md)  # a code span shows its text as it is
    for text in (outside_code, page):  # an escaped (backslashed) one is text
        assert not re.search(r"(?<!\\)<img src=x", text)
        assert not re.search(r'href="javascript:', text, re.I)
    assert not re.search(r"(?<!\\)\]\(JavaScript:", outside_code)  # no Markdown link
    assert not any(line.startswith("# pwned") for line in md.splitlines())
