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
from solvers.base import FAMILIES, Solver
from solvers.batch import CODE, STATUSES, decide
from solvers.claims import claim_residuals
from solvers.kkt import residuals
from solvers.problems import ALL_ON_BOUNDS, SPREAD_WEIGHTS, hard_problems

pytestmark = pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")

HARD = hard_problems(0)
_REF = {name: solvers.solve(qp, "reference") for name, qp in HARD}
#: HiGHS cycles on the reproducer until its limit: tested in test_limits.py
_SLOW = {("qpsolvers-highs", "n5_highs_cycling")}
#: ProxQP through its own API and through qpsolvers runs its whole iteration cap (10000)
#: on this one and stops ``max_iter`` (no claim to check), each late outer iteration
#: slower than the last: most of this test's time. Its iterates do not depend on the cap,
#: so a smaller cap misses only a claim made between the two caps
_CAPPED = {
    ("proxqp", "n7_huge_uhat_1e10"): {"max_iter": 500},
    ("qpsolvers-proxqp", "n7_huge_uhat_1e10"): {"max_iter": 500},
}


def test_the_reference_solves_every_hard_problem():
    for name, sol in _REF.items():
        assert sol.status is solvers.Status.OPTIMAL, (name, sol.info)


@pytest.mark.parametrize("name", solvers.available())
def test_optimal_claims_hold_on_hard_problems(name):
    s = solvers.make(name, profile="mid")
    for pname, qp in HARD:
        if (name, pname) in _SLOW:
            continue
        capped = _CAPPED.get((name, pname))
        sol = (solvers.make(name, profile="mid", **capped) if capped else s).solve(qp)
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
    # in units of u: each variable is 0.1 from the optimum
    assert sol.info["claim_check"]["stationarity"] == pytest.approx(0.1)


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
    # the tolerance is the profile's plus the rounding floor of r_j / (2 G_j)
    floor = stat_tol - 1e-6
    assert floor >= 0.0
    r = residuals(qp, u, active_tol=1e-6)
    assert eq == pytest.approx(r.equality, abs=1e-12)
    assert bound == pytest.approx(r.bound, abs=1e-15)
    # both fit the same misfit (units of u), BVLS there, the compiled Newton method here
    assert stat == pytest.approx(r.scaled_stationarity, rel=1e-6, abs=1e-9 + floor)


def _liar(family: str) -> type[Solver]:
    """A ``_Liar`` of ``family``: the claim check is the same for every family."""
    return type(f"_Liar_{family}", (_Liar,), {"family": family})


#: the exact optimum of ``ALL_ON_BOUNDS`` (every variable on a bound)
ON_BOUNDS_OPTIMUM = np.array([0.1, 0.1, 0.10001])


def _decided(qp: solvers.StepQP, u: np.ndarray, tol: float) -> solvers.Status:
    """The batch path's decision (``solvers.batch.decide``, as a batched network takes it)
    on one ``optimal`` answer."""
    claim = np.array([claim_residuals(qp.packed, u, tol)])
    code = decide(np.array([CODE[solvers.Status.OPTIMAL]]), claim, tol, np.zeros(1), None)
    return STATUSES[int(code[0])]


@pytest.mark.parametrize("family", FAMILIES)
def test_an_exact_answer_with_every_variable_on_a_bound_keeps_optimal(family):
    """Multipliers of the right signs exist (lam in [1.8, 5.4]); the least-squares ones
    (lam = 0.93) once gave a stationarity residual of 0.87 and the claim fell."""
    sol = _liar(family)(profile="mid", u=ON_BOUNDS_OPTIMUM).solve(ALL_ON_BOUNDS)
    assert sol.status is solvers.Status.OPTIMAL, sol.info
    assert _decided(ALL_ON_BOUNDS, ON_BOUNDS_OPTIMUM, 1e-6) is solvers.Status.OPTIMAL
    # and a wrong sign that no multiplier absorbs still falls: u2 at its upper bound
    # needs r2 = lam + 4.4 <= 0 and u1 at its lower one r1 = lam - 1.8 >= 0
    wrong = np.array([0.1, 0.10001, 0.1])
    assert _liar(family)(profile="mid", u=wrong).solve(ALL_ON_BOUNDS).status is (
        solvers.Status.INACCURATE
    )


@pytest.mark.parametrize("family", FAMILIES)
def test_a_vector_one_away_on_spread_weights_is_refused(family):
    """G = [1e6, 1, 1e-6]: [0, 1, 9] costs 1 against the optimum's 1e-4; a stationarity
    tolerance that grew with max G (2e6 tol) once kept it."""
    opt = solvers.solve(SPREAD_WEIGHTS, "reference")
    assert opt.status is solvers.Status.OPTIMAL
    far = np.array([0.0, 1.0, 9.0])
    assert float(np.max(np.abs(far - opt.u))) == pytest.approx(1.0, abs=1e-4)
    sol = _liar(family)(profile="mid", u=far).solve(SPREAD_WEIGHTS)
    assert sol.status is solvers.Status.INACCURATE
    # in units of u: the middle variable is about 1.0 from where its row is stationary
    assert sol.info["claim_check"]["stationarity"] == pytest.approx(1.0, rel=1e-3)
    assert _decided(SPREAD_WEIGHTS, far, 1e-6) is solvers.Status.INACCURATE
    kept = _liar(family)(profile="mid", u=opt.u).solve(SPREAD_WEIGHTS)
    assert kept.status is solvers.Status.OPTIMAL, kept.info
