"""Figures for every scenario a run holds, within the budget of
``bench/report/scenario_figures.toml``: a user's own planar and spatial scenario files get
their motion, clearance and joint-velocity figures and the 3-D view; the title names what
the run measured; the appendix keeps a sphere's z; each figure one time kind."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from bench import report
from bench.errors import ReportError
from bench.report import groups, scenario_figures, selection
from bench.report.formats import us
from bench.results import metrics
from bench.results import reader as results
from bench.results.reader import pooled
from tests.bench.report_runs import REPO, small_run

DATA = REPO / "scenarios" / "data"


def _own(src: str, name: str, duration: float, folder: Path) -> Path:
    """A shipped scenario file renamed ``name`` and shortened to ``duration`` s: a user's."""
    text = (DATA / f"{src}.toml").read_text()
    text = re.sub(r'^name = "[^"]*"', f'name = "{name}"', text, count=1, flags=re.M)
    text = re.sub(r"^duration_s = .*$", f"duration_s = {duration}", text, count=1, flags=re.M)
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def _run(out: Path, *args: str) -> Path:
    cmd = [sys.executable, "-m", "bench", "run", *args, "--solver", "reference,osqp"]
    cmd += ["--mode", "replay", "--profile", "mid", "--repeats", "1", "--out", str(out), "--quiet"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


@pytest.fixture(scope="module")
def own_run(tmp_path_factory):
    """A run of two files of the user's: a planar arm (case_i's, 4 s) and a Panda (1 s)."""
    root = tmp_path_factory.mktemp("own")
    files = [_own("case_i", "my_arm", 4.0, root), _own("panda_line", "my_panda", 1.0, root)]
    return _run(root / "run", "--scenario", ",".join(map(str, files)))


@pytest.fixture(scope="module")
def own_report(own_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("own_rep")
    md = report.write_report(own_run, out, animate=False)
    return out, md.read_text()


def test_a_users_planar_and_spatial_files_get_their_figures(own_report):
    out, md = own_report
    figs = {p.name for p in (out / "figures").iterdir()}
    for stem in ("my_arm_motion", "my_arm_joint_velocities", "my_arm_clearance"):
        assert f"{stem}.png" in figs and f"{stem}.svg" in figs
    for stem in ("my_panda_snapshots", "my_panda_clearance3d", "my_panda_joint_velocities3d"):
        assert f"{stem}.png" in figs
    assert 'id="view3d-my-panda"' in (out / "report.html").read_text()
    assert "## Scenario my_arm" in md and "paper Fig" not in md.split("## Scenario my_arm")[1]


def test_the_title_names_what_the_run_measured(own_run, tmp_path):
    res = results.read_results(own_run)
    assert selection.run_title(res) == "scenarios my_arm, my_panda"
    one = selection.select(res, groups.load_groups(), scenarios=["my_arm"])
    assert selection.run_title(one) == "scenario my_arm"
    quick = results.read_results(small_run())  # --suite quick --scenario case_i,case_i_free
    assert selection.run_title(quick) == "scenarios case_i, case_i_free"
    plain = dataclasses.replace(
        quick, meta={**quick.meta, "command": ["bench", "run", "--suite", "quick"]}
    )
    assert selection.run_title(plain) == "suite quick"
    fam = _run(tmp_path / "fam", "--family", "random", "--seeds", "0")
    md = report.write_report(fam, tmp_path / "rep", summary_only=True).read_text()
    assert md.splitlines()[0] == "# Benchmark report: family random (seeds 0)"


def test_the_appendix_keeps_every_coordinate_of_an_obstacle(own_run, own_report):
    _, md = own_report
    sc = results.read_results(own_run).scenario("my_panda")
    centre = ", ".join(f"{c * 1e3:g}" for c in sc.obstacles[0].centre)
    assert len(sc.obstacles[0].centre) == 3
    (row,) = [ln for ln in md.splitlines() if ln.startswith("| my_panda | ") and "centre" in ln]
    assert f"centre ({centre}) mm" in row


def test_past_the_budget_a_scenario_is_listed_with_its_command(own_run, tmp_path, monkeypatch):
    settings = tmp_path / "budget.toml"
    settings.write_text("max_scenarios = 1\n")
    monkeypatch.setattr(scenario_figures, "SETTINGS_FILE", settings)
    out = tmp_path / "rep"
    md = report.write_report(own_run, out, animate=False).read_text()
    figs = {p.name for p in (out / "figures").iterdir()}
    assert "my_arm_motion.png" in figs  # first by name (neither is shipped)
    assert not any(f.startswith("my_panda_snapshots") for f in figs)
    assert "Not drawn: `my_panda`" in md
    assert f"python -m bench report {own_run} --scenario NAME" in md


def test_shipped_scenarios_come_first_then_by_name():
    res = results.read_results(small_run())
    mine = dataclasses.replace(res, _shipped={"case_i": False, "case_i_free": True})
    assert scenario_figures.order(mine) == ["case_i_free", "case_i"]
    assert scenario_figures.order(res) == ["case_i", "case_i_free"]


@pytest.mark.parametrize(
    "text, words",
    [
        ("max_scenarios = -1\n", "max_scenarios = -1"),
        ("max_scenarios = 2.5\n", "max_scenarios = 2.5"),
        ("max_scenarios = true\n", "max_scenarios = True"),
        ("max_scenario = 3\n", "unknown key 'max_scenario'"),
        ("\n", "missing key 'max_scenarios'"),
        ("max_scenarios = \n", "unreadable"),
    ],
)
def test_a_bad_budget_file_is_refused_naming_file_key_and_value(tmp_path, text, words):
    path = tmp_path / "budget.toml"
    path.write_text(text)
    with pytest.raises(ReportError) as err:
        scenario_figures.load_budget(path)
    assert str(path) in str(err.value) and words in str(err.value)


def test_the_shipped_budget_file_is_valid():
    assert scenario_figures.load_budget().max_scenarios >= 1


def test_the_work_precision_points_and_ecdf_captions_use_call_time(own_run, own_report):
    _, md = own_report
    assert "per-step solve time" not in md
    res = results.read_results(own_run)
    summ = metrics.summarise_steps(pooled(res.steps[res.steps["mode"] == "replay"]))
    part = md.split("Work-precision points (replay, all scenarios)", 1)[1]
    header = next(ln for ln in part.splitlines() if ln.startswith("| solver"))
    assert "call p50 (us)" in header
    for r in summ.itertuples():
        assert f"| {r.solver} | {r.profile} | {us(r.p50_call_time)} |" in part
