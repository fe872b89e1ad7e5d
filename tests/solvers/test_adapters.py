"""Every covered solver (reference + the library adapters) against ``reference``.

Accuracy: at the ``mid`` profile each answer must be within ``solver_table.mid_bound``
of the reference in max|u - u_ref|, and its independent residuals (``solvers.kkt``)
must be as small; solvers that cannot reach 1e-6 there are listed, with their measured
error, in ``solver_table.MID_LIMITS``. Known honest failures are in ``MAY_FAIL``.
Infeasible problems must never come back with a vector. A solver made once and fed a
slowly varying sequence (warm starts, one re-setup, one infeasible step) must give the
answers fresh solvers give.
"""

from __future__ import annotations

import numpy as np
import pytest

import solvers
from solvers.kkt import residuals
from solvers.problems import (
    control_sequence,
    drifting_sequence,
    feasible_problems,
    hard_problems,
    infeasible_problems,
)
from tests.solvers.solver_table import (
    CLAIM_PROBLEMS,
    MAY_FAIL,
    MID_LIMITS,
    PROFILE_MAY_FAIL,
    check_claim,
    covered,
    mid_bound,
)

pytestmark = pytest.mark.filterwarnings(
    "ignore:The default value of raise_error:PendingDeprecationWarning"
)  # osqp via qpsolvers / CVXPY

SOLVERS = covered()
FEASIBLE = feasible_problems(0)
INFEASIBLE = infeasible_problems(0)
_REF = {name: solvers.solve(qp, "reference") for name, qp in FEASIBLE}


def test_the_library_adapters_are_registered():
    """Guards against an adapter silently dropping out (an import error is recorded as
    unavailable, and would otherwise shrink the parametrisation below)."""
    prefixes = {n.split("-")[0] for n in SOLVERS}
    assert {"reference", "osqp", "casadi", "cvxpy", "qpsolvers"} <= prefixes
    assert "casadi-ipopt" in SOLVERS


def test_unavailable_plugins_say_why():
    for name, reason in solvers.unavailable().items():
        if name.startswith(("casadi-", "cvxpy-", "qpsolvers-")):
            assert len(reason) > 20, (name, reason)


def test_unreliable_casadi_plugins_still_return_wrong_answers():
    """solvers.adapters.casadi.UNRELIABLE keeps plugins out on evidence; once a plugin answers this
    problem correctly, the exclusion should be revisited."""
    from solvers.adapters.casadi import UNRELIABLE, conic_class

    qp = control_sequence(0)[20]
    ref = solvers.solve(qp, "reference")
    for plugin in UNRELIABLE:
        assert f"casadi-{plugin}" in solvers.unavailable()
        sol = conic_class(plugin)(profile="mid").solve(qp)
        assert sol.ok and np.max(np.abs(sol.u - ref.u)) > 1e-2, (
            f"{plugin} now answers correctly: {sol.status.value}"
        )


def _check_answer(
    name: str, qp: solvers.StepQP, sol: solvers.Solution, ref: solvers.Solution, tol: float
) -> None:
    err = float(np.max(np.abs(sol.u - ref.u)))
    assert err <= tol, f"{name}: max|u - u_ref| = {err:.2e} > {tol:.0e} (status {sol.status.value})"
    res = residuals(qp, sol.u, active_tol=tol)
    row_norm = float(np.abs(qp.A).sum(axis=1).max()) if qp.m else 1.0
    assert res.equality <= tol * max(1.0, row_norm), f"{name}: equality residual {res.equality:.2e}"
    assert res.bound <= tol, f"{name}: bound violation {res.bound:.2e}"
    assert res.stationarity <= 10 * tol * max(1.0, 2 * float(qp.G.max())), (
        f"{name}: stationarity {res.stationarity:.2e}"
    )


@pytest.mark.parametrize("pname,qp", FEASIBLE, ids=[n for n, _ in FEASIBLE])
@pytest.mark.parametrize("name", SOLVERS)
def test_feasible_problem_at_mid(name, pname, qp):
    sol = solvers.make(name, "mid").solve(qp)
    assert sol.solve_time >= 0 and sol.setup_time >= 0
    if pname in MAY_FAIL.get(name, ()) and sol.status is not solvers.Status.OPTIMAL:
        return  # an honest failure, or an inaccurate answer that says so
    assert sol.ok, f"{name} failed on {pname}: {sol.status.value} {sol.info}"
    _check_answer(name, qp, sol, _REF[pname], mid_bound(name))


CLAIMS = [(n, qp) for n, qp in hard_problems(0) if n in CLAIM_PROBLEMS]
_CLAIM_REF = {name: solvers.solve(qp, "reference") for name, qp in CLAIMS}


@pytest.mark.parametrize("pname,qp", CLAIMS, ids=[n for n, _ in CLAIMS])
@pytest.mark.parametrize("name", SOLVERS)
def test_claim_check_on_hard_problem_at_mid(name, pname, qp):
    """Every variable on a bound, weights spread over 1e-6..1e6: an exact answer keeps
    its ``optimal``, and no ``optimal`` is more than ``WRONG_CLAIM`` from the reference."""
    assert _CLAIM_REF[pname].status is solvers.Status.OPTIMAL, _CLAIM_REF[pname].info
    solver = solvers.make(name, "mid")
    check_claim(name, solver.solve(qp), _CLAIM_REF[pname], solver.tolerance)


@pytest.mark.parametrize("name", sorted(MID_LIMITS))
def test_listed_limitations_still_hold(name):
    """A listed limitation that no longer shows (the solver now reaches 1e-6 at mid
    everywhere: the feasible problems and the control sequence, the two places its bound
    is used) must be removed from the table, so the table stays true."""
    worst = 0.0
    for pname, qp in FEASIBLE:
        sol = solvers.make(name, "mid").solve(qp)
        if sol.ok:
            worst = max(worst, float(np.max(np.abs(sol.u - _REF[pname].u))))
    solver = solvers.make(name, "mid")
    for qp, ref in zip(SEQUENCE, _SEQ_REF):
        sol = solver.solve(qp)
        if sol.ok and ref.ok:
            worst = max(worst, float(np.max(np.abs(sol.u - ref.u))))
    assert worst > 1e-6, f"{name} now reaches {worst:.1e} at mid: drop it from MID_LIMITS"


@pytest.mark.parametrize("pname,qp", INFEASIBLE, ids=[n for n, _ in INFEASIBLE])
@pytest.mark.parametrize("name", SOLVERS)
def test_infeasible_problem_never_returns_a_vector(name, pname, qp):
    for profile in ("default", "mid"):
        sol = solvers.make(name, profile).solve(qp)
        assert not sol.ok and sol.u is None, (
            f"{name}/{profile} returned {sol.status.value} on {pname}"
        )


SEQUENCE = control_sequence(0)
_SEQ_REF = [solvers.solve(qp, "reference") for qp in SEQUENCE]


@pytest.mark.parametrize("name", SOLVERS)
def test_sequence_with_one_solver_matches_fresh_solves(name):
    solver = solvers.make(name, "mid")
    tol = mid_bound(name)
    for k, (qp, ref) in enumerate(zip(SEQUENCE, _SEQ_REF)):
        warm = solver.solve(qp)
        if not ref.ok:
            assert not warm.ok, f"{name}: step {k} is infeasible but came back {warm.status.value}"
            continue
        fresh = solvers.make(name, "mid").solve(qp)
        assert warm.ok == fresh.ok, (
            f"{name}: step {k}: warm {warm.status.value}, fresh {fresh.status.value}"
        )
        if warm.ok:
            diff = float(np.max(np.abs(warm.u - fresh.u)))
            assert diff <= 2 * tol, f"{name}: step {k}: warm and fresh answers differ by {diff:.1e}"
            _check_answer(name, qp, warm, ref, tol)


#: solvers that set nothing up: qpsolvers rebuilds at every call, quadprog's API is stateless
_NOTHING_SET_UP = {"reference", "quadprog"}


@pytest.mark.parametrize(
    "name", [n for n in SOLVERS if not n.startswith("qpsolvers-") and n not in _NOTHING_SET_UP]
)
def test_setup_happens_once_per_structure(name):
    """setup_time is reported on the first step and after a change of (n, m), and only then."""
    a, b = drifting_sequence(seed=4, steps=3), drifting_sequence(seed=5, n=7, m=2, steps=2)
    solver = solvers.make(name, "mid")
    setups = [solver.solve(qp).setup_time > 0 for qp in a + b]
    assert setups == [True, False, False, True, False], f"{name}: {setups}"


def test_a_stateless_solver_reports_no_setup():
    """quadprog keeps nothing between calls: no step reports a set-up, each a solve."""
    solver = solvers.make("quadprog", "mid")
    sols = [solver.solve(qp) for qp in drifting_sequence(seed=4, steps=3)]
    assert all(s.setup_time == 0 and s.solve_time > 0 for s in sols)


def test_front_end_timings_are_reported_apart():
    """CVXPY: compile and unpack time per step in info, apart from the backend's solve;
    qpsolvers: nothing is set up once, its per-call build time is in info."""
    a, b = drifting_sequence(seed=6, steps=2)
    cv = solvers.make("cvxpy-osqp", "mid")
    first, second = cv.solve(a), cv.solve(b)
    assert first.setup_time > 0 and first.info["frontend_compile_time"] == 0.0
    assert (
        second.setup_time == 0
        and second.info["frontend_compile_time"] > 0
        and second.info["unpack_time"] > 0
    )
    assert second.solve_time > 0
    qs = solvers.make("qpsolvers-osqp", "mid").solve(a)
    assert (
        qs.setup_time == 0
        and qs.info["build_time"] > 0
        and qs.info["wall_time"] >= qs.solve_time > 0
    )


@pytest.mark.parametrize("name", SOLVERS)
@pytest.mark.parametrize("profile", ["low", "high"])
def test_every_profile_is_accepted(name, profile):
    """Each profile's parameter names are ones the solver knows: a bad name surfaces as an
    exception (status error with 'exception' in info) on the first solve."""
    qp = FEASIBLE[0][1]
    sol = solvers.make(name, profile).solve(qp)
    assert "exception" not in sol.info, sol.info
    if (name, profile) in PROFILE_MAY_FAIL and sol.status is not solvers.Status.OPTIMAL:
        return  # an honest failure: PROFILE_MAY_FAIL says why it may happen
    assert sol.ok, f"{name}/{profile}: {sol.status.value} {sol.info}"
    assert np.max(np.abs(sol.u - _REF[FEASIBLE[0][0]].u)) <= (
        1e-2 if profile == "low" else mid_bound(name)
    )


def test_profiles_file_covers_every_adapter():
    from solvers.profiles import solver_settings

    table = solver_settings()
    for name in SOLVERS:
        if name == "reference":
            continue
        assert set(table.get(name, {})) == {"default", "low", "mid", "high"}, name
        assert table[name]["default"] == {}, name


def test_profile_values_follow_the_tolerance():
    """Each numeric setting is the profile's tolerance, or 0 (relative tolerances), or one
    of the documented exceptions (ECOS's smallest reltol, HiGHS's regularisation, the noise
    profiles' noise bound)."""
    from solvers.profiles import get, solver_settings

    for name, by_profile in solver_settings().items():
        for profile, params in by_profile.items():
            tol = get(profile).tolerance
            for key, value in params.items():
                if isinstance(value, bool) or not isinstance(value, float):
                    continue
                if key == "qp_regularization_value":
                    assert value == pytest.approx(1e-3 * tol), (name, profile, key)
                elif key == "reltol" and "ecos" in name:
                    assert value == 1e-14, (name, profile, key)
                elif key == "noise_level":  # a noise profile's bound, not a tolerance
                    assert profile.startswith("noise_") and value > 0, (name, profile)
                else:
                    assert value in (0.0, tol), (name, profile, key, value)


def test_solver_descriptions():
    for name in SOLVERS:
        cls = solvers.solver_class(name)
        assert cls.how and "\n" not in cls.how, name
        assert cls.packages, name


def test_only_the_documented_solvers_are_unavailable():
    """A setting a library refuses at set-up silently removes its solver from every suite
    (casadi-osqp once went missing that way): only the two documented probes may fail."""
    documented = {"casadi-hpipm", "casadi-superscs"}  # docs/SOLVERS.md, with the reasons
    assert set(solvers.unavailable()) <= documented, solvers.unavailable()
