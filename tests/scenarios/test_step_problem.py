import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from scenarios.kinematics import PlanarArm
from scenarios.step_problem import Limits, step_bounds, tracking_rows

ARM = PlanarArm((0.4, 0.4, 0.25))
LIM = Limits(np.full(3, -3.0), np.full(3, 3.0), np.full(3, 0.5), np.full(3, 2.0))
DT, DELTA = 0.05, np.radians(1.0)


def test_bounds_are_the_intersection_of_three_boxes():
    q = np.array([0.0, 2.99, 0.0])  # joint 1 near its upper limit
    dq_prev = np.array([0.0, 0.0, 0.02])  # joint 2 moving
    b = step_bounds(q, dq_prev, LIM, DT, DELTA)
    acc = 2.0 * DT * DT
    np.testing.assert_allclose(b.lb * DELTA, [-acc, -acc, 0.02 - acc])
    np.testing.assert_allclose(b.ub * DELTA, [acc, min(0.01, acc), min(0.025, 0.02 + acc)])
    assert not b.dropped_acceleration.any()


def test_acceleration_dropped_when_it_conflicts():
    q = np.array([0.0, 2.999, 0.0])
    dq_prev = np.array([0.0, 0.02, 0.0])  # moving fast into the limit
    b = step_bounds(q, dq_prev, LIM, DT, DELTA)
    assert b.dropped_acceleration[1] and b.lb[1] <= b.ub[1]
    assert b.ub[1] * DELTA <= 0.001 + 1e-15  # the joint limit still holds


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=3, max_size=3),
    st.floats(0, 2 * np.pi),
    st.floats(1e-4, 1e-2),
)
def test_rows_encode_the_desired_displacement(q, theta, size):
    q = np.array(q)
    assume(np.linalg.svd(ARM.jacobian(q), compute_uv=False)[-1] > 0.05)  # away from singularities
    v_d = size * np.array([np.cos(theta), np.sin(theta)])
    rows = tracking_rows(ARM, q, v_d, DELTA, np.array([1.0, 0.0]), row_unit=1e-3)
    u, *_ = np.linalg.lstsq(rows.A, rows.b, rcond=None)  # any u with A u = b ...
    np.testing.assert_allclose(
        ARM.jacobian(q) @ (u * DELTA), v_d, atol=1e-12
    )  # ... moves the EE by v_d
    np.testing.assert_allclose(rows.b, [size * 1e3, 0.0], atol=1e-12)  # in mm
    np.testing.assert_allclose(rows.A, np.stack([rows.tangential, rows.orthogonal]) * 1e3)


def test_zero_displacement_uses_path_direction():
    rows = tracking_rows(ARM, np.zeros(3), np.zeros(2), DELTA, np.array([0.0, 2.0]))
    np.testing.assert_allclose(rows.direction, [0.0, 1.0])
    np.testing.assert_allclose(rows.b, 0.0)
