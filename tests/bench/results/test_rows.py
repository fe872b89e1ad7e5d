"""bench.results.rows and bench.results.metrics with inequality rows C u <= d: stored, round-tripped,
counted in pass/fail like a bound."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bench.results import metrics, rows, storage

from bench.run import sources
from bench.plan.suites import Job
from bench.run.worker import QPSequence
from solvers import Solution, Status, StepQP


def qp_with_row() -> StepQP:
    # min u0^2 + u1^2  s.t. u0 + u1 = 1, -10 <= u <= 10, u0 - u1 <= -0.2
    # unconstrained by the row: u = (0.5, 0.5) violates it; with it active: u = (0.4, 0.6)
    return StepQP(
        G=[1.0, 1.0],
        uhat=[0.0, 0.0],
        A=[[1.0, 1.0]],
        b=[1.0],
        lb=[-10.0, -10.0],
        ub=[10.0, 10.0],
        C=[[1.0, -1.0]],
        d=[-0.2],
    )


def qp_without_rows() -> StepQP:
    return StepQP(G=[1.0, 2.0], uhat=[0.1, 0.0], A=[[1.0, 1.0]], b=[1.0], lb=[-1, -1], ub=[1, 1])


def test_row_violation_is_measured_and_fails_the_step():
    qp = qp_with_row()
    ref = np.array([0.4, 0.6])
    right = metrics.step_errors(qp, ref, ref)
    assert right.ineq_violation <= 1e-15 and metrics.passed(True, right, 1e-9)
    # (0.5, 0.5): C u - d = 0 + 0.2 = 0.2 of violation; equality and bounds hold
    wrong = metrics.step_errors(qp, np.array([0.5, 0.5]), ref)
    assert wrong.ineq_violation == pytest.approx(0.2)
    assert wrong.eq_residual == 0.0 and wrong.bound_violation == 0.0
    assert not metrics.passed(True, wrong, 0.15)
    # without rows the two columns are 0
    e = metrics.step_errors(qp_without_rows(), np.array([0.5, 0.5]), np.array([0.5, 0.5]))
    assert e.ineq_violation == 0.0 and e.complementarity == 0.0


def test_step_rows_carry_the_row_residuals_and_the_summary_their_max():
    qp = qp_with_row()
    job = Job("s", "replay", "mid", "x")
    sols = [
        Solution(Status.OPTIMAL, u=np.array([0.5, 0.5])),
        Solution(Status.OPTIMAL, u=np.array([0.4, 0.6])),
    ]
    ref = [np.array([0.4, 0.6])] * 2
    df = pd.DataFrame(rows.step_rows(job, [qp, qp], sols, ref, 0, 1e-6))
    assert df["ineq_violation"].tolist() == pytest.approx([0.2, 0.0], abs=1e-15)
    assert df["passed"].tolist() == [False, True]
    storage.to_table(storage.STEPS, df)  # matches the stored schema
    summ = metrics.summarise_steps(df)
    assert summ["max_ineq_violation"].iloc[0] == pytest.approx(0.2)
    # a steps table stored before the rows existed: the maxima read 0
    old = metrics.summarise_steps(df.drop(columns=["ineq_violation", "complementarity"]))
    assert old["max_ineq_violation"].iloc[0] == 0.0


@pytest.mark.parametrize("make", [qp_with_row, qp_without_rows])
def test_problems_table_round_trips_through_storage(tmp_path, make):
    qp = make()
    seq = QPSequence([qp, qp], [Solution(Status.OPTIMAL, u=np.array([0.4, 0.6]))] * 2)
    df = rows.problem_rows("s", storage.REFERENCE, storage.REFERENCE_PROFILE, "replay", seq)
    storage.write_part(tmp_path, storage.PROBLEMS, storage.source_key("s"), df)
    back = sources.load_source(tmp_path, "s")
    assert back is not None and len(back.qps) == 2
    for q in back.qps:
        assert (q.C is None) == (qp.C is None)
        assert q.p == qp.p
        for name in ("G", "uhat", "A", "b", "lb", "ub", "C", "d"):
            a, b = getattr(q, name), getattr(qp, name)
            assert (a is None and b is None) or np.array_equal(a, b)
    assert storage.read_table(tmp_path, storage.PROBLEMS)["p"].tolist() == [qp.p] * 2


def test_a_problems_part_without_row_columns_reads_as_qps_without_rows(tmp_path):
    qp = qp_without_rows()
    seq = QPSequence([qp], [Solution(Status.OPTIMAL, u=np.array([0.5, 0.5]))])
    df = rows.problem_rows("s", "reference", "default", "replay", seq)
    old = df.drop(columns=["p", "C", "d"]).iloc[0].to_dict()
    back = rows.qp_of_row(old)
    assert back.C is None and back.p == 0 and np.array_equal(back.A, qp.A)


def test_step_rows_store_the_call_time_of_a_real_front_end():
    """The stored call_time is the whole adapter call (Solution.call_time): for qpsolvers
    more than its whole solve_problem call, itself more than the backend's own solve."""
    import solvers

    if "qpsolvers-daqp" not in solvers.available():
        pytest.skip("qpsolvers-daqp not installed")
    qp = qp_without_rows()
    sol = solvers.make("qpsolvers-daqp", profile="mid").solve(qp)
    df = pd.DataFrame(rows.step_rows(Job("s", "replay", "mid", "x"), [qp], [sol], [sol.u], 0, 1e-6))
    assert df["call_time"].iloc[0] == sol.call_time >= sol.info["wall_time"]
    assert df["call_time"].iloc[0] > df["solve_time"].iloc[0]
    # the native time: DAQP's own reported time where qpsolvers passes it on, else the solve
    assert 0 < df["native_time"].iloc[0] <= df["call_time"].iloc[0]
    storage.to_table(storage.STEPS, df)
