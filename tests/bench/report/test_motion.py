"""Motion quality in the findings: a joint-velocity spike over the arm's acceleration limit
is flagged, and the redundant joint's switches are counted, recomputed here from the
trajectories with plain numpy."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bench import report
from bench.report import build, findings, groups
from bench.report.sections import motion
from bench.results import claims
from bench.results import reader as results
from tests.bench.report_runs import copy_run, read_part, write_part

JOB = "case_i/osqp/mid/closed_loop"
SPIKE_STEP, SPIKE_JOINT = 100, 1  # joint index 1: joint 2 numbered from 1
ALTERNATING = range(200, 212)


@pytest.fixture(scope="module")
def spiked(tmp_path_factory):
    """The shared run with osqp's closed loop on case_i given one velocity spike (joint 2
    reversing for one step at four times the acceleration limit) and its redundant
    joint alternating between joints 1 and 3 for a dozen steps, no choice elsewhere."""
    run = copy_run(tmp_path_factory.mktemp("motion") / "run")
    tr = read_part(run, "trajectories", JOB)
    sc = results.read_results(run).scenario("case_i")
    dt, a_max = sc.control.dt, sc.limits.a_max[SPIKE_JOINT]
    at = tr["step"] == SPIKE_STEP
    tr.loc[at, f"dq_{SPIKE_JOINT}"] = tr.loc[at, f"dq_{SPIKE_JOINT}"] - 4 * a_max * dt * dt
    tr["redundant_joint"] = -1
    tr.loc[tr["step"].isin(ALTERNATING), "redundant_joint"] = [
        0 if k % 2 else 2 for k in ALTERNATING
    ]
    write_part(run, "trajectories", JOB, tr)
    return run


def test_switches_count_changes_between_chosen_joints_only():
    assert motion.switches(np.array([-1, 0, 0, 2, -1, 2, 0, -1, -1])) == 2
    assert motion.switches(np.array([1])) == 0


def test_a_spike_over_the_acceleration_limit_is_flagged(spiked):
    res = results.read_results(spiked)
    q = motion.quality(res).set_index(motion.KEYS)
    row = q.loc[("case_i", "osqp", "mid", "closed_loop")]
    tr = pd.read_parquet(spiked / "trajectories.parquet")
    tr = tr[(tr["scenario"] == "case_i") & (tr["solver"] == "osqp")].sort_values("step")
    sc = res.scenario("case_i")
    qdot = tr[[f"dq_{i}" for i in range(3)]].to_numpy() / sc.control.dt
    dv = np.abs(np.diff(qdot, axis=0))
    assert row["max_dv"] == pytest.approx(dv.max())
    assert row["dv_joint"] == SPIKE_JOINT + 1
    assert row["acc_ratio"] == pytest.approx(
        (dv.max(axis=0) / sc.control.dt / sc.limits.a_max).max()
    )
    assert row["acc_ratio"] > 1 and bool(row["flagged"])
    # the untouched runs stay within their limits
    others = q.drop(index=("case_i", "osqp", "mid", "closed_loop"))
    assert not others["flagged"].any()


def test_the_redundant_joint_switches_are_counted(spiked):
    q = motion.quality(results.read_results(spiked)).set_index(motion.KEYS)
    assert q.loc[("case_i", "osqp", "mid", "closed_loop"), "switches"] == len(ALTERNATING) - 1


def test_the_finding_and_the_table_name_the_flagged_run(spiked, tmp_path):
    res = results.read_results(spiked)
    verdicts = claims.evaluate_all(claims.load_claims(), lambda s: res.trajectory(s))
    fs = {f.id: f for f in findings.compute(res, groups.load_groups(), verdicts, build.ANCHORS)}
    f = fs["motion_quality"]
    assert f.values["flagged"] == [JOB]
    assert f.values["max_switches"] == len(ALTERNATING) - 1
    assert "osqp on case_i" in f.text and "1 run(s) over" in f.text
    md = report.write_report(spiked, tmp_path, animate=False).read_text()
    assert "## Motion quality" in md
    (line,) = [ln for ln in md.splitlines() if ln.startswith("| case_i | osqp | mid | closed_loop")]
    assert "over limit" in line
