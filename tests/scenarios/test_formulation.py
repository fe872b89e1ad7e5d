"""The formulation axis: the [formulation] table, the velocity-damper rows, closed loop."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import scenarios
import solvers
from scenarios.config import with_formulation
from scenarios.formulation import (
    TRACKING_WEIGHT,
    FormulationSettings,
    damper_rows,
    soften_tracking,
)
from scenarios.geometry import Circle
from scenarios.loop import fallback, fallback_step, row_safe_fallback


def _write(tmp_path, body: str):
    p = tmp_path / "s.toml"
    p.write_text(f'base = "case_ii"\n[formulation]\n{body}\n')
    return p


@pytest.mark.parametrize(
    "body,key",
    [
        ('kind = "barrier"', "formulation.kind"),
        ("safety_distance_mm = 90.0", "formulation.safety_distance_mm"),
        ("influence_distance_mm = 5.0", "formulation.safety_distance_mm"),
        ("damper_gain_mm_s = -1.0", "formulation.damper_gain_mm_s"),
    ],
)
def test_bad_formulation_is_refused_naming_file_key_value(tmp_path, body, key):
    path = _write(tmp_path, body)
    with pytest.raises(scenarios.ScenarioError, match=rf"s\.toml.*{key}"):
        scenarios.load(path)


def test_shipped_scenarios_default_to_the_paper_and_switch_kind():
    for name in scenarios.planar_names():
        sc = scenarios.load(name)
        assert sc.formulation.kind == "fuzzy_weighting"
        for kind in scenarios.FORMULATIONS:
            assert with_formulation(sc, kind).formulation.variant == kind


def test_damper_row_is_the_clearance_derivative():
    """Row j of C, times -delta/row_unit... : finite differences of the clearance agree
    with the analytic gradient the row is built from."""
    arm = scenarios.load("case_ii").arm
    q = np.array([2.0, -1.9, -1.7])
    obs = (Circle((0.30, 0.31), 0.05),)
    s = FormulationSettings("velocity_damper", influence_distance=10.0)  # every pair in range
    delta, unit = 1e-2, 1e-3
    C, d = damper_rows(arm.joint_positions(q), obs, s, 0.05, delta, unit)
    from scenarios.geometry import link_clearances

    for j in range(3):
        h = 1e-7
        dq = np.eye(3)[j] * h
        fd = (
            link_clearances(arm.joint_positions(q + dq), obs)
            - link_clearances(arm.joint_positions(q - dq), obs)
        ) / (2 * h)
        np.testing.assert_allclose(-C[:, j] * unit / delta, fd, atol=1e-6)
    assert (d > 0).all()


def test_pairs_beyond_the_influence_distance_get_a_neutral_row():
    arm = scenarios.load("case_ii").arm
    obs = (Circle((5.0, 5.0), 0.05),)
    C, d = damper_rows(
        arm.joint_positions(np.zeros(3)), obs, FormulationSettings(), 0.05, 1e-2, 1e-3
    )
    assert C.shape == (3, 3) and not C.any() and (d == 1.0).all()


def test_damper_keeps_the_safety_distance_in_closed_loop():
    """case_ii under velocity_damper with the reference: no collision and the clearance
    never below d_s (10 mm in the file) by more than rounding; the rows are in every QP."""
    sc = with_formulation(scenarios.load("case_ii"), "velocity_damper")
    tr = scenarios.simulate(sc, solvers.make("reference"))
    s = tr.summary()
    assert s["collisions"] == 0 and s["fallbacks"] == 0
    assert s["min_clearance"] >= sc.formulation.safety_distance - 1e-6
    assert all(qp.p == 3 and (qp.G == 1.0).all() for qp in tr.qps)


# ------------------------------------------------------------------ soft tracking


def _qp(b, lb=-1.0, ub=1.0, C=None, d=None):
    """A 3-joint step: two tracking rows, a box, optional avoidance rows."""
    A = np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 0.0]])
    return solvers.StepQP(
        G=np.array([1.0, 2.0, 3.0]),
        uhat=np.array([0.1, -0.2, 0.3]),
        A=A,
        b=np.asarray(b, dtype=float),
        lb=np.full(3, lb),
        ub=np.full(3, ub),
        C=C,
        d=d,
    )


def test_soft_tracking_is_feasible_where_the_tracking_asks_the_impossible():
    hard = _qp([10.0, 0.0])  # |u| <= 1 cannot sum to 10
    assert not solvers.solve(hard, "reference").ok
    soft = soften_tracking(hard, TRACKING_WEIGHT)
    assert (soft.n, soft.m) == (5, 2) and soft.G[3:].tolist() == [TRACKING_WEIGHT] * 2
    sol = solvers.solve(soft, "reference")
    assert sol.status is solvers.Status.OPTIMAL
    u = sol.u[:3]
    np.testing.assert_allclose(u[:2], [1.0, 1.0], atol=1e-9)  # as far as the box lets
    # the slacks' boxes are never what stops them
    assert (np.abs(sol.u[3:]) < 0.5 * soft.ub[3:]).all()


def test_soft_tracking_equals_hard_tracking_to_the_documented_miss_where_hard_is_feasible():
    hard = _qp([0.6, 0.1])
    ref = solvers.solve(hard, "reference")
    soft = solvers.solve(soften_tracking(hard, TRACKING_WEIGHT), "reference")
    miss = np.abs(hard.A @ soft.u[:3] - hard.b).max()
    lam = np.abs(ref.duals.eq).max()
    assert miss <= lam / (2 * TRACKING_WEIGHT) * 1.01 + 1e-12
    assert np.abs(soft.u[:3] - ref.u).max() < 1e-3


def test_soft_tracking_keeps_the_avoidance_rows_hard():
    C, d = np.array([[1.0, 0.0, 0.0]]), np.array([-0.5])  # u_0 <= -0.5
    soft = soften_tracking(_qp([0.6, 0.1], C=C, d=d), TRACKING_WEIGHT)
    assert soft.p == 1 and soft.C[:, 3:].tolist() == [[0.0, 0.0]]
    sol = solvers.solve(soft, "reference")
    assert sol.ok and sol.u[0] <= -0.5 + 1e-9


def test_soft_variant_of_a_scenario_replays_as_run():
    sc = with_formulation(scenarios.load("case_ii"), "velocity_damper+soft")
    assert sc.name == "case_ii@velocity_damper+soft"
    assert (sc.formulation.kind, sc.formulation.tracking) == ("velocity_damper", "soft")
    table = tomllib.loads(sc.text)["formulation"]
    assert (table["kind"], table["tracking"]) == ("velocity_damper", "soft")
    hard = with_formulation(scenarios.load("case_ii"), "velocity_damper")
    assert "tracking" not in tomllib.loads(hard.text)["formulation"]  # reads as before


@pytest.mark.parametrize(
    "body,key",
    [('tracking = "loose"', "formulation.tracking"), ("tracking_weight = 0", "tracking_weight")],
)
def test_bad_tracking_is_refused_naming_file_key_value(tmp_path, body, key):
    with pytest.raises(scenarios.ScenarioError, match=rf"s\.toml.*{key}"):
        scenarios.load(_write(tmp_path, body))


def test_case_i_under_the_soft_damper_has_no_infeasible_step_and_no_collision():
    """Hard tracking and the damper conflict on 38 of case (i)'s steps; soft tracking
    gives every step a solution that keeps the rows."""
    sc = with_formulation(scenarios.load("case_i"), "velocity_damper+soft")
    tr = scenarios.simulate(sc, solvers.make("reference"))
    s = tr.summary()
    assert s["collisions"] == 0 and s["fallbacks"] == 0
    assert all(st.solution.status is solvers.Status.OPTIMAL for st in tr.steps)
    assert s["min_clearance"] >= sc.formulation.safety_distance - 1e-6


# ------------------------------------------------------------------ the row-safe fallback


class _Wrong(solvers.Solver):
    """Claims optimal with u = the upper bounds: far from the rows (never applied)."""

    name = "test-wrong"
    packages = ()
    how = "test double"

    def _solve(self, qp):
        return solvers.Solution(solvers.Status.OPTIMAL, np.array(qp.ub, dtype=float))


def test_a_refused_answer_is_never_applied_and_the_fallback_keeps_the_rows():
    sc = with_formulation(scenarios.load("case_ii"), "velocity_damper")
    tr = scenarios.simulate(sc, _Wrong())
    assert all(st.fallback for st in tr.steps)
    for st in tr.steps:
        assert not np.array_equal(st.u, st.qp.ub)  # the wrong answer never moved the arm
        assert st.fallback_kind == "least_violation"
        assert st.qp.inequality_violation(st.u) <= 1e-9
    assert tr.summary()["fallback_kinds"] == {"least_violation": len(tr.steps)}
    assert set(tr.frame()["fallback_kind"]) == {"least_violation"}


def test_rows_no_step_can_meet_get_the_least_violation_step():
    # u_0 <= -2 cannot hold in the box [-1, 1]: the least violation is u_0 = -1
    qp = _qp([0.0, 0.0], C=np.array([[1.0, 0.0, 0.0]]), d=np.array([-2.0]))
    u, kind = row_safe_fallback(qp, 3)
    assert kind == "least_violation" and u[0] == pytest.approx(-1.0, abs=1e-9)
    brake = np.clip(0.0, qp.lb, qp.ub)
    assert qp.inequality_violation(u) < qp.inequality_violation(brake)


def test_without_rows_the_paper_fallback_is_unchanged():
    qp = _qp([0.6, 0.1])
    u, kind = fallback(qp, "least_squares", 3)
    assert kind == "least_squares"
    np.testing.assert_array_equal(u, fallback_step(qp, "least_squares"))


# ------------------------------------------------------------------ the damper scales with the arm


def test_the_paper_arm_keeps_the_printed_damper_constants_bit_for_bit():
    for name in ("case_i", "case_ii", "case_i_free"):
        f = scenarios.load(name).formulation
        assert (f.influence_distance, f.safety_distance, f.damper_gain) == (0.08, 0.01, 0.05)


def test_the_damper_constants_scale_with_the_reach():
    from scenarios.formulation import damper_scale, from_table

    sc = scenarios.load("case_ii")
    table = tomllib.loads(sc.text)["formulation"]
    assert damper_scale(sc.arm.reach) == 1.0
    f = from_table(sc.source, table, reach=sc.arm.reach * 2)
    assert damper_scale(sc.arm.reach * 2) == pytest.approx(2.0)
    assert (f.influence_distance, f.safety_distance, f.damper_gain) == pytest.approx(
        (0.16, 0.02, 0.10)
    )
    same = from_table(sc.source, {**table, "reference_reach_mm": 2100.0}, reach=2.1)
    assert same.safety_distance == 0.01  # the file's values hold at its reference reach


def test_a_longer_arm_file_gets_scaled_damper_constants(tmp_path):
    """A whole file: the arm's reach sets the constants (1.5 x the paper arm)."""
    data = tomllib.loads(scenarios.load("case_ii").text)
    data["robot"]["link_lengths_mm"] = [600.0, 600.0, 375.0]
    data["path"]["velocity_mm_s"] = [0.0, 5.0]
    data["path"]["duration_s"] = 2.0
    data.pop("obstacles", None)
    data["name"] = "longer"
    from scenarios.config import to_text

    p = tmp_path / "longer.toml"
    p.write_text(to_text(data))
    f = scenarios.load(p).formulation
    assert f.safety_distance == pytest.approx(0.015)
    assert f.influence_distance == pytest.approx(0.12)
    assert f.damper_gain == pytest.approx(0.075)


def test_a_spatial_arm_scales_by_its_chain_length():
    from scenarios.spatial.config import chain_reach

    sc = scenarios.load("pa10_line")
    reach = chain_reach(sc.arm.kinematics(sc.q0))
    assert reach == pytest.approx(chain_reach(sc.arm.kinematics(sc.q0 + 0.4)))  # any q
    assert sc.formulation.safety_distance == pytest.approx(0.01 * reach / 1.05)


def test_bad_reference_reach_is_refused_naming_file_key_value(tmp_path):
    with pytest.raises(scenarios.ScenarioError, match=r"s\.toml.*reference_reach_mm.*-1"):
        scenarios.load(_write(tmp_path, "reference_reach_mm = -1.0"))


# ------------------------------------------------------------------ yield tracking


def test_yield_is_selectable_and_replays_as_run():
    assert "fuzzy_weighting+yield" in scenarios.FORMULATIONS
    sc = with_formulation(scenarios.load("case_i"), "fuzzy_weighting+yield")
    assert (sc.formulation.kind, sc.formulation.tracking) == ("fuzzy_weighting", "yield")
    assert tomllib.loads(sc.text)["formulation"]["tracking"] == "yield"


def test_yield_softens_the_tracking_only_while_a_link_is_in_danger():
    """The slacks weigh danger_tracking_weight in danger, tracking_weight elsewhere; the
    paper's weighting shapes the joints' part of the cost unchanged."""
    sc = with_formulation(scenarios.load("case_i"), "fuzzy_weighting+yield")
    paper = scenarios.simulate(scenarios.load("case_i"), solvers.make("reference"))
    tr = scenarios.simulate(sc, solvers.make("reference"))
    form = sc.formulation
    n = sc.arm.n
    seen = set()
    for st, ref in zip(tr.steps, paper.steps):
        w = st.qp.G[n:]
        danger = bool(st.danger.any())
        seen.add(danger)
        expected = form.danger_tracking_weight if danger else form.tracking_weight
        assert np.all(w == expected)
        if st.step == 0:
            np.testing.assert_array_equal(st.qp.G[:n], ref.qp.G)
    assert seen == {True, False}  # case (i) passes in and out of danger


def test_yield_avoids_where_exact_tracking_cannot():
    """pa10 seed 8: with exact tracking no step keeps the start clearance (the least loss
    is > 0), so the paper's weighting collides; yielding it does not."""
    from bench.results.judge import closed_loop_figures

    sc = scenarios.generate("pa10", 8)
    hard = closed_loop_figures(scenarios.simulate(sc, solvers.make("reference")))
    soft = closed_loop_figures(
        scenarios.simulate(with_formulation(sc, "fuzzy_weighting+yield"), solvers.make("reference"))
    )
    assert hard is not None and soft is not None
    assert hard["collisions"] > 0
    assert soft["collisions"] == 0


@pytest.mark.parametrize("body", ["danger_tracking_weight = 0", "danger_tracking_weight = 1e5"])
def test_bad_danger_tracking_weight_is_refused_naming_file_key_value(tmp_path, body):
    with pytest.raises(scenarios.ScenarioError, match=r"s\.toml.*danger_tracking_weight"):
        scenarios.load(_write(tmp_path, body))
