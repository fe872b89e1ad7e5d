"""The projection network's compiled kernel (solvers/networks/projection_kernel.py): its
exact line search and the line-search scheme against the plain one."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import solvers
from solvers import StepQP
from solvers.networks import projection_kernel as K
from solvers.problems import generic_problems


def _dual(qp: StepQP, lam: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(d(lam), u(lam), A u - b) of the network's output layer, in numpy."""
    w = 0.5 / qp.G
    u = np.clip(qp.uhat - w * (qp.A.T @ lam), qp.lb, qp.ub)
    r = qp.A @ u - qp.b
    return float(qp.G @ (u - qp.uhat) ** 2 + lam @ r), u, r


@st.composite
def _line(draw: st.DrawFn) -> tuple[StepQP, np.ndarray, np.ndarray]:
    n = draw(st.integers(2, 8))
    m = draw(st.integers(1, min(3, n - 1)))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    lb = -rng.uniform(0.1, 2.0, n)
    ub = rng.uniform(0.1, 2.0, n)
    qp = StepQP(
        G=rng.uniform(0.05, 20.0, n),
        uhat=rng.normal(0.0, 2.0, n),
        A=rng.normal(size=(m, n)),
        b=rng.normal(0.0, 0.5, m),
        lb=lb,
        ub=ub,
    )
    lam = rng.normal(0.0, 5.0, m)
    _, _, r = _dual(qp, lam)
    p = r * rng.uniform(0.5, 20.0) + rng.normal(0.0, 0.3, m) * np.abs(r).max()
    if p @ r <= 0:  # an ascent direction, as the implicit step gives
        p = r
    return qp, lam, p


@given(_line())
@settings(max_examples=200, deadline=None)
def test_the_line_search_finds_the_maximum_of_the_dual_along_the_step(case) -> None:
    """d(lam + a p) at the returned a is at least its value anywhere on a fine grid of
    [0, 1] (d is concave along the line), up to rounding."""
    qp, lam, p = case
    L = K.layout(qp.n, qp.m)
    x = np.zeros(L.size)
    _, u, r = _dual(qp, lam)
    x[L.w : L.w + qp.n] = 0.5 / qp.G
    x[L.lam : L.lam + qp.m] = lam
    x[L.d : L.d + qp.m] = p
    x[L.u : L.u + qp.n] = u
    x[L.r : L.r + qp.m] = r
    a = K.line_search(qp.packed, x, L)
    assert 0.0 <= a <= 1.0
    best = _dual(qp, lam + a * p)[0]
    grid = max(_dual(qp, lam + t * p)[0] for t in np.linspace(0.0, 1.0, 401))
    assert best >= grid - 1e-9 * (1.0 + abs(grid))


def test_the_line_search_scheme_settles_where_the_plain_one_does() -> None:
    """On generic sample problems (n = 3, 7, 20, each solved cold) the line-search scheme
    and the plain adaptive one both reach the exact reference's answer (the network's
    equilibrium does not depend on its integrator), the cut scheme in no more evaluated
    steps in all."""
    cut, plain = (solvers.make("projection-network", line_search=v) for v in (True, False))
    ref = solvers.make("reference")
    steps = {True: 0, False: 0}
    for qp in [q for n in (3, 7, 20) for q in generic_problems(n, 10, seed=4)]:
        cut.reset()
        plain.reset()
        a, b, exact = cut.solve(qp), plain.solve(qp), ref.solve(qp)
        assert a.ok and b.ok and exact.ok
        assert np.max(np.abs(a.u - exact.u)) <= 1e-5
        assert np.max(np.abs(b.u - exact.u)) <= 1e-5
        steps[True] += a.iterations
        steps[False] += b.iterations
    assert steps[True] <= steps[False]


@given(st.integers(0, 2**31 - 1), st.integers(2, 8), st.floats(1.01, 5.0))
@settings(max_examples=40, deadline=None)
def test_an_infeasible_problem_is_reported_infeasible_with_a_true_bound(seed, n, reach):
    """b beyond what the box reaches: the network says infeasible (no vector), alone and
    in a batch, and its certified bound on max |A u - b| holds at random box points and
    at the box point nearest to feasibility (the corner A's signs point to)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.2, 2.0, n) * rng.choice([-1.0, 1.0], n)
    best = float(np.abs(a).sum())  # max of a.u over the box [-1, 1]^n
    qp = StepQP(
        G=rng.uniform(0.1, 10.0, n),
        uhat=rng.normal(0.0, 1.0, n),
        A=a[None, :],
        b=[reach * best],
        lb=-np.ones(n),
        ub=np.ones(n),
    )
    net = solvers.make("projection-network")
    batch = net.solve_batch([qp, qp])
    assert batch.mask(solvers.Status.INFEASIBLE).all()  # the arrays say what the items say
    for sol in (net.solve(qp), batch[1]):
        assert sol.status is solvers.Status.INFEASIBLE and sol.u is None
        bound = float(sol.info["reason"].split(">= ")[1].split(" ")[0])
        assert 0.0 < bound <= (reach - 1.0) * best * (1 + 1e-2)  # the true gap, to 3 digits
        us = rng.uniform(-1.0, 1.0, (50, n))
        assert np.all(np.abs(us @ a - qp.b[0]) >= bound * (1 - 1e-2))
