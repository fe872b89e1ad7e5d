"""qpbenchmark's success criterion per step (bench.results.qpb_criterion) and the steps table's
dual columns (bench.results.rows): issue 11."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import solvers
from bench.results import qpb_criterion, rows, storage
from bench.plan.suites import Job
from solvers import Solution, Status, StepQP
from solvers.solution import Duals

# min u0^2 + u1^2 s.t. u0 + u1 = 1, u0 <= 0.2: u = (0.2, 0.8), eq = -1.6, upper0 = 1.2
# (stationarity: 2u + eq + upper - lower = 0 -> 0.4 - 1.6 + 1.2 = 0, 1.6 - 1.6 = 0)
QP = StepQP(G=[1.0, 1.0], uhat=[0.0, 0.0], A=[[1.0, 1.0]], b=[1.0], lb=[-1, -1], ub=[0.2, 1])
U = np.array([0.2, 0.8])
RIGHT = Duals(eq=[-1.6], lower=[0.0, 0.0], upper=[1.2, 0.0], rows=[])
JOB = Job("s", "replay", "mid", "x")


def test_the_shipped_thresholds_are_qpbenchmark_s_per_profile():
    for profile, tol in (("low", 1e-3), ("mid", 1e-6), ("high", 1e-9), ("default", 1.0)):
        t = qpb_criterion.thresholds(profile)
        assert t is not None and (t.primal, t.dual, t.gap) == (tol, tol, tol)
    mid = qpb_criterion.thresholds("mid")
    assert mid is not None and mid.settings == "mid_accuracy"
    assert qpb_criterion.thresholds("nonesuch") is None


@pytest.mark.parametrize(
    "text, match",
    [
        ("[profiles.mid]\nsettings='m'\nprimal=1e-6\ndual=1e-6\n", r"missing key\(s\) \['gap'\]"),
        ("[profiles.mid]\nsettings='m'\nprimal=-1\ndual=1\ngap=1\n", r"profiles.mid.primal"),
        ("[profiles.zz]\nsettings='m'\nprimal=1\ndual=1\ngap=1\n", r"profiles.zz: unknown profile"),
        ("[profiles.mid]\nsettings=''\nprimal=1\ndual=1\ngap=1\n", r"profiles.mid.settings"),
        ("[other]\n", r"unknown top-level key"),
        ("not toml ][", r"cannot read"),
    ],
)
def test_a_bad_thresholds_file_is_refused_naming_file_and_key(tmp_path, text, match):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(qpb_criterion.CriterionError, match=match) as exc:
        qpb_criterion.load(path)
    assert str(path) in str(exc.value)


def test_the_verdict_needs_a_claimed_success_and_all_three_measures_below():
    t = qpb_criterion.thresholds("mid")
    assert qpb_criterion.qpb_success(True, 1e-7, 1e-7, 1e-7, t) is True
    assert qpb_criterion.qpb_success(True, 1e-6, 1e-7, 1e-7, t) is False  # strict, as qpb
    assert qpb_criterion.qpb_success(True, 1e-7, 2e-6, 1e-7, t) is False
    assert qpb_criterion.qpb_success(True, 1e-7, 1e-7, 2e-6, t) is False
    assert qpb_criterion.qpb_success(False, 0.0, 0.0, 0.0, t) is False
    assert qpb_criterion.qpb_success(True, 0.0, math.nan, math.nan, t) is None  # no duals
    assert qpb_criterion.claimed_success("inaccurate", {"claimed_status": "optimal"})
    assert not qpb_criterion.claimed_success("inaccurate", {})


def test_step_rows_store_the_duals_and_qpbenchmark_s_measures(tmp_path):
    wrong = Duals(eq=[1.6], lower=[0.0, 0.0], upper=[1.2, 0.0], rows=[])
    sols = [
        Solution(Status.OPTIMAL, u=U, duals=RIGHT),
        Solution(Status.OPTIMAL, u=U, duals=wrong),
        Solution(Status.OPTIMAL, u=U),  # no multipliers
        Solution(Status.MAX_ITER),
    ]
    df = pd.DataFrame(rows.step_rows(JOB, [QP] * 4, sols, [U] * 4, 0, 1e-6))
    assert df["dual_residual"].iloc[0] == pytest.approx(0.0, abs=1e-14)
    assert df["dual_residual"].iloc[1] == pytest.approx(3.2)  # the eq sign flipped: 2 x 1.6
    assert df["duality_gap"].iloc[0] == pytest.approx(0.0, abs=1e-14)
    assert df["qpb_success"].tolist() == [True, False, None, False]
    assert df["passed"].tolist() == [True, True, True, False]
    # the logged stationarity is the duals' (wrong: 3.2), else the estimate's (0)
    assert df["stationarity"].tolist() == pytest.approx([0.0, 3.2, 0.0, math.nan], nan_ok=True)
    assert math.isnan(df["dual_residual"].iloc[2]) and df["dual_eq"].iloc[2] is None
    storage.write_part(tmp_path, storage.STEPS, "k", df)
    back = storage.read_table(tmp_path, storage.STEPS)
    d0 = rows.duals_of_row(back.iloc[0])
    assert d0 is not None and d0.eq.tolist() == [-1.6] and d0.upper.tolist() == [1.2, 0.0]
    assert rows.duals_of_row(back.iloc[2]) is None
    assert back["qpb_success"].tolist() == [True, False, None, False]


def test_a_real_solver_s_row_is_judged_by_both_criteria():
    sol = solvers.make("osqp", profile="mid").solve(QP)
    ref = solvers.solve(QP, "reference")
    row = rows.step_rows(JOB, [QP], [sol], [ref.u], 0, 1e-6)[0]
    assert row["passed"] and row["qpb_success"] is True
    assert row["dual_residual"] < 1e-6 and row["duality_gap"] < 1e-6
