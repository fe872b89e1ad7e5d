"""The direct adapters' per-step shortcuts keep each answer its own: buffers refilled per
step and multipliers converted when read must give what a fresh solve gives, read late."""

from __future__ import annotations

import numpy as np
import pytest

import solvers
from solvers.adapters.base import finite
from solvers.problems import inequality_sequence, paper_sequence


def test_finite_tells_finite_from_nan_inf_and_an_overflowing_sum() -> None:
    assert finite(np.array([1.0, -2.0, 3.0]))
    assert finite(np.zeros(0))
    assert finite(np.array([1e308, 1e308]))  # the sum overflows, every entry is finite
    assert not finite(np.array([1.0, np.nan]))
    assert not finite(np.array([np.inf, 1.0]))
    assert not finite(np.array([np.inf, -np.inf]))


@pytest.mark.parametrize("name", ["daqp", "proxqp", "piqp", "quadprog"])
@pytest.mark.parametrize("seq", ["paper", "rows"])
def test_duals_read_after_later_steps_are_those_of_their_own_step(name: str, seq: str) -> None:
    qps = paper_sequence(7, 12, 0) if seq == "paper" else inequality_sequence(0, steps=12)
    along = solvers.make(name, "mid")
    kept = [along.solve(qp) for qp in qps]  # multipliers not read until every step ran
    checked = 0
    for k, (qp, late) in enumerate(zip(qps, kept)):
        fresh = solvers.make(name, "mid")
        for earlier in qps[:k]:  # the same warm start as along the sequence
            fresh.solve(earlier)
        now = fresh.solve(qp)
        assert late.status == now.status, f"step {k}"
        assert (late.duals is None) == (now.duals is None), f"step {k}"
        if now.duals is not None and late.duals is not None:
            for field in ("eq", "lower", "upper", "rows"):
                np.testing.assert_allclose(
                    getattr(late.duals, field),
                    getattr(now.duals, field),
                    rtol=1e-9,
                    atol=1e-9,
                    err_msg=f"{name} step {k} {field}",
                )
            checked += 1
    assert checked > 0
