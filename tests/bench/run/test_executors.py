"""bench.run.executors: what the runner hands its executor, and both executors' files alike.

The runner keeps the plan's books (folder, meta.json, ledger, resume) and gives an
executor only ``Pending`` work and a ``record`` to call; a fake executor that runs
everything in this process shows the contract, and the local and Dask executors must
write the same part files from the same tiny plan.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from bench.plan.suites import Job
from bench.results import storage
from bench.run import worker
from bench.run.executors import HOST, Pending, Record, RunContext
from bench.run.executors.dask import ClusterOptions, DaskExecutor
from bench.run.executors.local import LocalExecutor
from bench.run.runner import Runner, RunOptions
from bench.run.sources import source_frames, stored_sequence, write_source
from tests.bench.fakes import FakeAPI, FakeExact, registered

STEPS = 4
TABLES = (storage.STEPS, storage.PROBLEMS, storage.TRAJECTORIES, storage.RUNS)


class InProcess:
    """An executor that runs every source and job here, in order, and keeps what it was
    given; ``stop_after`` jobs recorded, it raises KeyboardInterrupt (a Ctrl-C)."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.stop_after = stop_after
        self.ctx: RunContext | None = None
        self.given: list[Pending] = []
        self.calls: list[str] = []
        self.meta = {"engine": "in-process"}

    def bind(self, ctx: RunContext) -> None:
        self.ctx = ctx

    def open(self) -> None:
        self.calls.append("open")

    def close(self) -> None:
        self.calls.append("close")

    def timing(self) -> bool:
        return True

    def side_by_side(self) -> int:
        return 1

    def timing_notes(self) -> list[str]:
        return ["in-process: the test's own executor"]

    def cluster_meta(self) -> dict:
        return self.meta

    def settle(self) -> None:
        self.calls.append("settle")
        self.meta["settled"] = True

    def abort(self) -> None:
        self.calls.append("abort")

    def execute(self, pending: Pending, record: Record) -> None:
        ctx = self.ctx
        assert ctx is not None
        self.given.append(Pending(list(pending.jobs), list(pending.sources)))
        for name in pending.sources:
            frames = source_frames(ctx.api, name, ctx.scenarios[name])
            write_source(ctx.out, name, frames)
            ctx.sequences[name] = stored_sequence(frames)
        for n, job in enumerate(pending.jobs):
            if self.stop_after is not None and n == self.stop_after:
                raise KeyboardInterrupt
            t0 = time.perf_counter()
            res = worker.run_job(
                job,
                ctx.api,
                ctx.scenarios[job.scenario],
                ctx.sequences[job.scenario],
                ctx.settings,
            )
            record(job, "done", "", time.perf_counter() - t0, res, os.getpid(), HOST, "here")


def _runner(out: Path, jobs: list[Job], executor, resume: bool = False) -> Runner:
    api = FakeAPI(steps=STEPS)
    opts = RunOptions(repeats=1, warmup_steps=1, pass_budget=0.0, timeout=60.0, quiet=True)
    scen = {n: api.load(n) for n in sorted({j.scenario for j in jobs})}
    return Runner(
        out,
        "custom",
        jobs,
        scen,
        opts,
        api,
        argv=["test"],
        resume=resume,
        log=lambda m: None,
        executor=executor,
    )


JOBS = sorted(
    Job(sc, mode, "mid", s)
    for sc in ("fake_a", "fake_b")
    for mode in ("replay", "closed_loop")
    for s in ("fake-exact", "reference")
)


def test_the_executor_gets_the_jobs_without_a_ledger_row_and_the_sources_not_stored(tmp_path):
    first, second = InProcess(stop_after=3), InProcess()
    with registered(FakeExact):
        cut = _runner(tmp_path, JOBS, first).run()
        assert cut.interrupted and cut.outcomes == {"done": 3}
        done = _runner(tmp_path, JOBS, second, resume=True).run()
    # a fresh run: every job in planned order, every scenario's source to make
    assert [p.jobs for p in first.given] == [JOBS]
    assert [p.sources for p in first.given] == [["fake_a", "fake_b"]]
    assert first.calls == ["open", "abort", "settle", "close"]
    # the resume: the three recorded jobs are not given again, the stored sources are read
    # back for the executor (none to make)
    assert [p.jobs for p in second.given] == [JOBS[3:]] and second.given[0].sources == []
    assert second.ctx is not None and set(second.ctx.sequences) == {"fake_a", "fake_b"}
    assert not done.interrupted and done.skipped == 3 and done.outcomes == {"done": 5}
    ledger = storage.read_table(tmp_path, "jobs")
    assert sorted(ledger["job_id"]) == sorted(j.job_id for j in JOBS)
    assert set(ledger["worker"]) == {"here"}
    meta = pd.read_json(tmp_path / "meta.json", typ="series")
    assert meta["cluster"] == {"engine": "in-process", "settled": True}
    assert meta["timing_notes"] == ["in-process: the test's own executor"]


def _parts(out: Path) -> dict[tuple[str, str], pd.DataFrame]:
    """Every part file of ``out`` by (table, file name), without the columns that hold how
    long something took or when (they differ from run to run)."""
    parts = {}
    for table in TABLES:
        for p in sorted((out / f"{table}.parquet").iterdir()):
            if p.name.startswith("."):
                continue
            t = pq.read_table(p)
            # the trajectories table has one column per joint: no fixed schema
            assert table == storage.TRAJECTORIES or t.schema.equals(storage.SCHEMAS[table]), p
            frame = t.to_pandas()
            timed = [c for c in frame.columns if "time" in c or c.startswith("load_")]
            parts[(table, p.name)] = frame.drop(columns=timed)
    return parts


def _same_parts(a: Path, b: Path) -> None:
    pa, pb = _parts(a), _parts(b)
    assert {table for table, _ in pa} == set(TABLES)  # every table has parts to compare
    assert sorted(pa) == sorted(pb)
    for key in pa:
        pd.testing.assert_frame_equal(pa[key], pb[key], obj=str(key))


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    with registered(FakeExact):
        result = _runner(out, JOBS, LocalExecutor()).run()
    assert result.outcomes == {"done": len(JOBS)}, result.failed
    return out


def test_the_fake_executor_writes_the_local_executors_parts(local_run, tmp_path):
    with registered(FakeExact):
        _runner(tmp_path, JOBS, InProcess()).run()
    _same_parts(local_run, tmp_path)


def test_the_dask_executor_writes_the_local_executors_parts(local_run, tmp_path):
    with registered(FakeExact):
        result = _runner(tmp_path, JOBS, DaskExecutor(ClusterOptions(local_workers=1))).run()
    assert result.outcomes == {"done": len(JOBS)}, result.failed
    _same_parts(local_run, tmp_path)
