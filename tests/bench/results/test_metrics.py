"""bench.results.metrics against values computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.results import metrics
from solvers import StepQP


def qp_2x1() -> StepQP:
    # min u0^2 + u1^2  s.t. u0 + u1 = 1, -10 <= u <= 10  ->  u* = (0.5, 0.5), f* = 0.5
    return StepQP(
        G=[1.0, 1.0], uhat=[0.0, 0.0], A=[[1.0, 1.0]], b=[1.0], lb=[-10.0, -10.0], ub=[10.0, 10.0]
    )


def test_step_errors_by_hand():
    e = metrics.step_errors(qp_2x1(), np.array([0.6, 0.5]), np.array([0.5, 0.5]))
    assert e.err_u == pytest.approx(0.1)
    # f(u) = 0.36 + 0.25 = 0.61, f* = 0.5 -> |0.11| / max(1, 0.5)
    assert e.obj_gap == pytest.approx(0.11)
    assert e.eq_residual == pytest.approx(0.1)
    assert e.bound_violation == 0.0


def test_bound_violation_and_large_objective_scaling():
    qp = StepQP(
        G=[1.0, 1.0], uhat=[0.0, 0.0], A=[[1.0, 1.0]], b=[1.0], lb=[-10.0, -10.0], ub=[10.0, 10.0]
    )
    e = metrics.step_errors(qp, np.array([11.5, -10.5]), np.array([0.5, 0.5]))
    assert e.bound_violation == pytest.approx(1.5)
    assert e.eq_residual == pytest.approx(0.0)
    assert e.err_u == pytest.approx(11.0)
    # f(u) = 132.25 + 110.25 = 242.5; f* = 0.5 -> gap 242.0 (denominator max(1, 0.5) = 1)
    assert e.obj_gap == pytest.approx(242.0)
    qp2 = StepQP(G=[1.0], uhat=[0.0], A=np.zeros((0, 1)), b=[], lb=[-1e3], ub=[1e3])
    # f* = 100 at u* = 10 (pretend reference), f(u) = 121 -> relative gap 21 / 100
    e2 = metrics.step_errors(qp2, np.array([11.0]), np.array([10.0]))
    assert e2.obj_gap == pytest.approx(0.21)
    assert e2.eq_residual == 0.0


def test_no_solution_or_no_reference_is_nan_and_never_passes():
    e = metrics.step_errors(qp_2x1(), None, np.array([0.5, 0.5]))
    assert all(math.isnan(v) for v in (e.err_u, e.obj_gap, e.eq_residual, e.bound_violation))
    assert not metrics.passed(False, e, 1e-6)
    e2 = metrics.step_errors(qp_2x1(), np.array([0.5, 0.5]), None)
    assert math.isnan(e2.err_u) and e2.eq_residual == 0.0
    assert not metrics.passed(True, e2, 1e-6)


def test_passed_at_tolerance():
    qp = qp_2x1()
    ok = metrics.step_errors(qp, np.array([0.5 + 4e-7, 0.5 - 4e-7]), np.array([0.5, 0.5]))
    assert metrics.passed(True, ok, 1e-6)
    assert not metrics.passed(True, ok, 1e-7)
    eq_bad = metrics.step_errors(qp, np.array([0.5 + 4e-7, 0.5 + 4e-7]), np.array([0.5, 0.5]))
    assert eq_bad.eq_residual == pytest.approx(8e-7)
    assert not metrics.passed(True, eq_bad, 5e-7)  # err_u 4e-7 fine, equality 8e-7 not
    assert not metrics.passed(False, ok, 1.0)  # no vector, no pass, whatever the numbers


def test_shifted_geometric_mean_by_hand():
    s = 10e-6
    # (10 + 10) us and (30 + 10) us -> sqrt(20e-6 * 40e-6) - 10e-6
    expected = math.sqrt(20e-6 * 40e-6) - s
    assert metrics.shifted_geometric_mean([10e-6, 30e-6], s) == pytest.approx(expected, rel=1e-12)
    assert metrics.shifted_geometric_mean([5e-6, 5e-6, 5e-6]) == pytest.approx(5e-6, rel=1e-12)
    assert math.isnan(metrics.shifted_geometric_mean([]))
    with pytest.raises(ValueError, match="finite and >= 0"):
        metrics.shifted_geometric_mean([1e-6, -1.0])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(min_value=0.0, max_value=1.0), min_size=1, max_size=30))
def test_shifted_geometric_mean_lies_between_min_and_max(times):
    g = metrics.shifted_geometric_mean(times)
    assert min(times) - 1e-12 <= g <= max(times) + 1e-12
    assert g <= float(np.mean(times)) + 1e-12  # AM-GM on the shifted values


def _steps(rows):
    cols = [
        "scenario",
        "solver",
        "profile",
        "mode",
        "step",
        "repeat",
        "status",
        "setup_time",
        "solve_time",
        "iterations",
        "err_u",
        "obj_gap",
        "eq_residual",
        "bound_violation",
        "stationarity",
        "passed",
        "fallback",
    ]
    return pd.DataFrame(rows, columns=cols)


def test_summarise_steps_by_hand():
    nan = math.nan
    rows = []
    # solver a: 2 steps x 2 repeats, all pass. Per-step medians:
    # step0 median(10, 30) = 20 us, step1 median(40, 40) = 40 us
    for step, times in ((0, (10e-6, 30e-6)), (1, (40e-6, 40e-6))):
        for rep, t in enumerate(times):
            rows.append(
                [
                    "s",
                    "a",
                    "mid",
                    "replay",
                    step,
                    rep,
                    "optimal",
                    1e-6 if step == 0 else 0.0,
                    t,
                    5.0,
                    1e-9 * (step + 1),
                    0.0,
                    1e-12,
                    0.0,
                    0.0,
                    True,
                    False,
                ]
            )
    # solver b: step0 passes at 10 us twice; step1 fails in one repeat (max_iter)
    # -> penalised at 1 s
    for step, rep, t, ok in (
        (0, 0, 10e-6, True),
        (0, 1, 10e-6, True),
        (1, 0, 10e-6, True),
        (1, 1, 10e-6, False),
    ):
        rows.append(
            [
                "s",
                "b",
                "mid",
                "replay",
                step,
                rep,
                "optimal" if ok else "max_iter",
                0.0,
                t,
                nan,
                1e-8 if ok else nan,
                nan,
                0.0 if ok else nan,
                0.0 if ok else nan,
                0.0,
                ok,
                False,
            ]
        )
    out = metrics.summarise_steps(_steps(rows)).set_index("solver")
    a, b = out.loc["a"], out.loc["b"]
    assert a["steps"] == 2 and a["repeats"] == 2
    assert a["success_rate"] == 1.0 and b["success_rate"] == 0.75
    assert b["solved_rate"] == 0.75
    assert a["p50_time"] == pytest.approx(30e-6)  # median of per-step medians (20, 40)
    assert a["max_time"] == pytest.approx(40e-6)
    assert a["p95_time"] == pytest.approx(20e-6 + 0.95 * 20e-6)  # linear interpolation
    assert a["total_setup_time"] == pytest.approx(1e-6)
    assert a["max_err_u"] == pytest.approx(2e-9)
    assert b["max_err_u"] == pytest.approx(1e-8)  # NaN rows ignored
    s = metrics.SHIFT_S
    sgm_a = math.sqrt((20e-6 + s) * (40e-6 + s)) - s
    sgm_b = math.sqrt((10e-6 + s) * (metrics.FAILURE_PENALTY_S + s)) - s
    assert a["sgm_time"] == pytest.approx(sgm_a, rel=1e-9)
    assert b["sgm_time"] == pytest.approx(sgm_b, rel=1e-9)
    assert a["sgm_ratio"] == pytest.approx(1.0)
    assert b["sgm_ratio"] == pytest.approx(sgm_b / sgm_a, rel=1e-9)
    assert b["median_iterations"] != b["median_iterations"]  # NaN: unknown iterations
    assert a["median_iterations"] == 5.0


def test_summarise_groups_are_normalised_separately():
    rows = [
        [
            "s",
            solver,
            "mid",
            mode,
            0,
            0,
            "optimal",
            0.0,
            t,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            True,
            False,
        ]
        for solver, mode, t in (
            ("a", "replay", 1e-6),
            ("b", "replay", 3e-6),
            ("a", "closed_loop", 5e-6),
            ("b", "closed_loop", 2e-6),
        )
    ]
    out = metrics.summarise_steps(_steps(rows)).set_index(["mode", "solver"])["sgm_ratio"]
    assert out[("replay", "a")] == pytest.approx(1.0)
    assert out[("replay", "b")] == pytest.approx(3.0)
    assert out[("closed_loop", "b")] == pytest.approx(1.0)
    assert out[("closed_loop", "a")] == pytest.approx(2.5)


def test_summarise_empty():
    assert metrics.summarise_steps(_steps([])).empty


def test_front_end_time_sums_the_per_step_front_end_entries():
    from bench.results.metrics import front_end_time

    assert front_end_time("{}") == 0.0
    assert front_end_time(
        '{"compile_time": 0.001, "unpack_time": 0.0002, "backend_reported_solve_time": 5.0}'
    ) == pytest.approx(0.0012)
    assert front_end_time('{"build_time": 3e-5, "wall_time": 9e-5}') == pytest.approx(3e-5)


# ------------------------------------------------------------------ call time


def test_call_time_is_the_whole_call_where_timed_else_the_sum_of_its_parts():
    # qpsolvers: the adapter times the whole solve_problem call (wall_time)
    qps = '{"build_time": 3e-6, "wall_time": 5e-6}'
    assert metrics.call_time(0.0, 1e-6, qps) == pytest.approx(5e-6)
    # CVXPY: compile + backend solve + unpack; the set-up of a first step is paid too
    cvx = '{"frontend_compile_time": 2e-6, "unpack_time": 1e-6}'
    assert metrics.call_time(4e-6, 1e-6, cvx) == pytest.approx(8e-6)
    # a network's one-off numba compilation is reported apart, not in the call
    assert metrics.call_time(0.0, 1e-6, '{"jit_compile_time": 2.0}') == pytest.approx(1e-6)
    assert metrics.call_time(0.0, 1e-6, "{}") == pytest.approx(1e-6)


def _timed_steps(times: dict[str, tuple[float, str]], steps: int = 4) -> pd.DataFrame:
    rows = []
    for solver, (solve, info) in times.items():
        for k in range(steps):
            rows.append(
                {
                    "scenario": "s",
                    "solver": solver,
                    "profile": "mid",
                    "mode": "replay",
                    "step": k,
                    "repeat": 0,
                    "status": "optimal",
                    "setup_time": 0.0,
                    "solve_time": solve,
                    "iterations": 1.0,
                    "err_u": 0.0,
                    "obj_gap": 0.0,
                    "eq_residual": 0.0,
                    "bound_violation": 0.0,
                    "stationarity": 0.0,
                    "passed": True,
                    "fallback": False,
                    "info_times": info,
                }
            )
    return pd.DataFrame(rows)


def test_the_call_time_ranking_can_reverse_the_native_ranking():
    # "front" solves its backend in 1 us but its front end takes 99 us; "direct" takes 20 us
    st = _timed_steps({"front": (1e-6, '{"build_time": 99e-6}'), "direct": (20e-6, "{}")})
    s = metrics.summarise_steps(st).set_index("solver")
    assert s.loc["front", "p50_time"] == pytest.approx(1e-6)
    assert s.loc["front", "p50_call_time"] == pytest.approx(100e-6)
    assert s.loc["front", "sgm_ratio"] == 1.0 and s.loc["direct", "sgm_ratio"] > 1.0
    assert s.loc["direct", "sgm_call_ratio"] == 1.0
    # the SGM of a constant time is that time (the shift is added, then taken off): 100 / 20
    assert s.loc["front", "sgm_call_ratio"] == pytest.approx(100 / 20)
    r = metrics.performance_ratios(st).set_index(["solver", "step"])["ratio"]
    assert r.loc[("direct", 0)] == 1.0 and r.loc[("front", 0)] == pytest.approx(5.0)
    rb = metrics.performance_ratios(st, time="native_time").set_index(["solver", "step"])["ratio"]
    assert rb.loc[("front", 0)] == 1.0 and rb.loc[("direct", 0)] == pytest.approx(20.0)
    with pytest.raises(ValueError, match="time must be one of"):
        metrics.performance_ratios(st, time="wall")


def test_a_stored_call_time_is_used_and_a_missing_one_recomputed():
    st = _timed_steps({"a": (1e-6, '{"build_time": 2e-6}')}, steps=2)
    st["call_time"] = [7e-6, np.nan]  # a part stored before the column existed: null
    assert metrics.call_times(st).tolist() == pytest.approx([7e-6, 3e-6])
    assert metrics.call_times(st.drop(columns="call_time")).tolist() == pytest.approx([3e-6] * 2)


_t = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(setup=_t, solve=_t, compile_=_t, unpack=_t, build=_t)
def test_call_time_adds_every_front_end_part_to_the_backend_solve(
    setup, solve, compile_, unpack, build
):
    import json

    info = json.dumps(
        {"frontend_compile_time": compile_, "unpack_time": unpack, "build_time": build}
    )
    t = metrics.call_time(setup, solve, info)
    assert t == pytest.approx(setup + solve + compile_ + unpack + build, abs=1e-15)
    assert t >= solve


def test_native_time_is_the_librarys_own_report_else_the_compiled_call():
    assert metrics.native_time(5e-6, '{"backend_reported_solve_time": 1e-6}') == (
        1e-6,
        "backend_reported_solve_time",
    )
    assert metrics.native_time(5e-6, '{"osqp_run_time": 2e-6}') == (2e-6, "osqp_run_time")
    assert metrics.native_time(5e-6, '{"build_time": 9e-6}') == (5e-6, metrics.NATIVE_FALLBACK)
    st = _timed_steps({"a": (4e-6, "{}")}, steps=2)
    st["native_time"] = [1e-6, np.nan]  # a part stored before the column: the solve time
    assert metrics.native_times(st).tolist() == pytest.approx([1e-6, 4e-6])


def test_a_reported_zero_is_no_native_time():
    # CVXPY reports 0.0 for backends whose time it does not read: the fallback, not a 0
    # every other solver's native ratio would be taken against
    zero = '{"backend_reported_solve_time": 0.0, "osqp_run_time": 3e-6}'
    assert metrics.native_time(5e-6, zero) == (3e-6, "osqp_run_time")
    only = '{"backend_reported_solve_time": 0.0}'
    assert metrics.native_time(5e-6, only) == (5e-6, metrics.NATIVE_FALLBACK)
    st = _timed_steps({"a": (4e-6, "{}")}, steps=2)
    st["native_time"] = [0.0, 2e-6]  # a part stored with the 0
    assert metrics.native_times(st).tolist() == pytest.approx([4e-6, 2e-6])


def test_deadline_shares_by_hand():
    # solver a: 4 solves at 5 us, 50 us, 500 us (passed) and 2 us (failed): within 10 us
    # only the 5 us one counts (1/4), within 100 us two (2/4), within 1 ms three (3/4);
    # solver b: 2 solves, 20 us and 2 ms (passed), and one with no call time (late)
    steps = pd.DataFrame(
        {
            "solver": ["a"] * 4 + ["b"] * 3,
            "n": [3] * 4 + [7] * 3,
            "call_time": [5e-6, 5e-5, 5e-4, 2e-6, 2e-5, 2e-3, math.nan],
            "solve_time": math.nan,  # nothing to recompute a missing call time from
            "passed": [True, True, True, False, True, True, True],
        }
    )
    out = metrics.deadline_shares(steps).set_index("solver")
    assert list(out.columns) == ["solves", "within_10us", "within_100us", "within_1000us"]
    assert out.loc["a"].tolist() == [4, 0.25, 0.5, 0.75]
    assert out.loc["b"].tolist() == [3, 0.0, 1 / 3, 1 / 3]
    by_n = metrics.deadline_shares(steps, deadlines=(1e-4,), by=("n", "solver"))
    assert by_n[["n", "solver", "within_100us"]].values.tolist() == [[3, "a", 0.5], [7, "b", 1 / 3]]
    assert metrics.deadline_shares(steps.iloc[:0]).empty
