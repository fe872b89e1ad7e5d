"""Folder faults (issue 10, class 3) and the one-writer lock (class 5).

A small finished run with the fake API; each test copies it, injects one fault, and
checks that ``verify`` names it, that the reader (report / compare) refuses the folder,
and that ``--resume`` redoes exactly the damaged job.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bench import results_folder, storage
from bench.errors import ReportError, RunError
from bench.lock import FolderLock
from bench.results import read_results
from bench.suites import Job

from .fakes import registered
from .test_runner import jobs_for, make_runner

REPO = Path(__file__).resolve().parents[2]
JOB = Job("fake_a", "replay", "mid", "fake-exact").job_id
SOURCE = storage.source_key("fake_a")


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "run"
    with registered():
        make_runner(out, jobs_for(["fake-exact", "reference"])).run()
    return out


@pytest.fixture
def run_copy(whole_run, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(whole_run, out)
    return out


def test_a_whole_folder_verifies_and_records_row_counts(whole_run):
    assert results_folder.verify(whole_run) == []
    ledger = storage.Ledger(whole_run)
    row = next(r for r in ledger.rows if r["job_id"] == JOB)
    assert '"steps": ' in row["parts"]


def _delete(path: Path) -> None:
    path.unlink()


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _garbage(path: Path) -> None:
    path.write_bytes(b"not a parquet file at all" * 10)


def _fewer_rows(path: Path) -> None:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    pq.write_table(table.slice(0, table.num_rows - 1), path)


FAULTS = {"deleted": _delete, "truncated": _truncate, "garbage": _garbage, "short": _fewer_rows}


@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_a_damaged_part_is_named_refused_and_redone(run_copy, fault):
    path = storage.part_path(run_copy, storage.STEPS, JOB)
    FAULTS[fault](path)
    damage = results_folder.verify(run_copy)
    assert [d.key for d in damage] == [JOB] and damage[0].table == storage.STEPS
    with pytest.raises(ReportError, match="fake-exact"):
        read_results(run_copy)
    with registered():
        r = make_runner(run_copy, jobs_for(["fake-exact", "reference"]))
        r.resume = True
        result = r.run()
    assert result.outcomes == {"done": 1}  # exactly the damaged job ran again
    assert results_folder.verify(run_copy) == []
    read_results(run_copy)


def test_a_deleted_table_folder_is_named(run_copy):
    shutil.rmtree(run_copy / "runs.parquet")
    damage = results_folder.verify(run_copy)
    assert damage and {d.table for d in damage} == {storage.RUNS}
    with pytest.raises(ReportError, match="runs part missing"):
        read_results(run_copy)


def test_a_deleted_replay_source_is_named_and_rebuilt(run_copy):
    storage.part_path(run_copy, storage.PROBLEMS, SOURCE).unlink()
    damage = results_folder.verify(run_copy)
    assert [(d.key, d.source) for d in damage] == [(SOURCE, True)]
    with registered():
        r = make_runner(run_copy, jobs_for(["fake-exact", "reference"]))
        r.resume = True
        r.run()
    assert results_folder.verify(run_copy) == []


def test_a_garbage_ledger_is_one_line_error(run_copy):
    (run_copy / "jobs.parquet").write_bytes(b"\x00garbage")
    with pytest.raises(ReportError, match="unreadable ledger"):
        read_results(run_copy)
    with registered():
        r = make_runner(run_copy, jobs_for(["fake-exact", "reference"]))
        r.resume = True
        with pytest.raises(RunError, match="unreadable ledger"):
            r.run()


def test_a_part_outside_the_ledger_is_never_read(run_copy):
    stray = "fake_a/fake-stray/mid/replay"
    df = storage.read_part(run_copy, storage.STEPS, JOB).assign(solver="fake-stray")
    storage.write_part(run_copy, storage.STEPS, stray, df)
    res = read_results(run_copy)
    assert "fake-stray" not in set(res.steps["solver"])


# ---------------------------------------------------------------- the lock

_HOLD = (
    "import sys, time; from bench.lock import FolderLock; "
    "l = FolderLock(sys.argv[1]); l.acquire(); print('locked', flush=True); time.sleep(60)"
)


def _holder(out: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-c", _HOLD, str(out)],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
    return proc


def test_a_second_writer_is_refused_and_a_killed_holder_frees_the_folder(tmp_path):
    out = tmp_path / "locked"
    proc = _holder(out)
    try:
        with pytest.raises(RunError, match=rf"another `bench run` \(pid {proc.pid}\)"):
            FolderLock(out).acquire()
        with registered():
            with pytest.raises(RunError, match="another `bench run`"):
                make_runner(out, jobs_for(["fake-exact"])).run()
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    with FolderLock(out):  # released by the kernel when its holder died
        pass


def test_two_cli_runs_into_one_folder_only_one_writes(tmp_path):
    """Two real `bench run` started together: one runs, the other is refused (exit 2)."""
    out = tmp_path / "race"
    tiny = tmp_path / "tiny.toml"  # 20 steps: the race, not the run, is under test
    tiny.write_text('base = "case_i"\n[path]\nduration_s = 1.0\n')
    cmd = [
        sys.executable, "-m", "bench", "run", "--scenario", str(tiny), "--solver", "osqp",
        "--mode", "replay", "--profile", "mid", "--repeats", "1", "--out", str(out), "--quiet",
    ]  # fmt: skip
    procs = [
        subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = [p.communicate(timeout=300) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 2], results
    refused = next(err for p, (_, err) in zip(procs, results) if p.returncode == 2)
    assert refused.strip().count("\n") == 0 and "error:" in refused
    assert "another `bench run`" in refused or "not empty" in refused
    ledger = storage.Ledger(out)
    assert len(ledger.rows) == 1 and results_folder.verify(out) == []
