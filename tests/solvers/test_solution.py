"""Solution: the status vocabulary and the rule that only a success carries a vector."""

import numpy as np
import pytest

from solvers import Solution, Status


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [np.inf, 0.0, 0.0], [0.0, -np.inf, 1.0]])
def test_a_non_finite_vector_is_never_a_solution(bad):
    s = Solution(Status.OPTIMAL, u=np.array(bad))
    assert s.status is Status.ERROR and s.u is None
    assert s.info["raw_status_before_nan_check"] == "optimal"


def test_huge_finite_values_are_kept():
    s = Solution(Status.OPTIMAL, u=np.array([1e308, 1e308, 0.0]))
    assert s.ok and s.u[0] == 1e308


@pytest.mark.parametrize(
    "status", [Status.INFEASIBLE, Status.MAX_ITER, Status.TIME_LIMIT, Status.ERROR]
)
def test_failures_drop_any_vector(status):
    s = Solution(status, u=np.ones(3))
    assert s.u is None and not s.ok


def test_success_without_vector_becomes_error():
    s = Solution(Status.OPTIMAL)
    assert s.status is Status.ERROR and "reason" in s.info


def test_vector_is_copied_and_status_parsed_from_text():
    buf = np.array([1.0, 2.0])
    s = Solution("inaccurate", u=buf)
    buf[0] = 9.0
    assert s.status is Status.INACCURATE and s.u[0] == 1.0
