"""The shared problem generator does what its names and docstrings promise."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import solvers
from solvers import problems
from solvers.problems import (
    control_sequence,
    drifting_sequence,
    feasible_problems,
    infeasible_problems,
)


def _lp_feasible(qp: solvers.StepQP) -> bool:
    bounds = [
        (lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None)
        for lo, hi in zip(qp.lb, qp.ub)
    ]
    res = linprog(
        np.zeros(qp.n),
        A_eq=qp.A if qp.m else None,
        b_eq=qp.b if qp.m else None,
        bounds=bounds,
        method="highs",
    )
    return res.status == 0


def _same(a: list, b: list) -> bool:
    return all(
        na == nb
        and all(
            np.array_equal(getattr(qa, f), getattr(qb, f))
            for f in ("G", "uhat", "A", "b", "lb", "ub")
        )
        for (na, qa), (nb, qb) in zip(a, b)
    )


def test_seeded_and_deterministic():
    assert _same(feasible_problems(3), feasible_problems(3))
    assert _same(infeasible_problems(3), infeasible_problems(3))
    assert not np.array_equal(feasible_problems(3)[0][1].A, feasible_problems(4)[0][1].A)
    a, b = drifting_sequence(7), drifting_sequence(7)
    assert all(np.array_equal(x.A, y.A) and np.array_equal(x.b, y.b) for x, y in zip(a, b))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_feasible_problems_are_feasible_and_named_for_what_they_exercise(seed):
    probs = feasible_problems(seed)
    names = [n for n, _ in probs]
    assert len(set(names)) == len(names)
    assert {qp.n for _, qp in probs} == {3, 7, 20}
    assert sum(qp.n == 3 and qp.m == 2 for _, qp in probs) >= 5  # the paper's shape dominates
    for name, qp in probs:
        assert _lp_feasible(qp), name
        sol = solvers.solve(qp, "reference")
        assert sol.ok, name
        at_bound = np.isclose(sol.u, qp.lb, atol=1e-9) | np.isclose(sol.u, qp.ub, atol=1e-9)
        if "active" in name:
            assert at_bound.any(), name
        if "zero_width" in name:
            assert (qp.lb == qp.ub).any(), name
        if "repeated_row" in name or "dependent_row" in name:
            assert np.linalg.matrix_rank(qp.A) < qp.m, name
        if "bad_scaling" in name:
            assert qp.G.max() / qp.G.min() >= 1e6 - 1, name
        if "infinite_bounds" in name:
            assert not np.isfinite(np.concatenate([qp.lb, qp.ub])).all(), name
        if "no_equalities" in name:
            assert qp.m == 0, name


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_infeasible_problems_are_infeasible(seed):
    probs = infeasible_problems(seed)
    assert any("inconsistent" in n for n, _ in probs) and any("outside_box" in n for n, _ in probs)
    for name, qp in probs:
        assert not _lp_feasible(qp), name
        if "inconsistent_rows" in name:
            assert np.linalg.matrix_rank(qp.A) < qp.m  # same row, different right-hand side


def test_drifting_sequence_drifts_slowly_stays_feasible_and_moves_the_active_set():
    seq = drifting_sequence(0, n=3, m=2, steps=40)
    assert len(seq) == 40 and all(_lp_feasible(qp) for qp in seq)
    for prev, nxt in zip(seq, seq[1:]):
        assert np.max(np.abs(nxt.A - prev.A)) < 0.2
        assert np.max(np.abs(np.log(nxt.G / prev.G))) < 0.2
    sets = {tuple(solvers.solve(qp, "reference").info["active_set"]) for qp in seq}
    assert len(sets) >= 2


def test_control_sequence_holds_its_events():
    seq = control_sequence(0)
    assert len(seq) == 31
    feasible = [_lp_feasible(qp) for qp in seq]
    assert feasible.count(False) == 1 and not feasible[10]
    assert [qp.n for qp in seq[21:26]] == [7] * 5 and seq[26].n == 3


def test_paper_shaped_problems_are_feasible_and_of_the_paper_form() -> None:
    for n, count in ((3, 20), (7, 4)):
        for qp in problems.paper_problems(n, count, seed=4):
            assert qp.n == n and qp.m == 2
            assert qp.b[1] == 0.0 and qp.b[0] > 0.0  # sum u V_e = 0, sum u V_c = |V_d|
            assert solvers.solve(qp, "reference").ok


def test_generators_are_reproducible_from_the_seed() -> None:
    a, b = problems.generic_problems(3, 3, seed=9), problems.generic_problems(3, 3, seed=9)
    assert all(np.array_equal(x.A, y.A) and np.array_equal(x.uhat, y.uhat) for x, y in zip(a, b))
    s1, s2 = problems.paper_sequence(3, 10, seed=2), problems.paper_sequence(3, 10, seed=2)
    assert all(np.array_equal(x.A, y.A) for x, y in zip(s1, s2))
    assert not np.array_equal(
        problems.paper_problems(3, 1, seed=1)[0].A, problems.paper_problems(3, 1, seed=2)[0].A
    )
