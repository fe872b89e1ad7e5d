"""bench.report.formulations on a tiny hand-made results folder: one base scenario under two
kinds, two solvers, figures computed by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import solvers
from bench.plan.suites import Job
from bench.report.document import to_markdown
from bench.report.sections import formulations
from bench.results import storage
from bench.results.reader import read_results
from bench.results.rows import job_row, problem_rows, run_row
from bench.run.worker import QPSequence
from solvers import StepQP
from tests.bench.report_runs import step_row

DT = 0.1  # s
KINDS = {"s": "fuzzy_weighting", "s@velocity_damper": "velocity_damper"}
#: (scenario, solver) -> (replay per-step times s, closed-loop min clearance m, collisions,
#: fallbacks, dq_0 per step rad)
CASES = {
    ("s", "a"): ((10e-6, 20e-6, 30e-6), 0.004, 0, 0, (0.0, 0.01, 0.02)),
    ("s", "b"): ((5e-6, 5e-6, 5e-6), -0.002, 2, 1, (0.0, 0.0, 0.0)),
    ("s@velocity_damper", "a"): ((40e-6, 40e-6, 50e-6), 0.010, 0, 0, (0.0, 0.03, 0.01)),
    ("s@velocity_damper", "b"): ((6e-6, 8e-6, 7e-6), 0.011, 0, 3, (0.0, 0.0, 0.0)),
}


def _steps(scenario: str, solver: str, mode: str, times) -> pd.DataFrame:
    return pd.DataFrame(
        [
            step_row(
                scenario=scenario,
                solver=solver,
                mode=mode,
                step=k,
                t=t,
                passed=solver == "a" or k > 0,  # b fails its first step
            )
            for k, t in enumerate(times)
        ]
    )


@pytest.fixture
def folder(tmp_path):
    ledger = storage.Ledger(tmp_path)
    for (sc, so), (times, clear, coll, fb, dq0) in CASES.items():
        for mode in ("replay", "closed_loop"):
            job = Job(sc, mode, "mid", so)
            storage.write_part(tmp_path, storage.STEPS, job.job_id, _steps(sc, so, mode, times))
            ledger.add(job_row(job, "done", "", 1.0, 1, 1, True, "now"))
        keys = {"scenario": sc, "solver": so, "profile": "mid", "mode": "closed_loop"}
        traj = pd.DataFrame(
            {**keys, "step": range(3), "t": np.arange(3) * DT, "dq_0": dq0, "dq_1": 0.0}
        )
        storage.write_part(tmp_path, storage.TRAJECTORIES, f"{sc}/{so}/mid/closed_loop", traj)
        summary = {"steps": 3, "max_path_error": 1e-4, "rms_path_error": 1e-5}
        summary |= {"min_clearance": clear, "min_clearance_per_link": [clear]}
        summary |= {"collisions": coll, "fallbacks": fb}
        run = run_row(summary, sc, so, "mid", "closed_loop")
        storage.write_part(tmp_path, storage.RUNS, f"{sc}/{so}/mid/closed_loop", run)
    # every replayed scenario's replay source, as the runner writes it (the reader
    # verifies the folder against the ledger: issue 10)
    for sc in dict.fromkeys(sc for sc, _ in CASES):
        key = storage.source_key(sc)
        src = {"scenario": sc, "solver": "reference", "profile": "default", "mode": "closed_loop"}
        storage.write_part(tmp_path, storage.TRAJECTORIES, key, pd.DataFrame([{**src, "step": 0}]))
        summary = {"steps": 1, "max_path_error": 0.0, "rms_path_error": 0.0}
        summary |= {"min_clearance": 1.0, "min_clearance_per_link": [1.0]}
        summary |= {"collisions": 0, "fallbacks": 0}
        run = run_row(summary, sc, "reference", "default", "closed_loop")
        storage.write_part(tmp_path, storage.RUNS, key, run)
        qp = StepQP(G=[1.0], uhat=[0.0], A=np.zeros((0, 1)), b=[], lb=[-1.0], ub=[1.0])
        seq = QPSequence([qp], [solvers.solve(qp, "reference")])
        problems = problem_rows(sc, "reference", "default", "closed_loop", seq)
        storage.write_part(tmp_path, storage.PROBLEMS, key, problems)
    meta = {"scenarios": {s: {"formulation": k} for s, k in KINDS.items()}, "profiles": {}}
    storage.write_json_atomic(meta, tmp_path / "meta.json")
    return tmp_path


def test_closed_loop_figures_per_solver_and_formulation(folder):
    res = read_results(folder)
    assert formulations.axis(res)[["scenario", "kind"]].values.tolist() == [
        list(kv) for kv in KINDS.items()
    ]
    cl = formulations.closed_loop_frame(res, "mid").set_index(["solver", "kind"])
    # a under the damper: dq_0 0 -> 0.03 -> 0.01: largest change 0.03 rad in 0.1 s
    assert cl.loc[("a", "velocity_damper"), "smoothness"] == pytest.approx(0.3)
    assert cl.loc[("a", "fuzzy_weighting"), "smoothness"] == pytest.approx(0.1)
    assert cl.loc[("b", "fuzzy_weighting"), "collisions"] == 2
    assert cl.loc[("a", "fuzzy_weighting"), "p50_time"] == pytest.approx(20e-6)
    md = to_markdown(formulations.blocks(res))
    # overview: under fuzzy_weighting 1 of 2 solvers collision-free, 2 collision steps,
    # least clearance -2 mm; under the damper both free, 1 solver with fallbacks
    assert "| s | fuzzy_weighting | 2 | 1 | 2 | 1 | -2.000 |" in md
    assert "| s | velocity_damper | 2 | 2 | 0 | 1 | 10.000 |" in md
    assert "| a | velocity_damper | 10.000 | 0 | 0.100 | 17.189 | 0 | 40.0 |" in md


def test_replay_success_p50_and_the_cost_of_the_rows(folder):
    res = read_results(folder)
    md = to_markdown(formulations.blocks(res))
    # a: p50 20 us without rows, 40 us with: ratio 2.00; b: 2 of 3 pass, p50 5 vs 7 us
    assert "| a | 100.0% | 20.0 | 100.0% | 40.0 | 2.00 |" in md
    assert "| b | 66.7% | 5.0 | 66.7% | 7.0 | 1.40 |" in md


def test_no_axis_no_section(folder):
    res = read_results(folder)
    res.meta["scenarios"] = {"s": {"formulation": "fuzzy_weighting"}}
    res.runs = res.runs[res.runs["scenario"] == "s"]
    res.jobs = res.jobs[res.jobs["scenario"] == "s"]
    assert formulations.blocks(res) == []
