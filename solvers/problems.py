"""Seeded sample problems of the paper's shape, shared by the tests, benchmarks and docs tools.

    from solvers.problems import feasible_problems, infeasible_problems, drifting_sequence
    for name, qp in feasible_problems(seed=0): ...      # list[(str, StepQP)]
    for name, qp in infeasible_problems(seed=0): ...    # provably infeasible
    for name, qp in hard_problems(seed=0): ...          # tight, badly scaled, huge, pinned
    qps = drifting_sequence(seed=0, n=3, m=2, steps=40) # slowly varying, always feasible
    qps = control_sequence(seed=0)                      # drifting, with one infeasible
                                                        # step and a change of size
    qps = paper_problems(n=3, count=100, seed=0)        # rows from a random arm pose
    qps = generic_problems(n=3, count=100, seed=0)      # A normal (problem sets' law)
    qps = paper_sequence(n=3, steps=200, seed=0)        # a drifting arm pose

Every problem is a ``solvers.StepQP`` (minimise ``sum G (u - uhat)^2`` s.t. ``A u = b``,
``lb <= u <= ub``; u dimensionless) of the paper's size (n = 3 joints, m = 2 equality
rows) or larger (n = 7, 20, ...). The same seed always gives the same numbers.

Two kinds:

- the named problem sets (``feasible_problems``, ``infeasible_problems``) and sequences
  (``drifting_sequence``, ``control_sequence``): random, degenerate (zero-width bounds,
  dependent rows, no rows, infinite bounds) and badly scaled problems; names say what a
  problem exercises and its size, e.g. ``n3_zero_width``, and are stable for a given seed.
  Feasibility is by construction (``b`` is ``A`` times a point strictly inside the box);
  infeasibility is proved in each generator's docstring.
- paper-shaped problems (``paper_qp``, ``paper_shaped``, ``paper_problems``,
  ``paper_sequence``): the rows of Eqs (1)-(2) at a random pose of a planar arm, with
  the weights of Section 2; and their generic counterparts (``generic_qp``,
  ``generic_problems``), used by the work-precision benchmark and the network tests.
"""

from __future__ import annotations

import numpy as np

from .problem import StepQP

__all__ = [
    "PAPER_LINKS",
    "control_sequence",
    "drifting_sequence",
    "feasible_problems",
    "generic_problems",
    "generic_qp",
    "inequality_problems",
    "inequality_sequence",
    "infeasible_inequality_problems",
    "hard_problems",
    "HIGHS_CYCLING",
    "ALL_ON_BOUNDS",
    "SPREAD_WEIGHTS",
    "infeasible_problems",
    "paper_problems",
    "paper_qp",
    "paper_sequence",
    "paper_shaped",
]


def _box(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds like the paper's: lb in [-2, -0.5], ub in [0.5, 2] (u is dimensionless)."""
    return -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)


def _inside(
    rng: np.random.Generator, lb: np.ndarray, ub: np.ndarray, margin: float = 0.2
) -> np.ndarray:
    """A point strictly inside the box: ``margin`` of each side's width away from it."""
    t = rng.uniform(margin, 1.0 - margin, lb.shape[0])
    return lb + t * (ub - lb)


def _random(
    rng: np.random.Generator,
    n: int,
    m: int,
    *,
    uhat_scale: float = 1.0,
    G: np.ndarray | None = None,
) -> StepQP:
    """Feasible by construction: b = A u0 with u0 inside the box."""
    lb, ub = _box(rng, n)
    A = rng.normal(size=(m, n))
    b = A @ _inside(rng, lb, ub)
    if G is None:
        G = rng.uniform(0.001, 16.0, n)  # the paper's G range: G_min = 0.001, Y_max = 16
    uhat = uhat_scale * rng.normal(size=n)
    return StepQP(G=G, uhat=uhat, A=A, b=b, lb=lb, ub=ub)


def _equality_minimiser(qp: StepQP) -> np.ndarray:
    """argmin of the cost subject to A u = b alone (bounds ignored)."""
    if qp.m == 0:
        return qp.uhat.copy()
    d = 1.0 / np.sqrt(qp.G)  # u = uhat + d y turns the cost into |y|^2
    y, *_ = np.linalg.lstsq(qp.A * d, qp.b - qp.A @ qp.uhat, rcond=None)
    return qp.uhat + d * y


def _active(rng: np.random.Generator, n: int, m: int) -> StepQP:
    """A bound is active at the optimum: redraw until the equality-only minimiser lies
    outside the box (then, the cost being strictly convex, the optimum is on its boundary)."""
    while True:
        qp = _random(rng, n, m, uhat_scale=6.0)
        u = _equality_minimiser(qp)
        if np.any(u < qp.lb) or np.any(u > qp.ub):
            return qp


def _zero_width(rng: np.random.Generator, n: int, m: int) -> StepQP:
    """One variable pinned (lb == ub), the rest as in ``_random``."""
    lb, ub = _box(rng, n)
    u0 = _inside(rng, lb, ub)
    j = int(rng.integers(n))
    lb[j] = ub[j] = u0[j]
    A = rng.normal(size=(m, n))
    return StepQP(G=rng.uniform(0.1, 10.0, n), uhat=rng.normal(size=n), A=A, b=A @ u0, lb=lb, ub=ub)


def _dependent_rows(rng: np.random.Generator, n: int, m: int, repeat: bool) -> StepQP:
    """m independent rows plus one more: a copy of row 0 (``repeat``) or a random
    combination of the rows; b extended consistently, so the problem stays feasible."""
    qp = _random(rng, n, m)
    coef = np.eye(m)[0] if repeat else rng.normal(size=m)
    A = np.vstack([qp.A, coef @ qp.A])
    b = np.append(qp.b, coef @ qp.b)
    return StepQP(G=qp.G, uhat=qp.uhat, A=A, b=b, lb=qp.lb, ub=qp.ub)


def _infinite_bounds(rng: np.random.Generator, n: int, m: int) -> StepQP:
    """Some bounds infinite (one side of one variable, both sides of another)."""
    qp = _random(rng, n, m, uhat_scale=2.0)
    lb, ub = qp.lb.copy(), qp.ub.copy()
    lb[0] = -np.inf
    lb[1], ub[1] = -np.inf, np.inf
    return StepQP(G=qp.G, uhat=qp.uhat, A=qp.A, b=qp.b, lb=lb, ub=ub)


def feasible_problems(seed: int = 0) -> list[tuple[str, StepQP]]:
    """Named feasible problems of sizes n = 3, 7, 20; each has a unique optimum (G > 0).

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same problems.

    Returns
    -------
    list of (str, StepQP)
        15 (name, problem) pairs, names such as ``n3_zero_width`` (size first).

    Notes
    -----
    ``*_random``: the generic case; ``*_active``: uhat far outside the box, so bounds are
    active at the optimum; ``*_zero_width``: one variable with lb == ub; ``*_repeated_row``
    / ``*_dependent_row``: a redundant but consistent equality row (rank-deficient A);
    ``*_bad_scaling``: G log-spaced over 1e-3..1e3; ``*_infinite_bounds``: some bounds
    +-inf; ``n3_no_equalities``: m = 0.
    """
    rng = np.random.default_rng([seed, 1])
    out: list[tuple[str, StepQP]] = []
    for k in range(3):
        out.append((f"n3_random_{k}", _random(rng, 3, 2)))
    out.append(("n3_active", _active(rng, 3, 2)))
    out.append(("n3_zero_width", _zero_width(rng, 3, 2)))
    out.append(("n3_repeated_row", _dependent_rows(rng, 3, 2, repeat=True)))
    out.append(("n3_bad_scaling", _random(rng, 3, 2, uhat_scale=3.0, G=np.array([1e-3, 1.0, 1e3]))))
    out.append(("n3_infinite_bounds", _infinite_bounds(rng, 3, 2)))
    out.append(("n3_no_equalities", _random(rng, 3, 0, uhat_scale=3.0)))
    out.append(("n7_random", _random(rng, 7, 2)))
    out.append(("n7_active", _active(rng, 7, 3)))
    out.append(("n7_dependent_row", _dependent_rows(rng, 7, 3, repeat=False)))
    out.append(("n7_bad_scaling", _random(rng, 7, 2, uhat_scale=3.0, G=np.logspace(-3, 3, 7))))
    out.append(("n20_random", _random(rng, 20, 4)))
    out.append(("n20_active", _active(rng, 20, 4)))
    return out


def _sum_beyond_box(rng: np.random.Generator, n: int) -> StepQP:
    """Row 0 is a u = b with a > 0 and b > a . ub: unreachable, since a . u <= a . ub
    for every u in the box. The other row is random (consistent on its own)."""
    lb, ub = _box(rng, n)
    a = rng.uniform(0.5, 1.5, n)
    A = np.vstack([a, rng.normal(size=n)])
    b = np.array([a @ ub + rng.uniform(0.1, 1.0), rng.normal()])
    return StepQP(G=rng.uniform(0.1, 10.0, n), uhat=rng.normal(size=n), A=A, b=b, lb=lb, ub=ub)


def _inconsistent_rows(rng: np.random.Generator, n: int) -> StepQP:
    """Row 1 repeats row 0 with a different right-hand side: no u satisfies both."""
    qp = _random(rng, n, 1)
    A = np.vstack([qp.A, qp.A])
    b = np.array([qp.b[0], qp.b[0] + rng.uniform(0.5, 1.0)])
    return StepQP(G=qp.G, uhat=qp.uhat, A=A, b=b, lb=qp.lb, ub=qp.ub)


def _pinned_inconsistent(rng: np.random.Generator, n: int) -> StepQP:
    """Every variable pinned (lb == ub = v) and b = A v + d with d != 0."""
    v = rng.uniform(-1.0, 1.0, n)
    A = rng.normal(size=(2, n))
    b = A @ v + np.array([0.5, -0.5])
    return StepQP(G=np.ones(n), uhat=np.zeros(n), A=A, b=b, lb=v, ub=v.copy())


def infeasible_problems(seed: int = 0) -> list[tuple[str, StepQP]]:
    """Named problems with no feasible point (see each generator's docstring for why).

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same problems.

    Returns
    -------
    list of (str, StepQP)
        4 (name, problem) pairs: ``n3_eq_outside_box``, ``n3_inconsistent_rows``,
        ``n3_pinned_inconsistent``, ``n7_eq_outside_box``.
    """
    rng = np.random.default_rng([seed, 2])
    return [
        ("n3_eq_outside_box", _sum_beyond_box(rng, 3)),
        ("n3_inconsistent_rows", _inconsistent_rows(rng, 3)),
        ("n3_pinned_inconsistent", _pinned_inconsistent(rng, 3)),
        ("n7_eq_outside_box", _sum_beyond_box(rng, 7)),
    ]


# ---------------------------------------------------------------------------------------
# Problems with general inequality rows C u <= d


def _optimum(qp: StepQP) -> np.ndarray:
    """The exact optimum of a feasible problem (the reference's enumeration, n <= 8)."""
    from .reference import enumerate_active_sets

    u, _ = enumerate_active_sets(qp, 1e-10)
    assert u is not None, "the generators only ask for optima of feasible problems"
    return u


def _witness(rng: np.random.Generator, qp: StepQP) -> np.ndarray:
    """A feasible point of a ``_random``-made problem: the minimiser of |u - c|^2 over
    A u = b, with c inside the box, moved into the box by the optimum itself when needed.
    Uses the exact optimum of the problem with uhat = a point inside the box."""
    c = _inside(rng, qp.lb, qp.ub, margin=0.3)
    return _optimum(StepQP(G=np.ones(qp.n), uhat=c, A=qp.A, b=qp.b, lb=qp.lb, ub=qp.ub))


def _cut_row(
    rng: np.random.Generator, u_opt: np.ndarray, u_feas: np.ndarray, active: bool
) -> tuple[np.ndarray, float]:
    """A row c u <= e that ``u_feas`` satisfies strictly and that cuts ``u_opt`` off
    (``active``: the optimum moves onto it) or leaves it inside by a margin (inactive)."""
    c = np.asarray(rng.normal(size=u_opt.shape[0]), dtype=float)
    if active:
        if c @ u_opt < c @ u_feas:
            c = -c
        gap = float(c @ (u_opt - u_feas))
        return c, float(c @ u_feas + rng.uniform(0.3, 0.7) * gap)
    return c, float(max(c @ u_opt, c @ u_feas) + rng.uniform(0.2, 0.5) * np.linalg.norm(c))


def _with_rows(qp: StepQP, rows: list[tuple[np.ndarray, float]]) -> StepQP:
    C = np.array([r[0] for r in rows]).reshape(len(rows), qp.n)
    d = np.array([r[1] for r in rows], dtype=float)
    return StepQP(G=qp.G, uhat=qp.uhat, A=qp.A, b=qp.b, lb=qp.lb, ub=qp.ub, C=C, d=d)


def _row_problem(
    rng: np.random.Generator, n: int, m: int, kinds: str, uhat_scale: float = 2.0
) -> StepQP:
    """A ``_random`` problem plus one row per letter of ``kinds``: ``a`` active (cuts the
    optimum without rows off), ``i`` inactive (satisfied by a margin at that optimum),
    ``D`` a duplicate of the previous row, ``Z`` a zero row with d = 1 (0 <= 1)."""
    while True:
        qp = _random(rng, n, m, uhat_scale=uhat_scale)
        u_opt, u_feas = _optimum(qp), _witness(rng, qp)
        if np.linalg.norm(u_opt - u_feas) > 1e-3:
            break
    rows: list[tuple[np.ndarray, float]] = []
    for k in kinds:
        if k == "D":
            rows.append((rows[-1][0].copy(), rows[-1][1]))
        elif k == "Z":
            rows.append((np.zeros(n), 1.0))
        else:
            rows.append(_cut_row(rng, u_opt, u_feas, active=k == "a"))
    return _with_rows(qp, rows)


def inequality_problems(seed: int = 0) -> list[tuple[str, StepQP]]:
    """Named feasible problems with rows C u <= d; each has a unique optimum (G > 0).

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same problems.

    Returns
    -------
    list of (str, StepQP)
        10 (name, problem) pairs. Feasible by construction: every row is satisfied
        strictly at a feasible point of the problem without rows.

    Notes
    -----
    ``*_row_active``: one row cutting the row-free optimum off, so it is active at the
    optimum; ``*_row_inactive``: one row the row-free optimum satisfies by a margin (the
    answer is the row-free one); ``*_rows_mixed``: active and inactive rows;
    ``*_row_duplicated``: an active row given twice (dependent active rows);
    ``*_row_zero``: a zero row (0 <= 1) beside an active row; ``n3_rows_no_equalities``:
    m = 0; ``n7_rows_verified``: 3^7 x 2^4 active sets, beyond the reference's
    enumeration (its verified path).
    """
    rng = np.random.default_rng([seed, 5])
    return [
        ("n3_row_active", _row_problem(rng, 3, 2, "a")),
        ("n3_row_inactive", _row_problem(rng, 3, 2, "i")),
        ("n3_rows_mixed", _row_problem(rng, 3, 2, "aii")),
        ("n3_row_duplicated", _row_problem(rng, 3, 2, "aD")),
        ("n3_row_zero", _row_problem(rng, 3, 2, "Za")),
        ("n3_rows_no_equalities", _row_problem(rng, 3, 0, "ai", uhat_scale=3.0)),
        ("n3_rows_many", _row_problem(rng, 3, 2, "aiaiai")),
        ("n7_row_active", _row_problem(rng, 7, 2, "a")),
        ("n7_rows_mixed", _row_problem(rng, 7, 2, "ai")),
        ("n7_rows_verified", _row_problem(rng, 7, 2, "aiai")),
    ]


def infeasible_inequality_problems(seed: int = 0) -> list[tuple[str, StepQP]]:
    """Named problems whose rows C u <= d leave no feasible point.

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same problems.

    Returns
    -------
    list of (str, StepQP)
        4 pairs: ``n3_zero_row_negative`` (0 <= -1); ``n3_row_outside_box``
        (u_0 <= lb_0 - 0.5); ``n3_rows_opposed`` (c u <= e and -c u <= -(e + 0.5));
        ``n3_row_against_equality`` (a_0 u <= b_0 - 0.5 beside a_0 u = b_0).
    """
    rng = np.random.default_rng([seed, 6])
    out: list[tuple[str, StepQP]] = []
    qp = _random(rng, 3, 2)
    out.append(("n3_zero_row_negative", _with_rows(qp, [(np.zeros(3), -1.0)])))
    qp = _random(rng, 3, 2)
    out.append(("n3_row_outside_box", _with_rows(qp, [(np.eye(3)[0], float(qp.lb[0] - 0.5))])))
    qp = _random(rng, 3, 2)
    c = rng.normal(size=3)
    out.append(("n3_rows_opposed", _with_rows(qp, [(c, 0.1), (-c, -0.6)])))
    qp = _random(rng, 3, 2)
    out.append(("n3_row_against_equality", _with_rows(qp, [(qp.A[0], float(qp.b[0] - 0.5))])))
    return out


def inequality_sequence(seed: int = 0, steps: int = 20) -> list[StepQP]:
    """``steps`` drifting n = 3 problems (``drifting_sequence``), each with two rows: one
    fixed-direction row that the drift moves in and out of the active set, one inactive.

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same sequence.
    steps : int
        Length of the sequence.

    Returns
    -------
    list of StepQP
        ``steps`` feasible problems of shape (n, m, p) = (3, 2, 2).
    """
    rng = np.random.default_rng([seed, 7])
    c = rng.normal(size=3)
    out: list[StepQP] = []
    for qp in drifting_sequence(seed, n=3, m=2, steps=steps):
        u_opt, u_feas = _optimum(qp), _witness(rng, qp)
        cs = c if c @ u_opt >= c @ u_feas else -c  # u_feas below, u_opt above
        lo, hi = float(cs @ u_feas), float(cs @ u_opt)
        t = 0.8 + 0.5 * np.sin(len(out) / 3.0)  # < 1: the row cuts the optimum off (active)
        rows = [(cs, lo + t * (hi - lo)), (np.ones(3), float(np.ones(3) @ u_opt) + 1.0)]
        out.append(_with_rows(qp, rows))
    return out


#: A feasible problem (tight bounds, weights over 1e-2..1e-1 with one at 8e-3) on which
#: HiGHS 1.16's QP solver cycles for minutes through every front end; OSQP and DAQP solve
#: it at once (the reproducer of its cycling).
HIGHS_CYCLING = StepQP(
    G=np.array(
        [
            0.07173393773008382,
            0.11703151500955755,
            0.34262597488216817,
            0.00835857478019875,
            0.0092856171939285,
        ]
    ),
    uhat=np.array([0.0, 0.0, 0.0, 4.153542322310145, 0.0]),
    A=np.array(
        [
            [
                -3.239709603814082,
                -3.0538508377894784,
                -4.029102325112913,
                -2.731668554357597,
                -1.878992655907682,
            ],
            [
                0.23536425892065826,
                -0.7283122173644957,
                -1.0088976133392946,
                -1.4642926414381787,
                -0.07606904931903398,
            ],
        ]
    ),
    b=np.array([4.91618372458915, 0.0]),
    lb=np.array(
        [
            -0.3443009581314892,
            -0.25692521218409636,
            -0.11678498272130204,
            -0.24154877576620323,
            -1.7061916061389568,
        ]
    ),
    ub=np.array(
        [
            0.3443009581314892,
            0.25692521218409636,
            0.11678498272130204,
            0.24154877576620323,
            1.7061916061389568,
        ]
    ),
)


#: Every variable on a bound (boxes 1e-5 wide, the row's value leaving no free variable):
#: the optimum [0.1, 0.1, 0.10001] has multipliers of the right signs (lam in [1.8, 5.4]),
#: but not the least-squares ones (lam = 0.93), which a sign check after the fit refused.
ALL_ON_BOUNDS = StepQP(
    G=np.array([1.0, 2.0, 3.0]),
    uhat=np.array([1.0, -1.0, 1.0]),
    A=np.array([[1.0, 1.0, 1.0]]),
    b=np.array([0.30001]),
    lb=np.array([0.1, 0.1, 0.1]),
    ub=np.array([0.10001, 0.10001, 0.10001]),
)

#: Weights 1e6, 1, 1e-6: the optimum puts the row's 10 on the cheap variable (cost 1e-4);
#: a vector 1.0 away from it (say [0, 1, 9], cost 1) leaves a stationarity residual of 2
#: on the middle variable, within any tolerance that grows with max G.
SPREAD_WEIGHTS = StepQP(
    G=np.array([1e6, 1.0, 1e-6]),
    uhat=np.array([0.0, 0.0, 0.0]),
    A=np.array([[1.0, 1.0, 1.0]]),
    b=np.array([10.0]),
    lb=np.array([-12.0, -12.0, -12.0]),
    ub=np.array([12.0, 12.0, 12.0]),
)


def _spread(rng: np.random.Generator, n: int, m: int) -> StepQP:
    """Weights over 1e-6..1e6: n - m of them log-uniform over 1e-6..1e-3 (cheap), the
    other m over 1e-3..1e6, in random order; the rest as in ``_random`` (uhat 3x wider,
    so bounds are active). With more cheap variables than rows the cheap directions are
    nearly flat: an answer far along one costs almost nothing and leaves a gradient of
    about 1e-6 times its error, which a stationarity test in gradient units misses."""
    cheap = np.exp(rng.uniform(np.log(1e-6), np.log(1e-3), max(n - m, 0)))
    dear = np.exp(rng.uniform(np.log(1e-3), np.log(1e6), n - cheap.size))
    G = rng.permutation(np.concatenate([cheap, dear]))
    return _random(rng, n, m, uhat_scale=3.0, G=G)


def _tight(rng: np.random.Generator, n: int, m: int, slack: float) -> StepQP:
    """Feasible with little room: b = A u0 where u0 lies ``slack`` of the width inside one
    face of the box, and uhat far outside (so the optimum sits on the boundary)."""
    lb, ub = _box(rng, n)
    A = rng.normal(size=(m, n))
    u0 = ub - slack * (ub - lb)
    return StepQP(
        G=rng.uniform(0.001, 16.0, n), uhat=6.0 * rng.normal(size=n), A=A, b=A @ u0, lb=lb, ub=ub
    )


def _pinned(rng: np.random.Generator, n: int, m: int, k: int) -> StepQP:
    """``k`` variables pinned (lb == ub), the rest free in the box; feasible."""
    lb, ub = _box(rng, n)
    u0 = _inside(rng, lb, ub)
    idx = rng.choice(n, size=k, replace=False)
    lb[idx] = ub[idx] = u0[idx]
    A = rng.normal(size=(m, n))
    return StepQP(
        G=rng.uniform(0.1, 10.0, n), uhat=3 * rng.normal(size=n), A=A, b=A @ u0, lb=lb, ub=ub
    )


def _huge_target(rng: np.random.Generator, n: int, m: int, magnitude: float) -> StepQP:
    """uhat of size ``magnitude`` (e.g. 1e10) with the usual box: the optimum is on the
    boundary, and an equality residual must be judged absolutely, not relative to uhat."""
    qp = _random(rng, n, m)
    uhat = magnitude * rng.choice([-1.0, 1.0], n) * rng.uniform(0.5, 1.0, n)
    return StepQP(G=qp.G, uhat=uhat, A=qp.A, b=qp.b, lb=qp.lb, ub=qp.ub)


def hard_problems(seed: int = 0) -> list[tuple[str, StepQP]]:
    """Named feasible problems that break claims: tight, badly scaled, pinned, huge.

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same problems.

    Returns
    -------
    list of (str, StepQP)
        (name, problem) pairs, every one feasible with a unique optimum: ``*_tight``
        (the feasible set a sliver 1e-3 of the box wide near one face), ``*_weights_1e3``
        / ``*_weights_1e5`` (G log-spaced over 1e-3..1e3 / 1e-5..1e5, uhat far out),
        ``*_pinned`` (most variables lb == ub), ``*_duplicated_rows`` (every row twice),
        ``*_huge_uhat`` (|uhat| ~ 1e6 and 1e10), ``n5_highs_cycling`` (``HIGHS_CYCLING``),
        ``n3_all_on_bounds`` (``ALL_ON_BOUNDS``), ``n3_weights_1e6`` (``SPREAD_WEIGHTS``)
        and ``n3_spread_1e6_0`` .. ``n7_spread_1e6_1`` (two each, G over 1e-6..1e6 with
        n - 2 of them below 1e-3, m = 2: ``_spread``; drawn from their own stream, so
        the problems before them do not move).
    """
    rng = np.random.default_rng([seed, 3])
    out: list[tuple[str, StepQP]] = []
    out.append(("n3_tight", _tight(rng, 3, 2, 1e-3)))
    out.append(("n7_tight", _tight(rng, 7, 3, 1e-3)))
    for n in (3, 7):
        for span in (3, 5):
            qp = _random(rng, n, 2, uhat_scale=5.0, G=np.logspace(-span, span, n))
            out.append((f"n{n}_weights_1e{span}", qp))
    out.append(("n3_pinned", _pinned(rng, 3, 2, 1)))
    out.append(("n7_pinned", _pinned(rng, 7, 2, 5)))
    qp = _random(rng, 5, 2)
    out.append(
        (
            "n5_duplicated_rows",
            StepQP(
                G=qp.G,
                uhat=qp.uhat,
                A=np.vstack([qp.A, qp.A]),
                b=np.concatenate([qp.b, qp.b]),
                lb=qp.lb,
                ub=qp.ub,
            ),
        )
    )
    out.append(("n3_huge_uhat_1e6", _huge_target(rng, 3, 2, 1e6)))
    out.append(("n3_huge_uhat_1e10", _huge_target(rng, 3, 2, 1e10)))
    out.append(("n7_huge_uhat_1e10", _huge_target(rng, 7, 2, 1e10)))
    out.append(("n5_highs_cycling", HIGHS_CYCLING))
    out.append(("n3_all_on_bounds", ALL_ON_BOUNDS))
    out.append(("n3_weights_1e6", SPREAD_WEIGHTS))
    spread = np.random.default_rng([seed, 3, 6])
    out += [(f"n{n}_spread_1e6_{k}", _spread(spread, n, 2)) for k in range(2) for n in range(3, 8)]
    return out


def drifting_sequence(
    seed: int = 0, n: int = 3, m: int = 2, steps: int = 40, drift: float = 0.02
) -> list[StepQP]:
    """``steps`` consecutive problems whose data move by about ``drift`` (relative) per
    step, like a control loop's: A, G, uhat, the bounds (as velocity limits do) and a
    feasible point wander slowly, and b is A times that point, so every problem is
    feasible. uhat is large enough that bounds enter and leave the active set.

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same sequence.
    n, m : int
        Variables and equality rows of every step.
    steps : int
        Length of the sequence.
    drift : float
        Relative change of the data per step (dimensionless).

    Returns
    -------
    list of StepQP
        ``steps`` feasible problems of shape (n, m).
    """
    rng = np.random.default_rng([seed, 3])
    lb, ub = _box(rng, n)
    A = rng.normal(size=(m, n))
    logG = rng.uniform(np.log(0.01), np.log(16.0), n)
    uhat = 2.0 * rng.normal(size=n)
    t = rng.uniform(0.3, 0.7, n)  # position of the feasible point in the box, 0..1
    out = []
    for _ in range(steps):
        A = A + drift * rng.normal(size=A.shape)
        logG = logG + drift * rng.normal(size=n)
        uhat = uhat + 5 * drift * rng.normal(size=n)
        lb = lb * np.exp(drift * rng.normal(size=n))  # stays < 0
        ub = ub * np.exp(drift * rng.normal(size=n))  # stays > 0
        t = np.clip(t + drift * rng.normal(size=n), 0.2, 0.8)
        out.append(StepQP(G=np.exp(logG), uhat=uhat, A=A, b=A @ (lb + t * (ub - lb)), lb=lb, ub=ub))
    return out


def control_sequence(seed: int = 0) -> list[StepQP]:
    """What one solver sees in a control loop, with the events that test its state: 10
    drifting n = 3 steps, one infeasible step (``n3_eq_outside_box``), 10 more drifting
    steps, 5 steps of an n = 7 problem (re-setup), then 5 of a new n = 3 one.

    Parameters
    ----------
    seed : int
        Seed; the same seed gives the same sequence.

    Returns
    -------
    list of StepQP
        31 problems; index 10 is infeasible, indices 21-25 have n = 7 (a re-setup).
    """
    first = drifting_sequence(seed + 1, n=3, m=2, steps=20)
    return (
        first[:10]
        + [infeasible_problems(seed)[0][1]]
        + first[10:]
        + drifting_sequence(seed + 2, n=7, m=2, steps=5)
        + drifting_sequence(seed + 3, n=3, m=2, steps=5)
    )


# ---------------------------------------------------------------------------------------
# Paper-shaped problems (the rows of a planar arm's Jacobian)

#: the paper's link lengths (m), Section 4
PAPER_LINKS = np.array([0.40, 0.40, 0.25])


def _jacobian(q: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Planar arm, relative joint angles q (rad): end-effector Jacobian (2, n), metres."""
    th = np.cumsum(q)
    tip = np.vstack([-np.sin(th), np.cos(th)]) * lengths
    return np.cumsum(tip[:, ::-1], axis=1)[:, ::-1]


def _links(n: int) -> np.ndarray:
    return PAPER_LINKS if n == 3 else np.full(n, PAPER_LINKS.sum() / n)


def paper_qp(
    q: np.ndarray,
    lengths: np.ndarray,
    u0: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    G: np.ndarray,
    uhat: np.ndarray,
) -> StepQP:
    """The paper's per-step QP at arm pose ``q``: rows ``sum u_i V_ci = |V_d|`` and
    ``sum u_i V_ei = 0`` (Eqs 1-2), V_c / V_e the components of each joint's displacement
    along / across the desired direction, which is taken as ``J u0`` so that ``u0`` (inside
    the box) is feasible. Rows are divided by the arm's reach, so A is O(1).

    Parameters
    ----------
    q : array (n,)
        Relative joint angles, rad.
    lengths : array (n,)
        Link lengths, m.
    u0 : array (n,)
        A point inside the box that the rows are made to pass through (dimensionless).
    lb, ub, G, uhat : arrays (n,)
        Bounds, weights (> 0) and target of the problem.

    Returns
    -------
    StepQP
        The problem, m = 2 rows (dimensionless: divided by the reach in m).
    """
    J = _jacobian(q, lengths)
    v = J @ u0
    d = v / np.linalg.norm(v)
    across = np.array([-d[1], d[0]])
    reach = float(lengths.sum())
    A = np.vstack([d @ J, across @ J]) / reach
    b = np.array([float(np.linalg.norm(v)) / reach, 0.0])
    return StepQP(G=G, uhat=uhat, A=A, b=b, lb=lb, ub=ub)


def _weights(
    rng: np.random.Generator, n: int, lb: np.ndarray, ub: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """G log-uniform on [0.1, 10] (dexterity weights, the map is not given); with
    probability 1/2 one redundant joint j gets G_j in [1e-3, 1] (Eq 13's range) and
    uhat_j at one of its bounds (Section 2), the others uhat = 0."""
    G = np.exp(rng.uniform(np.log(0.1), np.log(10.0), n))
    uhat = np.zeros(n)
    if rng.random() < 0.5:
        j = int(rng.integers(n))
        G[j] = rng.uniform(1e-3, 1.0)
        uhat[j] = ub[j] if rng.random() < 0.5 else lb[j]
    return G, uhat


def paper_shaped(rng: np.random.Generator, n: int = 3) -> StepQP:
    """A random feasible QP of the paper's shape: n joints, m = 2 rows from a random pose
    of a planar n-link arm (the paper's links for n = 3; equal links of the same reach
    otherwise), bounds lb in [-2, -0.5], ub in [0.5, 2], weights as in ``_weights``.

    Parameters
    ----------
    rng : numpy.random.Generator
        The random source (advanced by the call).
    n : int
        Number of joints.

    Returns
    -------
    StepQP
        A feasible problem of shape (n, 2).
    """
    lengths = _links(n)
    while True:
        q = rng.uniform(-np.pi, np.pi, n)
        lb, ub = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
        u0 = lb + rng.uniform(0.2, 0.8, n) * (ub - lb)
        if np.linalg.norm(_jacobian(q, lengths) @ u0) > 1e-3 * lengths.sum():
            break
    G, uhat = _weights(rng, n, lb, ub)
    return paper_qp(q, lengths, u0, lb, ub, G, uhat)


def generic_qp(rng: np.random.Generator, n: int, m: int = 2) -> StepQP:
    """A generic feasible QP of the same size (the distribution of
    ``feasible_problems``' random ones): A normal, G uniform on [1e-3, 16], uhat normal
    (so bounds are often active), b = A u0 with u0 inside the box.

    Parameters
    ----------
    rng : numpy.random.Generator
        The random source (advanced by the call).
    n, m : int
        Variables and equality rows.

    Returns
    -------
    StepQP
        A feasible problem of shape (n, m).
    """
    lb, ub = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
    A = rng.normal(size=(m, n))
    b = A @ (lb + rng.uniform(0.2, 0.8, n) * (ub - lb))
    return StepQP(G=rng.uniform(1e-3, 16.0, n), uhat=rng.normal(size=n), A=A, b=b, lb=lb, ub=ub)


def generic_problems(n: int, count: int, seed: int, m: int = 2) -> list[StepQP]:
    """``count`` independent ``generic_qp`` problems, reproducible from ``seed``.

    Parameters
    ----------
    n, m : int
        Variables and equality rows.
    count : int
        Number of problems.
    seed : int
        Seed (combined with n and m, so each size has its own stream).

    Returns
    -------
    list of StepQP
        ``count`` feasible problems of shape (n, m).
    """
    rng = np.random.default_rng([seed, n, m, 1])
    return [generic_qp(rng, n, m) for _ in range(count)]


def paper_problems(n: int, count: int, seed: int) -> list[StepQP]:
    """``count`` independent ``paper_shaped`` problems, reproducible from ``seed``.

    Parameters
    ----------
    n : int
        Number of joints.
    count : int
        Number of problems.
    seed : int
        Seed (combined with n).

    Returns
    -------
    list of StepQP
        ``count`` feasible problems of shape (n, 2).
    """
    rng = np.random.default_rng([seed, n])
    return [paper_shaped(rng, n) for _ in range(count)]


def paper_sequence(n: int, steps: int, seed: int, drift: float = 0.01) -> list[StepQP]:
    """A slowly varying sequence like a control loop's: the pose, the feasible point and
    the log-weights wander by about ``drift`` per step; the redundant joint (and so
    uhat) is re-drawn every 25 steps.

    Parameters
    ----------
    n : int
        Number of joints.
    steps : int
        Steps simulated; degenerate poses are skipped, so the result may be shorter.
    seed : int
        Seed (combined with n).
    drift : float
        Change per step of the pose (rad), the feasible point's position in the box and
        the log-weights.

    Returns
    -------
    list of StepQP
        At most ``steps`` feasible problems of shape (n, 2).
    """
    rng = np.random.default_rng([seed, n, 7])
    lengths = _links(n)
    q = rng.uniform(-np.pi, np.pi, n)
    lb, ub = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
    t = rng.uniform(0.3, 0.7, n)
    out: list[StepQP] = []
    for k in range(steps):
        if k % 25 == 0:
            G, uhat = _weights(rng, n, lb, ub)
        q = q + drift * rng.normal(size=n)
        t = np.clip(t + drift * rng.normal(size=n), 0.2, 0.8)
        G = G * np.exp(drift * rng.normal(size=n))
        u0 = lb + t * (ub - lb)
        if np.linalg.norm(_jacobian(q, lengths) @ u0) <= 1e-3 * lengths.sum():
            continue  # degenerate pose: the desired direction is undefined; skip the step
        out.append(paper_qp(q, lengths, u0, lb, ub, G, uhat))
    return out
