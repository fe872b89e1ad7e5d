"""bench.run.executors.dask: the benchmark on a Dask LocalCluster behaves as the local runner.

Kept few (a LocalCluster start costs seconds): the option errors (no cluster), one run with
misbehaving fake solvers (a worker killed mid-job, a job past its time limit), and one
real quick suite on ``--cluster local:2`` whose client is SIGKILLed mid-run and resumed,
checked for exactly-once jobs and for accuracy rows identical to the local runner's.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from bench.arguments import parse_cluster
from bench.cli import main as cli
from bench.errors import RunError
from bench.plan.suites import Job
from bench.results import storage
from bench.run.executors.dask import ClusterOptions, DaskExecutor, check_workers
from bench.run.runner import Runner, RunOptions
from tests.bench.fakes import FakeAPI, FakeExact, FakeExit, FakeHang, SourceProbeAPI, registered

REPO = Path(__file__).resolve().parents[3]
KEYS = ["scenario", "solver", "profile", "mode", "step", "repeat"]
#: what a job computes (its answers and their checks), as opposed to how long it took
ACCURACY = ["status", "u", "err_u", "obj_gap", "eq_residual", "bound_violation", "passed"]


# ---------------------------------------------------------------- options, no cluster


@pytest.mark.parametrize("text", ["local:0", "local:", "remote:2", "2", "local:two"])
def test_cluster_option_rejects_anything_but_local_n(text):
    with pytest.raises(ValueError, match="local:N"):
        parse_cluster(text)


def test_cluster_option_gives_the_worker_count():
    assert parse_cluster("local:3") == 3


def test_unreachable_scheduler_is_one_line_error_within_the_timeout(tmp_path, capsys):
    out = tmp_path / "never"
    t0 = time.monotonic()
    rc = cli.main(
        ["run", "--suite", "quick", "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"]
        + ["--out", str(out)]
    )
    took = time.monotonic() - t0
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error: --scheduler tcp://127.0.0.1:9") and "\n" not in err
    assert took < 20, f"gave up after {took:.1f} s with a 1 s connect timeout"
    assert not out.exists()  # nothing written for a run that never started


@pytest.mark.parametrize(
    "extra",
    [
        ["--cluster", "local:2", "--jobs", "2"],
        ["--accuracy-only"],
        ["--cluster", "local:2"] + ["--scheduler", "tcp://127.0.0.1:9"],
    ],
)
def test_conflicting_options_are_usage_errors(tmp_path, capsys, extra):
    rc = cli.main(["run", "--suite", "quick", "--out", str(tmp_path / "x"), *extra])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("error:") and "\n" not in err


# ---------------------------------------------------------------- faults, in process


def test_worker_killed_mid_job_is_crashed_once_and_the_run_completes(tmp_path):
    api = FakeAPI(steps=8)
    jobs = sorted(
        Job("fake_a", "replay", "mid", s) for s in ("fake-exact", "fake-exit", "fake-hang")
    )
    # the limit also bounds the replay source on a fresh Dask worker, which loads the solver
    # plug-ins first (about 2.5 s on a loaded 2-core machine, twice that with another test
    # file beside it under pytest -n 2): 15 s keeps a 3x margin
    opts = RunOptions(repeats=2, warmup_steps=2, pass_budget=0.0, timeout=15.0, quiet=True)
    with registered(FakeExact, FakeExit, FakeHang):
        r = Runner(
            tmp_path,
            "custom",
            jobs,
            {"fake_a": api.load("fake_a")},
            opts,
            api,
            argv=["test"],
            log=lambda m: None,
            executor=DaskExecutor(ClusterOptions(local_workers=2)),
        )
        result = r.run()
    ledger = storage.read_table(tmp_path, "jobs").set_index("job_id")
    assert sorted(ledger.index) == sorted(j.job_id for j in jobs)  # each job once, none retried
    outcome = ledger["outcome"].to_dict()
    assert outcome == {
        "fake_a/fake-exact/mid/replay": "done",
        "fake_a/fake-exit/mid/replay": "crashed",  # os._exit in the worker process
        "fake_a/fake-hang/mid/replay": "timed_out",  # the watchdog, at the 15 s limit
    }, ledger[["outcome", "message"]]
    assert not result.interrupted and result.outcomes == {"done": 1, "crashed": 1, "timed_out": 1}
    assert "died" in ledger.loc["fake_a/fake-exit/mid/replay", "message"]
    assert ledger.loc["fake_a/fake-hang/mid/replay", "wall_time"] >= 2.0 - 0.5
    # local:2 is two workers on one host: accuracy only, host and worker of every job kept
    assert not ledger["timing"].any()
    assert (ledger["host"] != "").all() and ledger["worker"].str.startswith("tcp://").all()
    steps = storage.read_table(tmp_path, "steps")
    assert set(steps["solver"]) == {"fake-exact"}  # failed jobs leave no parts
    assert steps["passed"].all()
    cluster = json.loads((tmp_path / "meta.json").read_text())["cluster"]
    assert cluster["engine"] == "dask" and cluster["kind"] == "local:2"
    assert cluster["allowed_failures"] == 0 and cluster["timing"] is False
    (host,) = cluster["hosts"].values()
    assert host["cpu_count"] >= 1 and host["cpu_model"]


def test_replay_sources_are_tasks_on_the_workers_once_each_side_by_side(tmp_path):
    """Each scenario's source runs once, in a worker (not the client), two at a time on
    local:2; a source that raises or whose worker dies records its jobs unrun, as the
    local runner does, and the run completes."""
    names = ("fake_a", "fake_b", "fake_die", "fake_raise")
    # each worker loads the solver plug-ins before its first source starts: on a loaded
    # machine (or beside another test file under pytest -n 2) one finished that 1.1 s
    # after the other, and a 1 s source then ended before its twin began
    api = SourceProbeAPI(str(tmp_path / "sources.log"), names=names, steps=6, sleep=3.0)
    jobs = sorted(Job(n, m, "mid", "fake-exact") for n in names for m in ("replay", "closed_loop"))
    opts = RunOptions(repeats=1, warmup_steps=1, pass_budget=0.0, timeout=60.0, quiet=True)
    out = tmp_path / "run"
    with registered(FakeExact):
        result = Runner(
            out,
            "custom",
            jobs,
            {n: api.load(n) for n in names},
            opts,
            api,
            argv=["test"],
            log=lambda m: None,
            executor=DaskExecutor(ClusterOptions(local_workers=2)),
        ).run()
    ledger = storage.read_table(out, "jobs").set_index("job_id")
    assert sorted(ledger.index) == sorted(j.job_id for j in jobs)
    by_scenario = ledger.groupby("scenario")["outcome"].agg(set).to_dict()
    assert by_scenario == {
        "fake_a": {"done"},
        "fake_b": {"done"},
        "fake_die": {"crashed"},
        "fake_raise": {"error"},
    }, ledger[["outcome", "message"]]
    raised = ledger[ledger["scenario"] == "fake_raise"]["message"]
    assert raised.str.startswith("the replay source of 'fake_raise': RuntimeError").all()
    assert result.outcomes == {"done": 4, "crashed": 2, "error": 2}
    runs = [line.split() for line in (tmp_path / "sources.log").read_text().splitlines()]
    assert sorted(r[0] for r in runs) == ["fake_a", "fake_b"]  # once each, none in a job
    assert os.getpid() not in {int(r[1]) for r in runs}  # on the workers
    (a0, a1), (b0, b1) = (map(float, r[2:]) for r in sorted(runs))
    assert a0 < b1 and b0 < a1, "the two sources did not run side by side"
    for n in names:
        written = storage.has_part(out, storage.PROBLEMS, storage.source_key(n))
        assert written == (n in ("fake_a", "fake_b")), n
    steps = storage.read_table(out, "steps")
    assert len(steps) and steps["passed"].all()


# ---------------------------------------------------------------- the quick suite


def _ledger(out: Path) -> pd.DataFrame | None:
    try:
        return pq.read_table(out / "jobs.parquet").to_pandas()
    except (OSError, ValueError):
        return None


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    kids.append(int(d.name))
            except (OSError, ValueError, IndexError):
                pass
    return kids


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def quick_runs(tmp_path_factory):
    """The quick suite by the local runner, and on local:2 killed mid-run then resumed."""
    base = tmp_path_factory.mktemp("quick")
    local, dask_out = base / "local", base / "dask"
    args = ["run", "--suite", "quick", "--quiet"]
    assert cli.main([*args, "--out", str(local)]) == 0
    proc = subprocess.Popen(
        [sys.executable, "-m", "bench", *args, "--cluster", "local:2", "--out", str(dask_out)],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        ledger = _ledger(dask_out)
        if ledger is not None and len(ledger) >= 1:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"run ended before it could be killed: {proc.communicate()}"
    workers = _children(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    before = _ledger(dask_out)
    rc = cli.main([*args, "--cluster", "local:2", "--resume", "--out", str(dask_out)])
    return local, dask_out, before, workers, rc


def test_killed_client_resumed_runs_every_job_exactly_once(quick_runs):
    _, out, before, workers, rc = quick_runs
    assert rc == 0
    planned = json.loads((out / "meta.json").read_text())["plan"]["jobs"]
    assert 1 <= len(before) < len(planned), "the kill must land mid-suite"
    after = _ledger(out)
    assert sorted(after["job_id"]) == sorted(planned) and after["job_id"].is_unique
    assert (after["outcome"] == "done").all(), after[["job_id", "outcome", "message"]]
    kept = after.set_index("job_id").loc[before["job_id"]]
    assert list(kept["finished"]) == list(before["finished"])  # finished jobs not redone
    steps = storage.read_table(out, "steps")
    assert not steps.duplicated(KEYS).any()
    # the killed client's LocalCluster workers did not outlive it
    deadline = time.monotonic() + 30
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert workers and not any(_alive(p) for p in workers)


def test_local_cluster_gives_the_local_runners_accuracy_rows(quick_runs):
    local, out, *_ = quick_runs
    a = storage.read_table(local, "steps").sort_values(KEYS).reset_index(drop=True)
    b = storage.read_table(out, "steps").sort_values(KEYS).reset_index(drop=True)
    assert len(a) > 0 and a[KEYS].equals(b[KEYS])
    for col in ACCURACY:
        if col == "u":
            assert all(np.array_equal(x, y) for x, y in zip(a[col], b[col])), col
        else:
            assert a[col].equals(b[col]), col
    ledger = storage.read_table(out, "jobs")
    assert not ledger["timing"].any()  # two workers on one host: accuracy only


def _same(x: object, y: object) -> bool:
    """Equal values (arrays element-wise, NaN equal to NaN; None only to None)."""
    if x is None or y is None:
        return x is y
    if x is pd.NA or y is pd.NA:  # a nullable column's missing value
        return x is y
    if isinstance(x, (np.ndarray, list)) or isinstance(y, (np.ndarray, list)):
        xa, ya = np.asarray(x), np.asarray(y)
        return xa.shape == ya.shape and bool(np.array_equal(xa, ya, equal_nan=xa.dtype.kind == "f"))
    if isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y):
        return True
    return bool(x == y)


def test_local_cluster_writes_the_local_runners_replay_sources(quick_runs):
    """The sources, computed on the workers, are written as the local runner writes them:
    the same parts, the same QPs and reference answers, the same trajectories (but the
    reference's own times)."""
    local, out, *_ = quick_runs
    names = sorted(storage.read_table(local, "jobs")["scenario"].unique())
    assert names
    for name in names:
        key = storage.source_key(name)
        for table in (storage.PROBLEMS, storage.RUNS, storage.TRAJECTORIES):
            a, b = storage.read_part(local, table, key), storage.read_part(out, table, key)
            assert list(a.columns) == list(b.columns) and len(a) == len(b) > 0, (name, table)
            for col in (c for c in a.columns if not c.endswith("_time")):
                assert all(map(_same, a[col], b[col])), (name, table, col)


# ---------------------------------------------------------------- recipe 1: dask scheduler/worker


def _dask_cli(*args: str, log: Path) -> subprocess.Popen:
    dask = Path(sys.executable).parent / "dask"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    }
    return subprocess.Popen(
        [str(dask), *args], cwd=REPO, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT
    )


def test_recipe_one_scheduler_a_timing_worker_and_an_accuracy_worker(tmp_path):
    """docs/DISTRIBUTED.md recipe 1 as written: ``dask scheduler``, ``dask worker ADDRESS
    --nthreads 1 --resources timing=1`` and a worker without the resource: a timing run
    uses the timing worker only."""
    sched_file = tmp_path / "scheduler.json"
    procs = [
        _dask_cli(
            "scheduler",
            "--port",
            "0",
            "--no-dashboard",
            "--scheduler-file",
            str(sched_file),
            log=tmp_path / "scheduler.log",
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        for name, extra in (("timing", ["--resources", "timing=1"]), ("accuracy", [])):
            procs.append(
                _dask_cli(
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    name,
                    *extra,
                    log=tmp_path / f"{name}.log",
                )
            )
        api = FakeAPI(steps=6)
        jobs = [Job("fake_a", "replay", "mid", s) for s in ("fake-exact", "reference")]
        opts = RunOptions(repeats=1, warmup_steps=1, pass_budget=0.0, timeout=30.0, quiet=True)
        with registered(FakeExact):
            result = Runner(
                tmp_path / "run",
                "custom",
                jobs,
                {"fake_a": api.load("fake_a")},
                opts,
                api,
                argv=["test"],
                log=lambda m: None,
                executor=DaskExecutor(ClusterOptions(scheduler=address, connect_timeout=60.0)),
            ).run()
        assert result.outcomes == {"done": 2}, result.failed
        ledger = storage.read_table(tmp_path / "run", "jobs")
        cluster = json.loads((tmp_path / "run" / "meta.json").read_text())["cluster"]
        assert cluster["kind"] == "scheduler" and cluster["scheduler"] == address
        seen = {a: w for h in cluster["hosts"].values() for a, w in h["workers_seen"].items()}
        timing_workers = {a for a, w in seen.items() if w["timing"] >= 1}
        assert ledger["timing"].all() and set(ledger["worker"]) <= timing_workers
        assert len(timing_workers) == 1 and set(cluster["hosts"]) == set(ledger["host"])
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def _worker(host: str, nthreads: int = 1, timing: int = 0) -> dict:
    return {"host": host, "nthreads": nthreads, "resources": {"timing": timing} if timing else {}}


def test_a_timing_run_refuses_two_timing_workers_on_one_host():
    workers = {"a1": _worker("10.0.0.1", timing=1), "a2": _worker("10.0.0.1", timing=1)}
    with pytest.raises(RunError, match="timing jobs must run one at a time per host"):
        check_workers(workers, timing=True)
    check_workers(workers, timing=False)  # accuracy-only: side by side is the point
    check_workers({**workers, "a2": _worker("10.0.0.2", timing=1)}, timing=True)  # two hosts
    check_workers({**workers, "a2": _worker("10.0.0.1")}, timing=True)  # one holds it


def test_a_worker_with_several_threads_is_refused():
    with pytest.raises(RunError, match="--nthreads 1"):
        check_workers({"a": _worker("h", nthreads=2)}, timing=False)
