"""``Solver.solve_batch``: the base's loop, and the projection network's compiled batch
(solvers/networks/projection_batch.py) against its own ``solve`` on the paper suite's
steps and a family's, cold and in lockstep (per-slot warm start)."""

from __future__ import annotations

import numpy as np
import pytest

import scenarios
import solvers
from solvers import Solver, StepQP
from solvers.batch import BatchSolutions
from solvers.solution import Status

NET = "projection-network"
PAPER = ("case_i", "case_i_free", "case_ii", "case_ii_free")


@pytest.fixture(scope="module")
def paper_qps() -> list[StepQP]:
    """Every step QP of the paper suite's four scenarios (the reference's closed loop)."""
    out: list[StepQP] = []
    for name in PAPER:
        out += scenarios.simulate(scenarios.load(name), solvers.make("reference")).qps
    return out


@pytest.fixture(scope="module")
def family_episodes() -> list[list[StepQP]]:
    """Four episodes of family ``scale`` at n = 7 (seeds 0-3), cut to a common length."""
    eps = [
        scenarios.simulate(scenarios.generate("scale", seed, n=7), solvers.make("reference")).qps
        for seed in range(4)
    ]
    steps = min(len(e) for e in eps)
    return [e[:steps] for e in eps]


def _same(batch: list, single: list, tol: float, where: str) -> None:
    assert len(batch) == len(single)
    for k, (a, b) in enumerate(zip(batch, single)):
        assert a.status is b.status, f"{where} {k}: batch {a.status} vs solve {b.status}"
        if b.u is None:
            assert a.u is None, f"{where} {k}: batch returned a vector on {a.status}"
        else:
            err = float(np.max(np.abs(a.u - b.u)))
            assert err <= tol, f"{where} {k}: |u_batch - u_solve| = {err:.2e} > {tol:g}"


def test_cold_batch_equals_cold_solve_on_every_paper_step(paper_qps):
    single = solvers.make(NET, "mid", warm_start=False)
    want = [single.solve(qp) for qp in paper_qps]
    net = solvers.make(NET, "mid")
    got = net.solve_batch(paper_qps)
    _same(got, want, net.tolerance, "paper step")
    assert sum(s.status is Status.OPTIMAL for s in got) == len(paper_qps)
    assert got[0].info["batch"]["size"] == len(paper_qps)
    # the claim check is the same as solve's: a tolerance nothing meets marks every
    # answer inaccurate, in the batch as in solve
    strict = solvers.make(NET, "mid", tol=1e-3)
    strict.tolerance = 1e-14
    assert all(s.status is Status.INACCURATE for s in strict.solve_batch(paper_qps[:8]))


@pytest.mark.parametrize("threads_min", [1, 10_000])  # numba's threads, the calling thread
def test_lockstep_batches_equal_one_warm_solver_per_episode(family_episodes, threads_min):
    net = solvers.make(NET, "mid", batch_threads_min=threads_min)
    per_episode = [solvers.make(NET, "mid") for _ in family_episodes]
    for t in range(len(family_episodes[0])):
        qps = [e[t] for e in family_episodes]
        got = net.solve_batch(qps)
        want = [s.solve(qp) for s, qp in zip(per_episode, qps)]
        _same(got, want, net.tolerance, f"step {t}, episode")
    if threads_min > len(family_episodes):
        assert got[0].info["batch"]["threads"] == 1


def test_a_failed_slot_says_so_and_restarts_cold(paper_qps):
    qp = paper_qps[10]
    # the rows ask for more than the box allows: infeasible
    bad = StepQP(qp.G, qp.uhat, qp.A, qp.A @ (qp.ub * 10.0), qp.lb, qp.ub)
    good = paper_qps[11]
    net = solvers.make(NET, "mid")
    first = net.solve_batch([good, bad])
    lone = solvers.make(NET, "mid").solve(bad)
    assert not lone.ok and first[1].status is lone.status and first[1].u is None
    assert first[0].ok
    # next call: slot 1 cold (as solve after a failure), slot 0 warm from its own answer
    second = net.solve_batch([paper_qps[12], paper_qps[12]])
    cold = solvers.make(NET, "mid", warm_start=False).solve(paper_qps[12])
    assert second[1].iterations == cold.iterations
    assert np.allclose(second[1].u, cold.u, atol=net.tolerance, rtol=0)
    assert second[0].ok


def test_mixed_shapes_and_rows_fall_back_to_the_loop(paper_qps, family_episodes):
    qps = [paper_qps[0], family_episodes[0][0], paper_qps[1]]
    got = solvers.make(NET, "mid").solve_batch(qps)
    loop = solvers.make(NET, "mid")
    _same(got, [loop.solve(q) for q in qps], 0.0, "mixed")
    assert all("batch" not in s.info for s in got)
    # the same record type as the compiled path; no (K, n) array of mixed n
    assert isinstance(got, BatchSolutions) and got.ok.all()
    with pytest.raises(ValueError, match=r"BatchSolutions.u: .*\[3, 7\]"):
        got.u
    qp = paper_qps[0]
    rows = StepQP(qp.G, qp.uhat, qp.A, qp.b, qp.lb, qp.ub, C=np.ones((1, qp.n)), d=[10.0])
    got = solvers.make(NET, "mid").solve_batch([rows, qp])
    assert got[0].ok and got[0].info["scheme"].startswith("primal-dual")


@pytest.mark.parametrize("name", ["reference", "osqp"])
def test_base_batch_is_the_plain_loop(paper_qps, name):
    qps = paper_qps[:20]
    got = solvers.make(name, "mid").solve_batch(qps)
    loop = solvers.make(name, "mid")
    _same(got, [loop.solve(q) for q in qps], 0.0, name)
    assert isinstance(got, BatchSolutions) and got.u.shape == (20, 3)


def test_batch_items_must_be_step_qps(paper_qps):
    for name in (NET, "reference"):
        with pytest.raises(TypeError, match="StepQP"):
            solvers.make(name).solve_batch([paper_qps[0], "qp"])  # type: ignore[list-item]
    assert len(solvers.make(NET).solve_batch([])) == 0


def test_run_batch_is_the_compiled_part_and_refuses_mixed_shapes(paper_qps, family_episodes):
    net = solvers.make(NET, "mid")
    run = net.run_batch(paper_qps[:5])
    want = solvers.make(NET, "mid").solve_batch(paper_qps[:5])
    assert run.u.shape == (5, 3) and run.lam.shape == (5, 2)
    assert np.array_equal(run.u, np.array([s.u for s in want]))
    assert np.array_equal(run.u, want.u)
    with pytest.raises(ValueError, match="run_batch: needs one or more problems of one shape"):
        net.run_batch([paper_qps[0], family_episodes[0][0]])


def _eager_equal(lazy: BatchSolutions, eager: list, tol: float, where: str) -> None:
    """The lazily built record against Solutions built eagerly by the loop: statuses,
    vectors, iterations, the claim decision and its marks, the duals; and its arrays
    against its own items."""
    _same(list(lazy), eager, tol, where)
    for k, (a, b) in enumerate(zip(lazy, eager)):
        assert a.iterations == b.iterations, f"{where} {k}"
        assert a.info.get("claimed_status") == b.info.get("claimed_status"), f"{where} {k}"
        if "claim_check" in b.info:
            assert a.info["claim_check"] == pytest.approx(b.info["claim_check"], rel=1e-6)
        assert a.info.get("reason") == b.info.get("reason"), f"{where} {k}"
        assert (a.duals is None) == (b.duals is None), f"{where} {k}"
        if b.duals is not None:
            assert np.allclose(a.duals.box, b.duals.box, atol=1e-6, rtol=1e-6)
    assert [s.status for s in lazy] == list(lazy.status)
    assert lazy.ok.tolist() == [s.ok for s in lazy]
    assert lazy.iterations.tolist() == [s.iterations for s in lazy]
    for k, s in enumerate(lazy):
        if s.u is None:
            assert np.isnan(lazy.u[k]).all(), f"{where} {k}"
        else:
            assert np.array_equal(lazy.u[k], s.u), f"{where} {k}"


@pytest.mark.parametrize("tol", [None, 1e-14])  # the profile's; one nothing meets
def test_lazy_record_equals_the_eager_loop_on_case_i(tol):
    qps = scenarios.simulate(scenarios.load("case_i"), solvers.make("reference")).qps
    net = solvers.make(NET, "mid", warm_start=False)
    loop = solvers.make(NET, "mid", warm_start=False)
    if tol is not None:
        net.tolerance = loop.tolerance = tol
    got = net.solve_batch(qps)
    assert isinstance(got, BatchSolutions)
    _eager_equal(got, list(Solver.solve_batch(loop, qps)), net.tolerance, "case_i step")
    want = Status.OPTIMAL if tol is None else Status.INACCURATE
    assert got.mask(want).all()


def test_lazy_record_equals_the_eager_loop_on_a_family_batch(family_episodes, paper_qps):
    net = solvers.make(NET, "mid")
    per_episode = [solvers.make(NET, "mid") for _ in family_episodes]
    records = []
    for t in range(3):
        qps = [e[t] for e in family_episodes]
        records.append((net.solve_batch(qps), [s.solve(q) for s, q in zip(per_episode, qps)]))
    # read only now: each record is its call's, not overwritten by the later calls'
    # warm start (written in place) nor by settings changed since
    net.cfg["max_steps"] = 3
    net.tolerance = 1e-14
    for t, (lazy, eager) in enumerate(records):
        _eager_equal(lazy, eager, net.tolerance, f"step {t}, episode")
    # a failed slot: no vector, a NaN row, the reason as solve gives it
    qp = paper_qps[10]
    bad = StepQP(qp.G, qp.uhat, qp.A, qp.A @ (qp.ub * 10.0), qp.lb, qp.ub)
    net = solvers.make(NET, "mid")
    out = net.solve_batch([paper_qps[11], bad])
    net.cfg["max_steps"] = 3
    lone = solvers.make(NET, "mid").solve(bad)
    assert out.ok.tolist() == [True, False] and np.isnan(out.u[1]).all()
    assert out[1].status is lone.status and out[1].info["reason"] == lone.info["reason"]


def test_the_first_answer_carries_the_compile_time_and_only_it(paper_qps):
    net = solvers.make(NET, "mid")
    out = net.solve_batch(paper_qps[:3])
    assert "jit_compile_time" in out[0].info
    assert "jit_compile_time" not in out[1].info
    assert "jit_compile_time" not in net.solve(paper_qps[0]).info


def test_stack_holds_each_problem_as_its_packed_row(family_episodes):
    from solvers.networks import projection_batch as B
    from solvers.problem import packed_slices

    qps = [e[2] for e in family_episodes]
    data = B.stack(qps).data
    assert data.shape == (len(qps), qps[0].packed.size) and data.flags.c_contiguous
    for name, sl in packed_slices(qps[0].n, qps[0].m).items():
        field = np.array([getattr(qp, name).reshape(-1) for qp in qps])
        assert np.array_equal(data[:, sl], field), name
