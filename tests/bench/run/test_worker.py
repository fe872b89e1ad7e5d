"""bench.run.worker in-process: the timing protocol (warm-up, resets, passes) and step rows."""

from __future__ import annotations

import dataclasses
import gc

import solvers
from bench.plan.suites import Job
from bench.run import worker
from solvers import Solution, Solver, Status
from tests.bench.fakes import FakeAPI, registered


class Counting(Solver):
    """Counts solves and resets, and records whether the collector ran during solves."""

    name = "counting"
    log: list = []

    def _reset(self) -> None:
        Counting.log.append("reset")

    def _solve(self, qp):
        Counting.log.append("solve-gc-off" if not gc.isenabled() else "solve-gc-on")
        return Solution(
            Status.OPTIMAL, u=solvers.solve(qp, "reference").u, solve_time=1e-6, setup_time=0.0
        )


def _sequence(n=6):
    api = FakeAPI(steps=n)
    tr = api.simulate(api.load("fake_a"), solvers.make("reference"))
    return worker.QPSequence(tr.qps, tr.solutions)


def test_replay_protocol_warmup_then_reset_before_each_timed_pass():
    seq = _sequence(6)
    Counting.log = []
    with registered(Counting):
        res = worker.run_replay(
            Job("fake_a", "replay", "mid", "counting"),
            seq,
            worker.JobSettings(repeats=3, warmup_steps=2, pass_budget=0),
        )
    log = Counting.log
    # made (reset in __init__), 2 untimed warm-up solves with gc on, reset,
    # then 3 x (reset + 6 solves, gc off)
    assert log[:4] == ["reset", "solve-gc-on", "solve-gc-on", "reset"]
    timed = log[4:]
    assert timed == (["reset"] + ["solve-gc-off"] * 6) * 3
    assert gc.isenabled()
    assert res.repeats == 3 and res.info["warmup_steps"] == 2
    assert len(res.steps) == 18 and res.steps["passed"].all()


def test_warmup_is_a_prefix_by_default_and_the_whole_sequence_on_request():
    seq = _sequence(14)
    for warm, expected in ((None, 10), (-1, 14), (0, 0)):
        Counting.log = []
        kw = {} if warm is None else {"warmup_steps": warm}
        with registered(Counting):
            res = worker.run_replay(
                Job("fake_a", "replay", "mid", "counting"), seq, worker.JobSettings(repeats=1, **kw)
            )
        assert Counting.log[: expected + 2] == ["reset"] + ["solve-gc-on"] * expected + ["reset"]
        assert res.info["warmup_steps"] == expected


def test_pass_budget_stops_new_passes_but_always_runs_one():
    seq = _sequence(3)
    with registered(Counting):
        job = Job("fake_a", "replay", "mid", "counting")
        tight = worker.run_replay(job, seq, worker.JobSettings(repeats=5, pass_budget=1e-9))
        unlimited = worker.run_replay(job, seq, worker.JobSettings(repeats=5, pass_budget=0))
        roomy = worker.run_replay(job, seq, worker.JobSettings(repeats=4, pass_budget=60.0))
    assert tight.repeats == 1 and sorted(tight.steps["repeat"].unique()) == [0]
    assert unlimited.repeats == 5 and len(unlimited.steps) == 15
    assert roomy.repeats == 4


def test_closed_loop_records_its_own_problems_with_reference_answers():
    api = FakeAPI(steps=5)
    sc = api.load("fake_b")
    seq = _sequence(5)
    with registered():
        res = worker.run_closed_loop(
            Job("fake_b", "closed_loop", "mid", "fake-wrong"),
            api,
            sc,
            seq,
            worker.JobSettings(warmup_steps=1),
        )
    assert len(res.problems) == 5 and set(res.problems["source"]) == {"fake-wrong"}
    assert (res.problems["ref_status"] == "optimal").all()
    assert len(res.trajectories) == 5 and res.runs["steps"].iloc[0] == 5
    # the fake-wrong answers drove the loop, so its QPs differ from the reference's replay sequence
    assert res.problems["A"].iloc[-1] != list(seq.qps[-1].A.ravel())
    assert not res.steps["passed"].any()


class _Logged(Solver):
    """Right answers; appends (its name, the step's u_hat[0]) to a log shared by all."""

    log: list = []

    def _solve(self, qp):
        _Logged.log.append((self.name, float(qp.uhat[0]), gc.isenabled()))
        return Solution(Status.OPTIMAL, u=solvers.solve(qp, "reference").u, solve_time=1e-6)


class LoggedA(_Logged):
    name = "logged-a"


class LoggedB(_Logged):
    name = "logged-b"


def test_interleaved_replay_solves_step_k_by_every_solver_before_step_k_plus_1():
    api = FakeAPI(steps=5)
    tr = api.simulate(api.load("fake_a"), solvers.make("reference"))
    # distinct steps, told apart by u_hat[0] in the log
    qps = [dataclasses.replace(qp, uhat=qp.uhat + k) for k, qp in enumerate(tr.qps)]
    seq = worker.QPSequence(qps, [solvers.solve(qp, "reference") for qp in qps])
    jobs = [Job("fake_a", "replay", "mid", s) for s in ("logged-a", "logged-b")]
    _Logged.log = []
    with registered(LoggedA, LoggedB):
        out = worker.run_interleaved(
            jobs, seq, worker.JobSettings(repeats=2, warmup_steps=1, pass_budget=0)
        )
    timed = [(name, step) for name, step, gc_on in _Logged.log if not gc_on]
    steps = [float(qp.uhat[0]) for qp in qps]
    per_pass = [
        pair
        for k, s in enumerate(steps)
        for pair in (
            [("logged-a", s), ("logged-b", s)] if k % 2 == 0 else [("logged-b", s), ("logged-a", s)]
        )
    ]
    assert timed == per_pass * 2  # both passes; the order within a step rotates
    assert [r.steps["solver"].unique().tolist() for r in out] == [["logged-a"], ["logged-b"]]
    for r in out:
        assert r.repeats == 2 and len(r.steps) == 2 * len(qps) and r.steps["passed"].all()
        assert r.info["interleaved"] == [j.job_id for j in jobs]
        assert r.info["load_before"] >= 0 and r.info["load_after"] >= 0
