"""The report's section on the paper's claims: a run holding none of the claims' scenarios
gets one line naming them and the suite that runs them (no table of n/a); a run holding
some judges those and names the others as not in the run."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from bench.report import build, findings, groups
from bench.report.sections import paper_claims
from bench.results import claims
from bench.results.reader import read_results
from tests.bench.report_runs import REPO, small_run


def _claims_section(run: Path, folder: Path) -> str:
    """The Markdown of the claims section alone, written for the results folder ``run``."""
    w = build._Writer(
        read_results(run),
        folder,
        groups.load_groups(),
        gif_stride=40,
        pose_every=16,
        animate=False,
        claims_file=claims.CLAIMS_FILE,
        wp=None,
        wp_source=None,
    )
    paper_claims.section(w)
    return build.to_markdown(w.blocks)


@pytest.fixture(scope="module")
def own_run(tmp_path_factory) -> Path:
    """A run of one file of the user's only: case_i's arm renamed ``my_arm``, 2 s."""
    root = tmp_path_factory.mktemp("own")
    text = (REPO / "scenarios" / "data" / "case_i.toml").read_text()
    text = re.sub(r'^name = "[^"]*"', 'name = "my_arm"', text, count=1, flags=re.M)
    text = re.sub(r"^duration_s = .*$", "duration_s = 2.0", text, count=1, flags=re.M)
    (root / "my_arm.toml").write_text(text)
    cmd = [sys.executable, "-m", "bench", "run", "--scenario", str(root / "my_arm.toml")]
    cmd += ["--solver", "reference", "--mode", "replay", "--profile", "mid", "--repeats", "1"]
    cmd += ["--out", str(root / "run"), "--quiet"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return root / "run"


def test_a_run_without_the_papers_scenarios_gets_one_line_and_no_rows(own_run, tmp_path):
    md = _claims_section(own_run, tmp_path)
    body = md.split("## The paper's claims", 1)[1].strip()
    assert "\n" not in body  # the heading and one line
    assert "n/a" not in body and "|" not in body
    assert "holds none of the scenarios the paper's claims are about" in body
    for name in claims.claim_scenarios(claims.load_claims()):
        assert f"`{name}`" in body
    assert "`python -m bench run --suite paper`" in body


def test_the_finding_names_the_suite_that_holds_the_claims(own_run, tmp_path):
    res = read_results(own_run)
    verdicts = claims.evaluate_all(claims.load_claims(), lambda s: res.trajectory(s))
    f = findings.claims_held(verdicts, "claims-table")
    assert f.text.startswith("The paper's claims were not judged")
    assert "case_ii_free" in f.text and "--suite paper" in f.text
    # no claims table in such a report: the finding links to the section's one line
    assert f.link == build.Heading(2, claims.SECTION).anchor


def test_a_run_holding_some_claims_judges_those_and_names_the_rest(tmp_path):
    md = _claims_section(small_run(), tmp_path)  # case_i and case_i_free only
    cl = claims.load_claims()
    held = [c.id for c in cl if c.scenario in ("case_i", "case_i_free")]
    absent = [c.id for c in cl if c.id not in held]
    assert held and absent
    rows = [r for r in md.splitlines() if r.startswith("| ") and not r.startswith("| id ")]
    ids = [r.strip("|").split("|")[0].strip() for r in rows if not set(r) <= set("|- :")]
    assert ids[: len(held)] == held and "t.1" in held
    assert not set(absent) & set(ids)
    line = next(x for x in md.splitlines() if x.startswith("Not in this run:"))
    assert all(i in line for i in absent) and "`case_ii`" in line and "--suite paper" in line
    # the per-solver table counts only the claims this run holds
    per_solver = md.split("The same claims on each solver's own closed loop", 1)[1]
    for r in per_solver.splitlines()[3:]:
        if r.startswith("| "):
            hold = r.strip("|").split("|")[2].strip()
            assert int(hold.split(" of ")[1]) <= len(held)
