"""Capsule-sphere distances against brute force and coal; their gradients against finite
differences of the clearance in joint space."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import scenarios
from scenarios.spatial.distances import link_clearances, pair_distances

coord = st.floats(-1.0, 1.0, allow_nan=False)
point = st.tuples(coord, coord, coord)


@settings(max_examples=60, deadline=None)
@given(a=point, b=point, c=point, r=st.floats(0.01, 0.2), rho=st.floats(0.01, 0.2))
@example(a=(0.0, 0.0, -0.5), b=(0.0, -0.75, -0.5), c=(0.0, -0.5, -0.5), r=0.125, rho=0.125)
def test_distance_is_the_brute_force_minimum_over_the_segment(a, b, c, r, rho):
    ends = np.array([[a, b]])
    pd = pair_distances(ends, np.array([r]), np.array([[*c, rho]]))
    ts = np.linspace(0.0, 1.0, 20001)
    pts = np.array(a)[None, :] + ts[:, None] * (np.array(b) - np.array(a))[None, :]
    brute = np.linalg.norm(pts - np.array(c), axis=1).min() - r - rho
    # the grid's nearest point is within half a grid step of the true closest point, and
    # the distance is 1-Lipschitz along the segment: brute overshoots by at most that
    # (a linear error when c lies on the segment, e.g. a = (0, 0, -.5), b = (0, -.75, -.5),
    # c = (0, -.5, -.5): 1.25e-5)
    half_step = 0.5 * float(np.linalg.norm(np.array(b) - np.array(a))) / (len(ts) - 1)
    assert pd.distance[0, 0] <= brute + 1e-12
    assert pd.distance[0, 0] >= brute - half_step - 1e-12
    np.testing.assert_allclose(np.linalg.norm(pd.closest[0, 0] - c) - r - rho, pd.distance[0, 0])


def test_distance_agrees_with_coal():
    coal = pytest.importorskip("coal")
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(20):
        a, b, c = rng.uniform(-0.5, 0.5, size=(3, 3))
        r, rho = rng.uniform(0.02, 0.1, size=2)
        ours = pair_distances(np.array([[a, b]]), np.array([r]), np.array([[*c, rho]]))
        mid, axis = (a + b) / 2, b - a
        length = float(np.linalg.norm(axis))
        z = axis / length
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        d = coal.distance(
            coal.Capsule(r, length),
            coal.Transform3s(R, mid),
            coal.Sphere(rho),
            coal.Transform3s(np.eye(3), c),
            req,
            res,
        )
        if d > 0:  # coal's penetration depth is another quantity; compare separations
            assert ours.distance[0, 0] == pytest.approx(d, abs=1e-9)
            compared += 1
    assert compared >= 10


@pytest.mark.parametrize("name", ["panda_circle", "pa10_line"])
def test_clearance_gradient_matches_finite_differences(name):
    sc = scenarios.load(name)
    rng = np.random.default_rng(3)
    eps = 1e-7
    for _ in range(3):
        q = sc.q0 + rng.normal(scale=0.2, size=sc.arm.n)
        d, g = link_clearances(sc.arm.kinematics(q), sc.arm.capsules, sc.spheres)
        for j in range(sc.arm.n):
            dq = np.zeros(sc.arm.n)
            dq[j] = eps
            dp, _ = link_clearances(sc.arm.kinematics(q + dq), sc.arm.capsules, sc.spheres)
            dm, _ = link_clearances(sc.arm.kinematics(q - dq), sc.arm.capsules, sc.spheres)
            np.testing.assert_allclose(g[:, j], (dp - dm) / (2 * eps), atol=1e-6)
        assert np.isfinite(d).all()


def test_no_spheres_gives_infinite_clearance_and_zero_gradient():
    sc = scenarios.load("panda_line_free")
    d, g = link_clearances(sc.arm.kinematics(sc.q0), sc.arm.capsules, sc.spheres)
    assert np.isinf(d).all() and not g.any()
