"""``solvers.batch``: the record ``solve_batch`` returns (a ``Sequence[Solution]`` that is
also arrays) and the vectorised claim decision, against ``Solver._claim_checked``."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import solvers
from solvers import StepQP
from solvers.batch import CODE, STATUSES, BatchSolutions, decide, settle
from solvers.claims import claim_kept, stopped_at_time_limit
from solvers.solution import Solution, Status

QP = StepQP([1.0, 2.0], [0.5, -0.5], [[1.0, 1.0]], [0.2], [-1.0, -1.0], [1.0, 1.0])
QP3 = StepQP([1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [[1.0, 1.0, 1.0]], [0.3], [-1.0] * 3, [1.0] * 3)
TOL, LIMIT = 1e-6, 1.0
RAW = (Status.OPTIMAL, Status.MAX_ITER, Status.ERROR)

# residuals around the tolerance: well inside, at it, just beyond, far beyond, NaN
residual = st.sampled_from([0.0, 1e-9, TOL, 1.0000001 * TOL, 1e-3, float("nan")])
case = st.tuples(
    st.sampled_from(RAW),
    residual,
    residual,
    residual,
    st.sampled_from([TOL, 5 * TOL]),
    st.sampled_from([0.0, 0.5, 0.95 * LIMIT, 2.0]),
)


def _raw(status: Status, solve_time: float) -> Solution:
    u = np.array([0.1, 0.1]) if status is Status.OPTIMAL else None
    return Solution(status, u=u, iterations=3, solve_time=solve_time, info={"raw": 1})


@settings(max_examples=60, deadline=None)
@given(st.lists(case, min_size=1, max_size=12), st.booleans())
def test_vectorised_decision_equals_claim_checked(cases, limited):
    solver = solvers.make("projection-network", "mid")
    solver.tolerance = TOL
    solver.time_limit = LIMIT if limited else None
    codes = np.array([CODE[c[0]] for c in cases])
    claim = np.array([[c[1], c[2], c[3], c[4]] for c in cases])
    # a batch shares one solve time (its call over K); the rule is elementwise anyway
    times = np.array([c[5] for c in cases])
    got = decide(codes, claim, TOL, times, solver.time_limit)
    for i, (status, eq, bound, stat, stat_tol, t) in enumerate(cases):
        want = solver._claim_checked(QP, _raw(status, t), (eq, bound, stat, stat_tol))
        assert STATUSES[got[i]] is want.status, (cases[i], want.info)
        # the lazy path's Solution: the raw answer settled by the decided code
        lazy = settle(_raw(status, t), int(got[i]), claim[i], TOL, solver.time_limit)
        assert lazy.status is want.status
        assert lazy.info.keys() == want.info.keys()
        assert lazy.info.get("reason") == want.info.get("reason")
        if "claim_check" in want.info:
            assert lazy.info["claim_check"] == pytest.approx(want.info["claim_check"], nan_ok=True)


def test_the_rule_on_floats_and_arrays_is_one_rule():
    eq = np.array([0.0, 2 * TOL, 0.0, np.nan])
    kept = claim_kept(eq, 0.0, 0.0, np.zeros(4), TOL, TOL)
    assert kept.tolist() == [True, False, True, False]
    assert [claim_kept(float(e), 0.0, 0.0, 0.0, TOL, TOL) for e in eq] == kept.tolist()
    assert stopped_at_time_limit(0.96, 1.0) and not stopped_at_time_limit(0.9, 1.0)
    assert stopped_at_time_limit(5.0, None) is False


def test_settle_refuses_a_status_that_cannot_follow():
    with pytest.raises(RuntimeError, match="status optimal decided for a error answer"):
        settle(_raw(Status.ERROR, 0.0), CODE[Status.OPTIMAL], [0.0] * 4, TOL, None)


def _lazy(k: int) -> tuple[BatchSolutions, list[int]]:
    """A lazy record of k answers alternating optimal / max_iter, and the items built."""
    built: list[int] = []
    codes = np.array([CODE[Status.OPTIMAL if i % 2 == 0 else Status.MAX_ITER] for i in range(k)])
    u = np.full((k, 2), np.nan)
    u[::2] = [0.1, 0.1]

    def make(i: int) -> Solution:
        built.append(i)
        return _raw(STATUSES[codes[i]], 0.0)

    return BatchSolutions(codes, u, np.arange(k), np.zeros(k), make), built


def test_items_are_built_when_first_read_and_kept():
    batch, built = _lazy(5)
    assert built == [] and len(batch) == 5
    assert batch.ok.tolist() == [True, False, True, False, True]
    assert batch.mask(Status.MAX_ITER).tolist() == [False, True, False, True, False]
    assert batch.status.tolist() == [STATUSES[c] for c in batch.codes]
    assert built == []  # the arrays never build a Solution
    first = batch[3]
    assert built == [3] and batch[3] is first and batch[-2] is first
    assert [s.status for s in batch] == list(batch.status)
    assert sorted(built) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("k", [0, 1, 4])
def test_indexing_behaves_like_a_list(k):
    batch, _ = _lazy(k)
    items = list(batch)
    for i in range(-k - 2, k + 2):
        if -k <= i < k:
            assert batch[i] is items[i]
        else:
            with pytest.raises(IndexError, match=f"index {i} out of range for {k} problems"):
                batch[i]
    for sl in (slice(None), slice(1, None), slice(None, None, -1), slice(-2, 10, 2)):
        assert batch[sl] == items[sl]
    if k:
        assert batch[np.int64(0)] is items[0]
    with pytest.raises(TypeError, match="indices must be integers or slices, not str"):
        batch["0"]  # type: ignore[call-overload]


def test_arrays_are_read_only():
    batch, _ = _lazy(3)
    for a in (batch.u, batch.status, batch.codes, batch.iterations, batch.solve_time):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = a[1]


def test_a_record_of_solutions_made_has_the_same_arrays():
    sols = [_raw(Status.OPTIMAL, 0.1), _raw(Status.MAX_ITER, 0.2)]
    sols[1].iterations = None
    batch = BatchSolutions.of([QP, QP], sols)
    assert list(batch) == sols and batch[0] is sols[0]
    assert batch.status.tolist() == [Status.OPTIMAL, Status.MAX_ITER]
    assert np.array_equal(batch.u[0], sols[0].u) and np.isnan(batch.u[1]).all()
    assert batch.iterations.tolist() == [3, -1] and batch.solve_time.tolist() == [0.1, 0.2]
    assert repr(batch) == "BatchSolutions(2 problems: optimal 1, max_iter 1)"
    mixed = BatchSolutions.of([QP, QP3], [sols[0], Solution(Status.OPTIMAL, u=np.zeros(3))])
    with pytest.raises(ValueError, match=r"differ in their number of variables .*\[2, 3\]"):
        mixed.u
    assert mixed.ok.tolist() == [True, True]
    with pytest.raises(ValueError, match="2 problems but 1 solutions"):
        BatchSolutions.of([QP, QP], sols[:1])
