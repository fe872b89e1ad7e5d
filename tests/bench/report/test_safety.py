"""bench.report.safety and the report's first finding on a tiny hand-made results folder:
two base scenarios under two formulations, the reference and one other solver, the
figures worked out by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import solvers
from bench.plan.suites import Job
from bench.report import findings
from bench.report.document import to_markdown
from bench.report.sections import safety
from bench.results import storage
from bench.results.reader import read_results
from bench.results.rows import job_row, problem_rows, run_row
from bench.run.worker import QPSequence
from solvers import StepQP
from tests.bench.report_runs import step_row

SOFT = "velocity_damper+soft"
#: scenario -> its formulation (meta.json); "gen-s0" has no kept file and is not shipped
KINDS = {
    "case_i": "fuzzy_weighting",
    f"case_i@{SOFT}": SOFT,
    "gen-s0": "fuzzy_weighting",
    f"gen-s0@{SOFT}": SOFT,
}
#: (scenario, solver) -> (judged collisions, fallbacks, infeasible steps, max path error m,
#: least swept clearance m, per-step call time s)
CASES = {
    ("case_i", "reference"): (2, 0, 0, 0.5e-3, -0.004, 10e-6),
    ("case_i", "x"): (3, 0, 0, 0.8e-3, -0.006, 4e-6),
    (f"case_i@{SOFT}", "reference"): (0, 0, 0, 2.0e-3, 0.010, 20e-6),
    (f"case_i@{SOFT}", "x"): (1, 3, 1, 9.0e-3, -0.001, 6e-6),  # refusals, then a collision
    ("gen-s0", "reference"): (0, 0, 0, 0.1e-3, 0.030, 10e-6),
    ("gen-s0", "x"): (0, 0, 0, 0.2e-3, 0.029, 4e-6),
    (f"gen-s0@{SOFT}", "reference"): (0, 0, 0, 0.3e-3, 0.012, 20e-6),
    (f"gen-s0@{SOFT}", "x"): (0, 1, 0, 0.4e-3, 0.011, 8e-6),  # a refusal, no harm
}


def _steps(scenario: str, solver: str, infeasible: int, t: float) -> pd.DataFrame:
    return pd.DataFrame(
        [
            step_row(
                scenario=scenario,
                solver=solver,
                mode="closed_loop",
                step=k,
                status="infeasible" if k < infeasible else "optimal",
                t=t,
                passed=k >= infeasible,
                fallback=k < infeasible,
            )
            for k in range(3)
        ]
    )


@pytest.fixture
def folder(tmp_path):
    ledger = storage.Ledger(tmp_path)
    for (sc, so), (coll, fb, infeasible, err, swept, t) in CASES.items():
        job = Job(sc, "closed_loop", "mid", so)
        storage.write_part(tmp_path, storage.STEPS, job.job_id, _steps(sc, so, infeasible, t))
        ledger.add(job_row(job, "done", "", 1.0, 1, 1, True, "now"))
        keys = {"scenario": sc, "solver": so, "profile": "mid", "mode": "closed_loop"}
        traj = pd.DataFrame({**keys, "step": range(3), "t": np.arange(3) * 0.05, "dq_0": 0.0})
        storage.write_part(tmp_path, storage.TRAJECTORIES, job.job_id, traj)
        summary = {"steps": 3, "max_path_error": err, "rms_path_error": err / 2}
        summary |= {"min_clearance": swept + 1e-4, "min_clearance_per_link": [swept]}
        summary |= {"collisions": coll, "fallbacks": fb}
        judged = {"collisions": coll, "possible_collisions": 0, "judge_disagreements": 0}
        judged |= {"min_clearance_swept": swept}
        storage.write_part(
            tmp_path,
            storage.RUNS,
            job.job_id,
            run_row(summary, sc, so, "mid", "closed_loop", judged),
        )
    for sc in KINDS:  # every scenario's replay source, as the runner writes it
        key = storage.source_key(sc)
        src = {"scenario": sc, "solver": "reference", "profile": "default", "mode": "closed_loop"}
        storage.write_part(tmp_path, storage.TRAJECTORIES, key, pd.DataFrame([{**src, "step": 0}]))
        summary = {"steps": 1, "max_path_error": 0.0, "rms_path_error": 0.0}
        summary |= {"min_clearance": 1.0, "min_clearance_per_link": [1.0]}
        summary |= {"collisions": 0, "fallbacks": 0}
        storage.write_part(
            tmp_path, storage.RUNS, key, run_row(summary, sc, "reference", "default", "closed_loop")
        )
        qp = StepQP(G=[1.0], uhat=[0.0], A=np.zeros((0, 1)), b=[], lb=[-1.0], ub=[1.0])
        seq = QPSequence([qp], [solvers.solve(qp, "reference")])
        storage.write_part(
            tmp_path,
            storage.PROBLEMS,
            key,
            problem_rows(sc, "reference", "default", "closed_loop", seq),
        )
    meta = {"scenarios": {s: {"formulation": k} for s, k in KINDS.items()}, "profiles": {}}
    storage.write_json_atomic(meta, tmp_path / "meta.json")
    return tmp_path


def _by(res):
    frame = safety.runs_frame(res, "mid")
    return safety.by_formulation(frame).set_index(["kind", "solver"]), frame


def test_per_formulation_share_clearance_path_error_fallbacks_infeasible_time(folder):
    by, _ = _by(read_results(folder))
    r = by.loc[("fuzzy_weighting", "reference")]
    assert (r.collision_free, r.scenarios, r.share) == (1, 2, 0.5)  # case_i collides
    assert r.least_clearance == pytest.approx(-0.004)
    assert (r.p50_path_error, r.max_path_error) == pytest.approx((0.3e-3, 0.5e-3))
    x = by.loc[(SOFT, "x")]
    assert (x.collision_free, x.fallbacks, x.infeasible) == (1, 4, 1)
    assert x.least_clearance == pytest.approx(-0.001)
    assert x.p50_call_time == pytest.approx(7e-6)  # median of the runs' p50: 6 and 8 us
    assert by.loc[(SOFT, "reference")].share == 1.0


def test_refusals_that_led_to_a_collision_the_reference_avoids(folder):
    _, frame = _by(read_results(folder))
    ref = safety.refusals(frame).set_index("solver")
    # x: 3 + 1 refused steps in 2 runs; case_i@soft collides where the reference does not
    # (a refusal collision); case_i under the weighting collides without refusals, but so
    # does the reference there: neither counts
    assert ref.loc["x", ["refused", "runs_refused", "refusal_collisions"]].tolist() == [4, 2, 1]
    assert ref.loc["x", "collisions_unexplained"] == 0
    assert ref.loc["reference", "refusal_collisions"] == 0


def test_path_goal_where_computable_and_why_not_elsewhere(folder):
    res = read_results(folder)
    frame = safety.runs_frame(res, "mid")
    # case_i's twin clears its obstacle by 20 mm >= d_s = 10 mm: eligible; gen-s0 has no
    # scenario in the folder: not computable
    goal = safety.path_goal(res, frame, twins={"case_i": 0.020})
    assert goal["per_kind"]["fuzzy_weighting"] == {
        "eligible": 1,
        "met": {"reference": (1, 1), "x": (1, 1)},
    }
    assert goal["per_kind"][SOFT]["met"] == {"reference": (0, 1), "x": (0, 1)}  # 2 and 9 mm
    assert list(goal["not_computable"]) == ["gen-s0"]
    assert "not computable for 1 scenarios" in safety.goal_text(goal)
    tight = safety.path_goal(res, frame, twins={"case_i": 0.005})  # inside d_s
    assert tight["per_kind"]["fuzzy_weighting"]["eligible"] == 0


def test_the_safety_finding_comes_first_and_says_it(folder, monkeypatch):
    res = read_results(folder)
    monkeypatch.setattr(safety, "twin_clearance", lambda sc: 0.020)
    anchors = {k: "a" for k in ("solvers", "failures", "closed_loop", "jobs", "claims")}
    out = findings.compute(res, _groups(), None, anchors | {"safety": safety.ANCHOR})
    f = out[0]
    assert f.id == "safety_mid" and f.link == safety.ANCHOR
    assert f.values["kinds"]["fuzzy_weighting"]["reference_share"] == 0.5
    assert f.values["kinds"][SOFT]["all_clear"] == ["reference"]
    assert f.values["refusals"]["x"] == (4, 1)
    assert "x 1" in f.text and "`fuzzy_weighting`: the reference finishes 50.0% (1/2)" in f.text
    md = to_markdown(safety.blocks(*safety.analyse(res, "mid", {"case_i": 0.02})))
    assert (
        "| `velocity_damper+soft` | x | 50.0% (1/2) | -1.000 | 4.700 | 9.000 | 4 | 1 | 7.0 |" in md
    )


def test_no_safety_finding_without_several_formulations(folder):
    res = read_results(folder)
    res.runs = res.runs[~res.runs["scenario"].str.contains("@")]
    assert safety.analyse(res, "mid") is None
    assert findings.safety(res, "mid", "") is None


def _groups():
    from bench.report.groups import load_groups

    return load_groups()


def test_a_kept_formulation_variant_file_loads_back_under_its_name(folder):
    """The folder keeps a generated variant's file under its ``@`` name, which a scenario
    file may not carry: the reader loads it under its base name and gives it its own."""
    import scenarios

    v = scenarios.with_formulation(scenarios.generate("random", 0), SOFT)
    copy = storage.scenario_file(folder, v.name)
    copy.parent.mkdir(parents=True, exist_ok=True)
    copy.write_text(v.text)
    sc = read_results(folder).scenario(v.name)
    assert (sc.name, sc.formulation.variant) == (v.name, SOFT)
    assert sc.obstacles == v.obstacles and sc.text == v.text
