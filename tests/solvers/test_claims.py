"""A library's ``optimal`` is checked against the independent residuals (issue 10, class 2).

Every available solver, on the hard problems (tight, badly scaled, pinned, duplicated
rows, huge targets, the HiGHS reproducer): an answer it calls ``optimal`` meets the
residual contract at the profile's tolerance and is near the reference's; a failed claim
comes back ``inaccurate`` with the library's word kept in ``info["claimed_status"]``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import solvers
from solvers.base import Solver
from solvers.kkt import residuals
from solvers.problems import hard_problems

pytestmark = pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")

HARD = hard_problems(0)
_REF = {name: solvers.solve(qp, "reference") for name, qp in HARD}
#: HiGHS cycles on the reproducer until its limit: tested in test_limits.py
_SLOW = {("qpsolvers-highs", "n5_highs_cycling")}


def test_the_reference_solves_every_hard_problem():
    for name, sol in _REF.items():
        assert sol.status is solvers.Status.OPTIMAL, (name, sol.info)


@pytest.mark.parametrize("name", solvers.available())
def test_optimal_claims_hold_on_hard_problems(name):
    s = solvers.make(name, profile="mid")
    for pname, qp in HARD:
        if (name, pname) in _SLOW:
            continue
        sol = s.solve(qp)
        if sol.status is solvers.Status.INACCURATE and "claimed_status" in sol.info:
            assert sol.info["claim_check"]["tolerance"] == s.tolerance
        if sol.status is not solvers.Status.OPTIMAL:
            continue
        res = residuals(qp, sol.u, active_tol=s.tolerance)
        assert res.primal <= s.tolerance, (pname, res)
        # never an "optimal" 1e-4 or more away (the issue saw 1e-3 and beyond)
        err = float(np.max(np.abs(sol.u - _REF[pname].u)))
        assert err < 1e-4, (pname, err)


def test_daqp_found_on_an_infeasible_system_is_not_optimal():
    qp = solvers.StepQP([1, 1], [0, 0], [[1, 1], [1, 1]], [0.5, 0.6], [-1, -1], [1, 1])
    for name in ("qpsolvers-daqp", "casadi-daqp", "cvxpy-daqp"):
        if name in solvers.available():
            sol = solvers.make(name, profile="mid").solve(qp)
            assert sol.status is not solvers.Status.OPTIMAL, (name, sol.info)
    assert solvers.solve(qp, "reference").status is solvers.Status.INFEASIBLE


class _Liar(Solver):
    """Claims optimal with a fixed vector."""

    name = "liar"
    family = "library"

    def _solve(self, qp):
        return solvers.Solution(solvers.Status.OPTIMAL, u=self.settings["u"], info={"raw": "x"})


def test_a_false_claim_becomes_inaccurate_and_keeps_the_raw_status():
    qp = solvers.StepQP([1, 1], [0, 0], [[1, 1]], [1.0], [-1, -1], [1, 1])
    sol = _Liar(profile="mid", u=[0.5, 0.5 + 1e-3]).solve(qp)
    assert sol.status is solvers.Status.INACCURATE
    assert sol.info["claimed_status"] == "optimal" and sol.info["raw"] == "x"
    assert sol.info["claim_check"]["equality"] == pytest.approx(1e-3)
    assert sol.u is not None  # inaccurate keeps the vector, marked as such


def test_a_true_claim_is_kept():
    qp = solvers.StepQP([1, 1], [0, 0], [[1, 1]], [1.0], [-1, -1], [1, 1])
    sol = _Liar(profile="mid", u=[0.5, 0.5]).solve(qp)
    assert sol.status is solvers.Status.OPTIMAL and "claimed_status" not in sol.info


def test_a_stationarity_failure_is_caught():
    # feasible but not optimal: the optimum of this one is (0.5, 0.5)
    qp = solvers.StepQP([1, 1], [0, 0], [[1, 1]], [1.0], [-1, -1], [1, 1])
    sol = _Liar(profile="mid", u=[0.6, 0.4]).solve(qp)
    assert sol.status is solvers.Status.INACCURATE
    assert sol.info["claim_check"]["stationarity"] > 0.1


@given(st.integers(0, 2**31 - 1), st.sampled_from(range(len(HARD))), st.floats(1e-9, 1e-1))
@settings(max_examples=150, deadline=None)
def test_the_compiled_check_agrees_with_the_kkt_residuals(seed, k, size):
    """The kernel computes what solvers.kkt.residuals computes (up to rounding of the
    gradient), at and around the optimum of every hard problem."""
    from solvers.claims import claim_residuals

    name, qp = HARD[k]
    rng = np.random.default_rng(seed)
    u = np.clip(_REF[name].u + size * rng.normal(size=qp.n), qp.lb - 1e-3, qp.ub + 1e-3)
    eq, bound, stat, stat_tol = claim_residuals(qp.packed, u, 1e-6)
    gmax = float(np.abs(2 * qp.G * (u - qp.uhat)).max())
    assert stat_tol == pytest.approx(1e-6 * max(1, 2 * qp.G.max()) + 16 * 2.2e-16 * gmax, rel=1e-2)
    r = residuals(qp, u, active_tol=1e-6)
    assert eq == pytest.approx(r.equality, abs=1e-12)
    assert bound == pytest.approx(r.bound, abs=1e-15)
    assert stat == pytest.approx(r.stationarity, rel=1e-6, abs=1e-9 * (1.0 + gmax))
