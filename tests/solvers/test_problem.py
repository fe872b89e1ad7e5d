"""StepQP validation: bad input raises ValueError naming the field (and the value)."""

from __future__ import annotations

import numpy as np
import pytest

from solvers import StepQP


def _good() -> dict:
    return dict(
        G=[1.0, 2.0, 3.0],
        uhat=[0.1, 0.2, 0.3],
        A=[[1.0, 1.0, 1.0], [1.0, -1.0, 0.0]],
        b=[0.5, 0.0],
        lb=[-1.0, -1.0, -1.0],
        ub=[1.0, 1.0, 1.0],
    )


def _with(field: str, value) -> dict:
    d = _good()
    d[field] = value
    return d


def test_a_good_problem_is_accepted_and_frozen():
    qp = StepQP(**_good())
    assert (qp.n, qp.m) == (3, 2)
    np.testing.assert_allclose(qp.P, np.diag([2.0, 4.0, 6.0]))
    np.testing.assert_allclose(qp.q, -2.0 * np.array([1.0, 2.0, 3.0]) * np.array([0.1, 0.2, 0.3]))
    with pytest.raises(ValueError):
        qp.G[0] = 5.0  # read-only


@pytest.mark.parametrize("field", ["G", "uhat", "b", "lb", "ub"])
def test_nan_in_a_vector_names_the_field(field):
    d = _good()
    v = list(d[field])
    v[1] = np.nan
    with pytest.raises(ValueError, match=rf"StepQP\.{field}\b.*(NaN|nan)"):
        StepQP(**_with(field, v))


def test_nan_in_A_names_A_and_the_index():
    A = np.array(_good()["A"])
    A[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"StepQP\.A: non-finite value nan at index \(1, 2\)"):
        StepQP(**_with("A", A))


@pytest.mark.parametrize("field", ["G", "uhat", "A", "b"])
def test_infinity_is_rejected_outside_the_bounds(field):
    d = _good()
    arr = np.array(d[field], dtype=float)
    arr.flat[0] = np.inf
    with pytest.raises(ValueError, match=rf"StepQP\.{field}\b"):
        StepQP(**_with(field, arr))


@pytest.mark.parametrize(
    "field,value",
    [
        ("uhat", [0.0, 0.0]),
        ("b", [0.0]),
        ("lb", [0.0, 0.0, 0.0, 0.0]),
        ("ub", [[1.0, 1.0, 1.0]]),
        ("A", [[1.0, 1.0], [1.0, 1.0]]),
        ("G", [[1.0, 2.0, 3.0]]),
    ],
)
def test_wrong_shape_names_the_field(field, value):
    with pytest.raises(ValueError, match=rf"StepQP\.{field}\b"):
        StepQP(**_with(field, value))


def test_lb_above_ub_names_both_and_the_values():
    with pytest.raises(ValueError, match=r"StepQP\.lb: lb\[2\] = 2\.0 > ub\[2\] = 1\.0"):
        StepQP(**_with("lb", [-1.0, -1.0, 2.0]))


@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_nonpositive_weight_names_G_and_the_value(bad):
    with pytest.raises(ValueError, match=rf"StepQP\.G: weights must be > 0, got G\[1\] = {bad}"):
        StepQP(**_with("G", [1.0, bad, 1.0]))


def test_empty_bound_sides_are_rejected():
    with pytest.raises(ValueError, match="StepQP.lb/ub"):
        StepQP(**_with("lb", [-1.0, np.inf, -1.0]) | {"ub": [1.0, np.inf, 1.0]})


def test_infinite_bounds_and_zero_width_are_allowed():
    qp = StepQP(**_with("lb", [-np.inf, 0.5, -1.0]) | {"ub": [np.inf, 0.5, 1.0]})
    assert qp.lb[1] == qp.ub[1]


def test_dict_round_trip():
    qp = StepQP(**_good())
    back = StepQP.from_dict(qp.to_dict())
    for f in ("G", "uhat", "A", "b", "lb", "ub"):
        np.testing.assert_array_equal(getattr(back, f), getattr(qp, f))


def test_the_arrays_are_views_of_one_packed_vector_kept_through_pickling():
    import pickle

    from solvers.problem import packed_slices

    qp = StepQP([1.0, 2.0, 3.0], [0.1, 0.2, 0.3], [[1, 2, 3], [4, 5, 6]], [7, 8], [-1] * 3, [1] * 3)
    for back in (qp, pickle.loads(pickle.dumps(qp))):
        p = back.packed
        assert p.shape == (4 * 3 + 2 + 2 * 3,) and not p.flags.writeable
        for name, sl in packed_slices(3, 2).items():
            arr = getattr(back, name)
            assert np.array_equal(arr.reshape(-1), p[sl]) and np.shares_memory(arr, p)
            assert not arr.flags.writeable and arr.flags.c_contiguous
        assert back.A.shape == (2, 3) and np.array_equal(back.A, qp.A)
    empty = StepQP([1.0], [0.0], np.zeros((0, 1)), [], [-1], [1])
    assert empty.packed.size == 4 and empty.A.shape == (0, 1)
