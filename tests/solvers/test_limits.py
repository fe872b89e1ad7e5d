"""Per-solve limits (``[limits]`` in profiles.toml): every solver is bounded, HiGHS stops.

Issue 10, class 1: HiGHS 1.16's QP solver cycles for minutes on ``HIGHS_CYCLING`` through
all three front ends; with the limits it must come back ``time_limit`` or ``max_iter``
within its time limit.
"""

from __future__ import annotations

import time

import pytest

import solvers
from solvers.problems import HIGHS_CYCLING
from solvers.profiles import ProfileError, limits

LIMITS = limits()
HIGHS = [
    n
    for n in solvers.names()
    if (n == "highs" or n.endswith("-highs")) and n in solvers.available()
]


def test_every_registered_solver_is_bounded_or_listed_with_what_bounds_it():
    for name in solvers.names() + list(solvers.unavailable()):
        assert (name in LIMITS.options) != (name in LIMITS.unbounded), name


def test_limit_options_are_in_every_profiles_settings():
    for name, opts in LIMITS.options.items():
        if name not in solvers.available():
            continue
        for profile in solvers.profiles():
            s = solvers.make(name, profile=profile)
            for key in opts:
                assert key in s.settings, (name, profile, key)
            assert s.time_limit is not None and s.time_limit <= LIMITS.solve_time_s


def test_user_settings_override_the_limit():
    s = solvers.make("osqp", profile="mid", time_limit=0.25)
    assert s.settings["time_limit"] == 0.25 and s.time_limit == 0.25


@pytest.mark.parametrize("name", HIGHS)
def test_highs_reproducer_stops_within_its_limit(name):
    s = solvers.make(name, profile="mid")
    assert s.time_limit is not None
    t0 = time.perf_counter()
    sol = s.solve(HIGHS_CYCLING)
    wall = time.perf_counter() - t0
    assert sol.status in (solvers.Status.TIME_LIMIT, solvers.Status.MAX_ITER), sol.info
    assert sol.u is None
    # the limit plus set-up, not minutes: 3x the limit, as set-up and a loaded machine's
    # wall clock stretch what alone takes just over the limit
    assert wall < 3.0 * s.time_limit + 2.0


def test_a_failure_that_used_up_the_time_limit_is_reported_as_time_limit():
    from solvers.base import Solver

    class Slow(Solver):
        name = "osqp"  # borrows osqp's limits
        family = "library"

        def _solve(self, qp):
            return solvers.Solution(solvers.Status.ERROR, solve_time=self.time_limit)

    sol = Slow(profile="mid").solve(HIGHS_CYCLING)
    assert sol.status is solvers.Status.TIME_LIMIT
    assert sol.info["claimed_status"] == "error"


def test_a_malformed_limits_table_is_refused_naming_the_key(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("[profiles.default]\ntolerance = 1e-6\n[limits]\nsolve_time_s = -1\n")
    with pytest.raises(ProfileError, match="limits.solve_time_s"):
        limits(path)
    path.write_text("[profiles.default]\ntolerance = 1e-6\n")
    with pytest.raises(ProfileError, match=r"\[limits\]"):
        limits(path)
