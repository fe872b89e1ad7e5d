"""Each adapter's translation of its library's status into ``solvers.Status``."""

from __future__ import annotations

import cvxpy.settings as cvxs
import pytest
from osqp.interface import SolverStatus

from solvers import Status
from solvers.adapters.casadi import IPOPT_STATUS, conic_status
from solvers.adapters.cvxpy import STATUS as CVXPY_STATUS
from solvers.adapters.osqp import STATUS_BY_VALUE
from solvers.adapters.qpsolvers import backend_status, map_status

OSQP_EXPECTED = {
    "OSQP_SOLVED": Status.OPTIMAL,
    "OSQP_SOLVED_INACCURATE": Status.INACCURATE,
    "OSQP_PRIMAL_INFEASIBLE": Status.INFEASIBLE,
    "OSQP_PRIMAL_INFEASIBLE_INACCURATE": Status.INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE": Status.INFEASIBLE,
    "OSQP_DUAL_INFEASIBLE_INACCURATE": Status.INFEASIBLE,
    "OSQP_MAX_ITER_REACHED": Status.MAX_ITER,
    "OSQP_TIME_LIMIT_REACHED": Status.TIME_LIMIT,
}


@pytest.mark.parametrize("member", list(SolverStatus.__members__))
def test_osqp_every_status(member):
    got = STATUS_BY_VALUE.get(int(SolverStatus[member]), Status.ERROR)
    assert got == OSQP_EXPECTED.get(member, Status.ERROR)


@pytest.mark.parametrize(
    "stats,expected",
    [
        ({"success": True, "return_status": "success"}, Status.OPTIMAL),
        (
            {
                "success": False,
                "return_status": "Initial QP could not be solved due to infeasibility!",
            },
            Status.INFEASIBLE,
        ),
        ({"success": False, "return_status": "PROXQP_PRIMAL_INFEASIBLE"}, Status.INFEASIBLE),
        (
            {
                "success": False,
                "return_status": "Maximum number of iterations reached",
                "unified_return_status": "SOLVER_RET_LIMITED",
            },
            Status.MAX_ITER,
        ),
        ({"success": False, "return_status": "Failed to calculate search direction"}, Status.ERROR),
        ({"success": False, "return_status": -1}, Status.INFEASIBLE),  # daqp exit flags
        ({"success": False, "return_status": -4}, Status.MAX_ITER),
        ({"success": False, "return_status": 0}, Status.ERROR),
        ({"success": False}, Status.ERROR),  # superscs reports nothing more
    ],
)
def test_casadi_conic_status(stats, expected):
    assert conic_status(stats) == expected


def test_ipopt_statuses():
    assert IPOPT_STATUS["Solve_Succeeded"] == Status.OPTIMAL
    assert IPOPT_STATUS["Solved_To_Acceptable_Level"] == Status.INACCURATE
    assert IPOPT_STATUS["Infeasible_Problem_Detected"] == Status.INFEASIBLE
    assert IPOPT_STATUS.get("Restoration_Failed", Status.ERROR) == Status.ERROR


def test_cvxpy_every_status_is_mapped_or_an_error():
    for st in cvxs.SOLUTION_PRESENT:
        assert CVXPY_STATUS[st].has_solution == (st in (cvxs.OPTIMAL, cvxs.OPTIMAL_INACCURATE)), st
    for st in cvxs.INF_OR_UNB:
        assert CVXPY_STATUS[st] == Status.INFEASIBLE, st
    assert CVXPY_STATUS.get(cvxs.SOLVER_ERROR, Status.ERROR) == Status.ERROR
    assert CVXPY_STATUS[cvxs.USER_LIMIT] == Status.MAX_ITER


class _Info:
    def __init__(self, status):
        self.status = status


@pytest.mark.parametrize(
    "extras,found,has_x,expected",
    [
        ({"status": "Solved"}, True, True, Status.OPTIMAL),
        ({"status": "PrimalInfeasible"}, False, True, Status.INFEASIBLE),  # clarabel
        ({"status": "AlmostSolved"}, False, True, Status.INACCURATE),
        ({"status": "MaxIterations"}, False, True, Status.MAX_ITER),
        ({"status": "MaxTime"}, False, True, Status.TIME_LIMIT),
        ({"status": "unknown"}, False, True, Status.ERROR),  # cvxopt
        ({"exitFlag": 1}, False, True, Status.INFEASIBLE),  # ecos
        ({"exitFlag": 10}, False, True, Status.INACCURATE),
        ({"exitFlag": -1}, False, True, Status.MAX_ITER),
        ({"exitFlag": -2}, False, True, Status.ERROR),
        ({"info": "primal infeasible"}, False, True, Status.INFEASIBLE),  # osqp
        ({"info": "solved inaccurate"}, False, True, Status.INACCURATE),
        ({"info": _Info("Status.PIQP_MAX_ITER_REACHED")}, False, True, Status.MAX_ITER),  # piqp
        (
            {"info": _Info("QPSolverOutput.PROXQP_PRIMAL_INFEASIBLE")},
            False,
            True,
            Status.INFEASIBLE,
        ),
        ({"status": "solved_inaccurate"}, False, False, Status.ERROR),  # no x: no solution
        ({}, False, True, Status.ERROR),  # highs leaves x behind
        (None, False, False, Status.ERROR),
    ],
)
def test_qpsolvers_status(extras, found, has_x, expected):
    assert map_status(found, backend_status(extras), has_x) == expected
