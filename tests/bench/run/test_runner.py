"""bench.run.runner with the fake scenario API: file schemas, crash / hang isolation, resume
rules."""

from __future__ import annotations

import json
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from bench.errors import RunError
from bench.plan.suites import Job
from bench.results import storage
from bench.run.runner import Runner, RunOptions
from tests.bench.fakes import FakeAPI, FakeScenario, registered

STEPS = 12


def make_runner(out, jobs, api=None, **opts):
    api = api or FakeAPI(steps=STEPS)
    names = sorted({j.scenario for j in jobs})
    scen = {n: api.load(n) for n in names}
    opts = {
        "repeats": 2,
        "warmup_steps": 3,
        "pass_budget": 0.0,
        "timeout": 30.0,
        "quiet": True,
        **opts,
    }
    return Runner(
        out, "custom", jobs, scen, RunOptions(**opts), api, argv=["test"], log=lambda m: None
    )


def jobs_for(solvers_, modes=("replay", "closed_loop"), scenario="fake_a", profile="mid"):
    return sorted(Job(scenario, m, profile, s) for s in solvers_ for m in modes)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    with registered():
        jobs = jobs_for(["fake-exact", "fake-wrong", "reference"])
        result = make_runner(out, jobs).run()
    return out, jobs, result


def test_every_job_done_once(finished_run):
    out, jobs, result = finished_run
    assert result.outcomes == {"done": len(jobs)} and not result.failed and not result.interrupted
    ledger = storage.read_table(out, "jobs")
    assert sorted(ledger["job_id"]) == sorted(j.job_id for j in jobs)
    assert ledger["timing"].all() and (ledger["message"] == "").all()
    assert set(ledger.loc[ledger["mode"] == "replay", "repeats"]) == {2}
    assert set(ledger.loc[ledger["mode"] == "closed_loop", "repeats"]) == {1}


def test_file_schemas(finished_run):
    out, jobs, _ = finished_run
    for name in ("jobs",):
        assert pq.read_table(out / f"{name}.parquet").schema.equals(storage.SCHEMAS[name])
    for name in ("steps", "problems", "runs"):
        folder = out / f"{name}.parquet"
        parts = [p for p in folder.iterdir() if not p.name.startswith(".")]
        assert parts, name
        for p in parts:
            assert pq.read_table(p).schema.equals(storage.SCHEMAS[name]), p
    traj = storage.read_table(out, "trajectories")
    assert list(traj.columns[:4]) == storage.TRAJECTORY_KEYS
    assert {"step", "q_0", "u_2", "path_error", "fallback", "status"} <= set(traj.columns)
    assert traj["status"].map(type).eq(str).all()  # enums stored as their text value
    meta = json.loads((out / "meta.json").read_text())
    for key in (
        "command",
        "started",
        "finished",
        "seeds",
        "git_commit",
        "git_dirty",
        "python",
        "platform",
        "cpu_model",
        "cpu_count",
        "blas",
        "packages",
        "constraints",
        "solvers",
        "profiles",
        "repeats",
        "scenarios",
        "timing_notes",
        "plan",
        "outcomes",
    ):
        assert key in meta, key
    assert meta["finished"] is not None and meta["outcomes"] == {"done": len(jobs)}
    assert meta["plan"]["jobs"] == [j.job_id for j in jobs]
    assert "fake-exact" in meta["solvers"] and meta["profiles"]["mid"] == 1e-6


def test_step_rows_and_errors(finished_run):
    out, _, _ = finished_run
    steps = storage.read_table(out, "steps")
    by = steps.groupby(["solver", "mode"]).size()
    assert by[("fake-exact", "replay")] == STEPS * 2 and by[("fake-exact", "closed_loop")] == STEPS
    exact = steps[steps.solver == "fake-exact"]
    assert exact["passed"].all() and (exact["err_u"] == 0).all()
    assert (exact["network_time"] == 0.5).all() and (exact["solve_time"] == 2e-6).all()
    assert (exact["raw_status"] == "converged").all()
    assert exact["info_times"].map(json.loads).eq({"compile_time": 3e-6}).all()
    wrong = steps[steps.solver == "fake-wrong"]
    assert (wrong["info_times"] == "{}").all() and (wrong["raw_status"] == "").all()
    assert not wrong["passed"].any()
    assert np.allclose(wrong["err_u"], 1e-3)
    assert sorted(steps.loc[steps["mode"] == "replay", "repeat"].unique()) == [0, 1]
    assert steps.loc[steps["mode"] == "closed_loop", "repeat"].eq(0).all()


def test_problems_and_runs(finished_run):
    out, _, _ = finished_run
    probs = storage.read_table(out, "problems")
    src = probs[(probs["source"] == "reference") & (probs["mode"] == "replay")]
    assert len(src) == STEPS and set(src["profile"]) == {"default"}
    assert (src["n"] == 3).all() and (src["m"] == 2).all() and src["A"].map(len).eq(6).all()
    assert (src["ref_status"] == "optimal").all() and src["u_ref"].map(len).eq(3).all()
    cl = probs[probs["mode"] == "closed_loop"]
    assert set(cl["source"]) == {"fake-exact", "fake-wrong", "reference"}
    runs = storage.read_table(out, "runs")
    assert len(runs) == 4  # the replay source + three closed loops
    assert (runs["steps"] == STEPS).all()
    # hand-computed from the fake trajectory: clearance_1 = 0.02 - 0.003 k < 0 for k >= 7
    assert (runs["collisions"] == STEPS - 7).all()
    assert np.allclose(runs["min_clearance"], 0.02 - 0.003 * (STEPS - 1))


def test_resume_of_a_finished_run_runs_nothing_and_rejects_another_plan(finished_run):
    out, jobs, _ = finished_run
    with registered():
        res = Runner(
            out,
            "custom",
            jobs,
            {"fake_a": FakeAPI().load("fake_a")},
            RunOptions(repeats=2, warmup_steps=3, pass_budget=0.0, quiet=True),
            FakeAPI(steps=STEPS),
            argv=["test"],
            resume=True,
            log=lambda m: None,
        ).run()
        assert res.skipped == len(jobs) and res.outcomes == {}
        with pytest.raises(RunError, match="repeats differs"):
            Runner(
                out,
                "custom",
                jobs,
                {"fake_a": FakeAPI().load("fake_a")},
                RunOptions(repeats=3, warmup_steps=3, pass_budget=0.0, quiet=True),
                FakeAPI(steps=STEPS),
                argv=["test"],
                resume=True,
                log=lambda m: None,
            ).run()
    assert len(storage.read_table(out, "jobs")) == len(jobs)
    meta = json.loads((out / "meta.json").read_text())
    assert len(meta["resumed"]) >= 1


def test_misbehaving_solvers_are_recorded_and_the_suite_goes_on(tmp_path):
    jobs = jobs_for(
        ["fake-exit", "fake-segfault", "fake-hang", "fake-badsettings"], modes=("replay",)
    )
    jobs += [Job("fake_b", "replay", "mid", "fake-exit")]  # a second job after a crash
    jobs += [Job(sc, "replay", "mid", "fake-exact") for sc in ("fake_a", "fake_b")]
    t0 = time.monotonic()
    with registered():
        result = make_runner(tmp_path, sorted(jobs), timeout=2.0).run()
    elapsed = time.monotonic() - t0
    ledger = storage.read_table(tmp_path, "jobs").set_index("job_id")
    row = lambda solver, sc="fake_a": ledger.loc[f"{sc}/{solver}/mid/replay"]  # noqa: E731
    for sc in ("fake_a", "fake_b"):
        assert row("fake-exit", sc)["outcome"] == "crashed"
        assert "exited with code 7" in row("fake-exit", sc)["message"]
    assert row("fake-segfault")["outcome"] == "crashed"
    assert "SIGSEGV" in row("fake-segfault")["message"]
    assert row("fake-hang")["outcome"] == "timed_out"
    assert "time limit of 2 s" in row("fake-hang")["message"]
    assert row("fake-badsettings")["outcome"] == "error"
    assert "unknown setting 'nope'" in row("fake-badsettings")["message"]
    assert row("fake-exact")["outcome"] == row("fake-exact", "fake_b")["outcome"] == "done"
    assert result.outcomes == {"crashed": 3, "timed_out": 1, "error": 1, "done": 2}
    # a solver's jobs share one worker; after a crash its next job gets a fresh one
    assert row("fake-exact")["worker_pid"] == row("fake-exact", "fake_b")["worker_pid"]
    assert row("fake-exit")["worker_pid"] != row("fake-exit", "fake_b")["worker_pid"]
    # failed jobs leave no rows behind; the ones that finished have all of theirs
    steps = storage.read_table(tmp_path, "steps")
    assert set(steps["solver"]) == {"fake-exact"} and len(steps) == 2 * STEPS * 2
    assert elapsed < 25  # the hang cost its time limit, not the suite


def test_parallel_jobs_are_marked_not_for_timing(tmp_path):
    jobs = jobs_for(["fake-exact", "reference"], modes=("replay",))
    with registered():
        result = make_runner(tmp_path, jobs, parallel=2).run()
    assert result.outcomes == {"done": 2}
    assert not storage.read_table(tmp_path, "jobs")["timing"].any()


def test_out_dir_rules(tmp_path):
    jobs = jobs_for(["reference"], modes=("replay",))
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(RunError, match="exists and is not empty"):
        make_runner(tmp_path / "full", jobs).run()
    with pytest.raises(RunError, match="has no meta.json"):
        Runner(tmp_path / "empty", "custom", jobs, {}, RunOptions(), FakeAPI(), resume=True).run()
    (tmp_path / "afile").write_text("")
    with pytest.raises(RunError, match="not writable"):
        make_runner(tmp_path / "afile" / "sub", jobs).run()


def test_resume_refuses_a_changed_scenario_file(tmp_path):
    src = tmp_path / "fake_a.toml"
    src.write_text("version 1")
    api = FakeAPI(steps=4)
    jobs = jobs_for(["reference"], modes=("replay",))

    def runner(resume):
        sc = {"fake_a": FakeScenario("fake_a", 4, source=str(src))}
        return Runner(
            tmp_path / "out",
            "custom",
            jobs,
            sc,
            RunOptions(repeats=1, quiet=True),
            api,
            argv=["test"],
            resume=resume,
            log=lambda m: None,
        )

    assert runner(False).run().outcomes == {"done": 1}
    assert runner(True).run().skipped == 1  # unchanged: fine
    src.write_text("version 2")
    with pytest.raises(RunError, match="scenario 'fake_a' changed"):
        runner(True).run()


class _SlowSourceAPI(FakeAPI):
    """The reference's closed loop (the replay source) of fake_b never ends."""

    def simulate(self, sc, solver):
        if sc.name == "fake_b" and solver.name == "reference":
            while True:
                time.sleep(3600)
        return super().simulate(sc, solver)


def test_a_replay_source_that_never_ends_costs_its_jobs_not_the_run(tmp_path):
    """Issue 10, class 6: the parent once built the source with no time limit."""
    jobs = jobs_for(["fake-exact"], scenario="fake_a") + jobs_for(["fake-exact"], scenario="fake_b")
    api = _SlowSourceAPI(steps=STEPS)
    with registered():
        t0 = time.monotonic()
        result = make_runner(tmp_path / "o", jobs, api=api, timeout=2.0).run()
    assert time.monotonic() - t0 < 30
    failed = {j for j, outcome, _ in result.failed if outcome == "timed_out"}
    assert failed == {j.job_id for j in jobs if j.scenario == "fake_b"}
    assert result.outcomes == {"done": 2, "timed_out": 2}
    assert all("replay source" in msg for _, _, msg in result.failed)
    assert not storage.has_part(tmp_path / "o", storage.PROBLEMS, storage.source_key("fake_b"))


def test_timing_protocol_in_meta_and_load_around_every_job(finished_run):
    out, jobs, _ = finished_run
    tp = json.loads((out / "meta.json").read_text())["timing_protocol"]
    assert {
        "order",
        "side_by_side",
        "timing",
        "blas_threads",
        "thread_pools",
        "numba_threading_layer",
        "omp_wait_policy",
        "kmp_blocktime",
        "load_at_start",
        "cpu_count",
    } <= set(tp)
    assert tp["order"] == "alone" and tp["side_by_side"] == 1 and tp["timing"] is True
    # what threadpoolctl reported inside a worker: every pool held to the limit of one
    assert tp["thread_pools"] and {p["num_threads"] for p in tp["thread_pools"]} == {1}
    ledger = storage.read_table(out, "jobs")
    for col in ("load_before", "load_after"):
        assert np.isfinite(ledger[col].to_numpy(dtype=float)).all() and (ledger[col] >= 0).all()


def test_interleaved_replay_jobs_keep_their_own_parts_and_rows(tmp_path):
    jobs = jobs_for(["fake-exact", "fake-wrong", "reference"])
    with registered():
        result = make_runner(tmp_path, jobs, interleave=True).run()
    assert result.outcomes == {"done": len(jobs)}
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["timing_protocol"]["order"] == "interleaved" and meta["plan"]["interleave"]
    assert any(n.startswith("--interleave") for n in meta["timing_notes"])
    ledger = storage.read_table(tmp_path, "jobs").set_index("job_id")
    replay = [j.job_id for j in jobs if j.mode == "replay"]
    assert ledger.loc[replay, "worker_pid"].nunique() == 1  # one worker ran the group
    assert set(ledger.loc[replay, "repeats"]) == {2}
    for job_id in replay:
        part = storage.read_part(tmp_path, "steps", job_id)
        assert len(part) == 2 * STEPS and part["solver"].nunique() == 1
    # resuming with another order is another plan
    with pytest.raises(RunError, match="interleave"):
        with registered():
            Runner(
                tmp_path,
                "custom",
                jobs,
                {"fake_a": FakeAPI(steps=STEPS).load("fake_a")},
                RunOptions(repeats=2, warmup_steps=3, pass_budget=0.0, quiet=True),
                FakeAPI(),
                argv=["test"],
                resume=True,
                log=lambda m: None,
            ).run()


def test_side_by_side_jobs_are_recorded_in_the_protocol(tmp_path):
    jobs = jobs_for(["fake-exact", "reference"], modes=("replay",))
    with registered():
        make_runner(tmp_path, jobs, parallel=2).run()
    tp = json.loads((tmp_path / "meta.json").read_text())["timing_protocol"]
    assert tp["side_by_side"] == 2 and tp["timing"] is False


def test_the_dask_runner_refuses_interleave(tmp_path):
    from bench.run.executors.dask import ClusterOptions, DaskExecutor

    with pytest.raises(RunError, match="--interleave"):
        Runner(
            tmp_path,
            "custom",
            [],
            {},
            RunOptions(interleave=True),
            FakeAPI(),
            executor=DaskExecutor(ClusterOptions(local_workers=1)),
        )


def test_a_solver_that_cannot_be_made_fails_alone_in_its_interleaved_group(tmp_path):
    jobs = jobs_for(["fake-exact", "fake-badsettings", "reference"], modes=("replay",))
    with registered():
        result = make_runner(tmp_path, jobs, interleave=True).run()
    assert result.outcomes == {"done": 2, "error": 1}
    ledger = storage.read_table(tmp_path, "jobs").set_index("job_id")
    bad = "fake_a/fake-badsettings/mid/replay"
    assert ledger.loc[bad, "outcome"] == "error"
    assert "unknown setting 'nope'" in ledger.loc[bad, "message"]
    assert not storage.has_part(tmp_path, "steps", bad)
    for job_id in ("fake_a/fake-exact/mid/replay", "fake_a/reference/mid/replay"):
        assert len(storage.read_part(tmp_path, "steps", job_id)) == 2 * STEPS


def test_a_resume_with_jobs_side_by_side_marks_the_protocol(tmp_path):
    jobs = jobs_for(["fake-exact", "reference"], modes=("replay",))
    with registered():
        make_runner(tmp_path, jobs[:1]).run()
        ledger = storage.Ledger(tmp_path)
        ledger.remove(jobs[0].job_id)  # as if killed before the job finished
        r = make_runner(tmp_path, jobs[:1], parallel=2)
        r.resume = True
        r.run()
    tp = json.loads((tmp_path / "meta.json").read_text())["timing_protocol"]
    assert tp["side_by_side"] == 2 and tp["timing"] is False
