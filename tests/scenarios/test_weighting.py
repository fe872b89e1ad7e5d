import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scenarios
from scenarios.proximity import Proximity, proximity
from scenarios.weighting import dexterity, dexterity_weights, eq13, weigh

SETTINGS = scenarios.load("case_i").weighting


def test_eq13_as_printed():
    assert eq13(-1.0, 0.001, 16.0) == 1.0
    assert eq13(0.0, 0.001, 16.0) == 1.0
    assert eq13(16.0, 0.001, 16.0) == pytest.approx(0.001)
    assert eq13(8.0, 0.001, 16.0) == pytest.approx(0.5005)
    assert eq13(100.0, 0.001, 16.0) == pytest.approx(0.001)  # clamped at Y_max


@settings(max_examples=50, deadline=None)
@given(st.floats(0, 1e6), st.floats(0, 1e6))
def test_dexterity_weights_monotone_and_bounded(q1, q2):
    g = dexterity_weights(np.array([min(q1, q2), max(q1, q2), np.inf]), 0.1)
    assert 0.1 <= g[0] <= g[1] <= g[2] == 1.0


def test_dexterity_is_ratio_of_orthogonal_to_tangential():
    np.testing.assert_allclose(
        dexterity(np.array([2.0, -1.0, 0.0]), np.array([1.0, 3.0, 1.0])), [0.5, 3.0, np.inf]
    )


def fake_prox(danger, cd, direction):
    cd = np.asarray(cd, float)
    return Proximity(
        np.where(danger, 0.01, 1.0),
        np.asarray(danger),
        np.asarray(direction, float),
        cd,
        cd.sum(axis=0),
    )


TANG, ORTH = np.array([1.0, 1.0, 1.0]), np.array([0.5, 0.2, 0.8])
LB, UB = -np.full(3, 2.0), np.full(3, 3.0)


def test_no_danger_uses_dexterity_and_zero_targets():
    w = weigh(fake_prox([False] * 3, np.zeros((3, 3)), [1, 1, 1]), TANG, ORTH, LB, UB, SETTINGS)
    assert w.redundant_joint == -1
    np.testing.assert_allclose(w.uhat, 0)
    np.testing.assert_allclose(
        w.G, dexterity_weights(dexterity(TANG, ORTH), SETTINGS.dexterity_floor)
    )


def test_most_capable_joint_is_chosen_with_target_at_the_safe_bound():
    # Link 2 in danger; joint 1 frees it most (negative direction), joint 0 less, joint 2 cannot.
    cd = [[0, 0, 0], [0, 0, 0], [0.002, 0.004, 0.0]]
    w = weigh(fake_prox([False, False, True], cd, [1, -1, 1]), TANG, ORTH, LB, UB, SETTINGS)
    assert w.redundant_joint == 1
    assert w.uhat[1] == LB[1] and w.uhat[0] == 0 and w.uhat[2] == 0
    assert np.isnan(w.gamma_star[2])  # joint 2 cannot move link 2's clearance (step 2)
    g = eq13(w.gamma_star[1], SETTINGS.G_min, SETTINGS.Y_max)
    assert w.G[1] == pytest.approx(1 / g)  # inverted_eq13 policy of the shipped scenarios
    lit = weigh(
        fake_prox([False, False, True], cd, [1, -1, 1]),
        TANG,
        ORTH,
        LB,
        UB,
        dataclasses.replace(SETTINGS, policy="paper_literal"),
    )
    assert lit.G[1] == pytest.approx(g)


def test_eq12_averages_over_links_in_danger():
    cd = [[0, 0, 0], [0.001, 0.003, 0], [0.002, -0.003, 0.001]]
    w = weigh(fake_prox([False, True, True], cd, [1, 1, 1]), TANG, ORTH, LB, UB, SETTINGS)
    np.testing.assert_allclose(w.gamma_star[:2], np.nanmean(w.gamma[1:, :2], axis=0))
    assert w.gamma[2, 1] < w.gamma[1, 1]  # the joint that pushes link 2 in is rated lower for it


def test_ties_go_to_smaller_dexterity_measure():
    cd = [[0, 0, 0], [0, 0, 0], [0.003, 0.003, 0.0]]
    orth = np.array([0.9, 0.1, 0.5])  # joint 1 has the smaller Q
    w = weigh(fake_prox([False, False, True], cd, [1, 1, 1]), TANG, orth, LB, UB, SETTINGS)
    assert w.redundant_joint == 1


def test_dexterity_only_policy_never_avoids():
    cd = [[0, 0, 0], [0, 0, 0], [0.002, 0.004, 0.0]]
    w = weigh(
        fake_prox([False, False, True], cd, [1, 1, 1]),
        TANG,
        ORTH,
        LB,
        UB,
        dataclasses.replace(SETTINGS, policy="dexterity_only"),
    )
    assert w.redundant_joint == -1 and not w.uhat.any()


def test_proximity_direction_and_distal_joints():
    sc = scenarios.load("case_i")
    q = np.radians([85.5, -87.6, -107.2])
    p = proximity(sc.arm, q, sc.obstacles, d_min=1.0, delta=np.radians(1))  # every link in danger
    assert p.danger.all()
    # Distal joints never move proximal links: Cd[i, j] == 0 for j > i.
    assert p.cd[0, 1] == 0 and p.cd[0, 2] == 0 and p.cd[1, 2] == 0
    # The chosen direction is the better of the two tried.
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = np.radians(1) * p.direction[j]
        from scenarios.proximity import clearances

        better = clearances(sc.arm, q + dq, sc.obstacles).sum() - p.clearance.sum()
        worse = clearances(sc.arm, q - dq, sc.obstacles).sum() - p.clearance.sum()
        assert better >= worse
        np.testing.assert_allclose(p.scd[j], better, atol=1e-15)
