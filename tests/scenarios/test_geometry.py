import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from scenarios.geometry import Circle, link_clearances, point_segment_distance

coord = st.floats(-1, 1)
pt = st.tuples(coord, coord).map(np.array)


@settings(max_examples=100, deadline=None)
@given(pt, pt, pt)
def test_point_segment_distance_matches_brute_force(p, a, b):
    ts = np.linspace(0, 1, 20001)
    brute = np.min(np.linalg.norm(a + ts[:, None] * (b - a) - p, axis=1))
    d = point_segment_distance(p, a, b)
    assert d <= brute + 1e-12
    assert brute - d <= np.linalg.norm(b - a) / 20000 + 1e-12


def test_degenerate_segment_is_a_point():
    assert point_segment_distance(np.array([3.0, 4.0]), np.zeros(2), np.zeros(2)) == 5.0


def test_link_clearances_min_over_obstacles_and_penetration():
    joints = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    obs = (Circle((0.5, 0.3), 0.1), Circle((1.5, 0.5), 0.2), Circle((0.5, -0.05), 0.1))
    d = link_clearances(joints, obs)
    np.testing.assert_allclose(d, [-0.05, 0.3])  # link 0 penetrated by the third circle


def test_no_obstacles_is_infinite_clearance():
    assert np.all(np.isinf(link_clearances(np.zeros((4, 2)), ())))
