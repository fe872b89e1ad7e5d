"""Every library adapter on the paper's own step sequences, warm-started as in a controller.

The problem set (solvers/problems.py) holds each solver to its measured accuracy; this test
holds every solver to one weaker promise on the 640 replay steps of case_i and case_ii:
no vector flagged successful is grossly wrong. 1e-3 is about 4x the worst honest
interior-point error seen at ``mid`` (cvxpy-cvxopt, 2.3e-4) and 30x below the wrong answers
that casadi-qrqp's warm start once produced (2.9e-2, see COLD_START in solvers/adapters/casadi.py).
"""

from __future__ import annotations

import numpy as np
import pytest

import scenarios
import solvers

from .solver_table import covered

GROSS = 1e-3


@pytest.fixture(scope="module")
def sequences():
    out = {}
    for name in ("case_i", "case_ii"):
        tr = scenarios.simulate(scenarios.load(name), solvers.make("reference"))
        out[name] = (tr.qps, [s.u for s in tr.solutions])
    return out


@pytest.mark.parametrize("name", [n for n in covered() if n != "reference"])
def test_no_gross_error_flagged_successful(sequences, name):
    for case, (qps, refs) in sequences.items():
        solver = solvers.make(name, profile="mid")
        for k, (qp, ref) in enumerate(zip(qps, refs)):
            sol = solver.solve(qp)
            if sol.ok:
                err = float(np.max(np.abs(sol.u - ref)))
                assert err <= GROSS, (
                    f"{name} on {case} step {k}: {sol.status.value} with max|u - u_ref| = {err:.1e}"
                )
