"""Folder faults (issue 10, class 3) and the one-writer lock (class 5).

A small finished run with the fake API; each test copies it, injects one fault, and
checks that ``verify`` names it, that the reader (report / compare) refuses the folder,
and that ``--resume`` redoes exactly the damaged job.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from bench.results import folder as results_folder, storage
from bench.errors import ReportError, RunError
from bench.run.lock import FolderLock
from bench.results.reader import read_results
from bench.plan.suites import Job

from tests.bench.fakes import registered
from tests.bench.run.test_runner import jobs_for, make_runner

REPO = Path(__file__).resolve().parents[3]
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
    "import sys, time; from bench.run.lock import FolderLock; "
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


# ---------------------------------------------------------------- identity, ledger rows, meta

OTHER = Job("fake_a", "replay", "mid", "reference").job_id


def _resume(out: Path):
    with registered():
        r = make_runner(out, jobs_for(["fake-exact", "reference"]))
        r.resume = True
        return r.run()


def test_a_part_replaced_by_another_jobs_part_is_named_and_redone(run_copy):
    """Same row count, other job: only the key stored inside the part tells them apart."""
    mine = storage.part_path(run_copy, storage.STEPS, JOB)
    theirs = storage.part_path(run_copy, storage.STEPS, OTHER)
    shutil.copyfile(theirs, mine)
    damage = results_folder.verify(run_copy)
    assert [(d.key, d.table) for d in damage] == [(JOB, storage.STEPS)]
    assert OTHER in damage[0].what
    with pytest.raises(ReportError, match="fake-exact"):
        read_results(run_copy)
    with pytest.raises(storage.StorageError, match="not of"):
        storage.read_table(run_copy, storage.STEPS, keys=[JOB])
    assert _resume(run_copy).outcomes == {"done": 1}
    assert results_folder.verify(run_copy) == []


def _set_ledger(out: Path, change) -> None:
    import pandas as pd

    df = pd.read_parquet(out / "jobs.parquet")
    storage.write_atomic(storage.to_table(storage.JOBS, change(df)), out / "jobs.parquet")


def test_a_done_row_that_lists_no_parts_is_not_done(run_copy):
    def no_parts(df):
        df.loc[df["job_id"] == JOB, "parts"] = "{}"
        return df

    _set_ledger(run_copy, no_parts)
    storage.part_path(run_copy, storage.STEPS, JOB).unlink()
    damage = results_folder.verify(run_copy)
    assert damage and {d.key for d in damage} == {JOB}
    with pytest.raises(ReportError, match="lists no parts"):
        read_results(run_copy)
    assert _resume(run_copy).outcomes == {"done": 1}
    assert results_folder.verify(run_copy) == []


def test_a_duplicated_ledger_row_is_named_and_redone(run_copy):
    import pandas as pd

    _set_ledger(run_copy, lambda df: pd.concat([df, df[df["job_id"] == JOB]]))
    with pytest.raises(ReportError, match=r"held 2 times in jobs\.parquet"):
        read_results(run_copy)
    assert _resume(run_copy).outcomes == {"done": 1}
    assert results_folder.verify(run_copy) == []
    assert list(storage.read_table(run_copy, storage.JOBS)["job_id"]).count(JOB) == 1


def test_results_files_have_the_mode_of_normal_files(whole_run):
    umask = os.umask(0o022)
    os.umask(umask)
    want = 0o666 & ~umask
    for path in (
        whole_run / "jobs.parquet",
        whole_run / "meta.json",
        storage.part_path(whole_run, storage.STEPS, JOB),
    ):
        assert path.stat().st_mode & 0o777 == want, path


def _edit_meta(out: Path, change) -> None:
    import json

    path = out / "meta.json"
    path.write_text(json.dumps(change(json.loads(path.read_text()))))


@pytest.mark.parametrize(
    "change, named",
    [
        (lambda m: [m], "a JSON list"),
        (
            lambda m: {**m, "scenarios": ["fake_a"]},
            re.escape('scenarios must be a JSON object, not ["fake_a"]'),
        ),
        (lambda m: {**m, "cpu_count": "8"}, 'cpu_count must be an integer, not "8"'),
        (lambda m: {**m, "timing_notes": "one"}, 'timing_notes must be a list, not "one"'),
        (
            lambda m: {**m, "plan": {**m["plan"], "jobs": ["x"]}},
            r'plan\.jobs\[0\] must be a job id scenario/solver/profile/mode, not "x"',
        ),
    ],
)
def test_a_malformed_meta_json_is_one_line_naming_file_key_and_value(run_copy, change, named):
    from bench.cli.main import main

    _edit_meta(run_copy, change)
    with pytest.raises(ReportError, match=named) as exc:
        read_results(run_copy)
    assert "meta.json" in str(exc.value)
    with registered():
        r = make_runner(run_copy, jobs_for(["fake-exact", "reference"]))
        r.resume = True
        with pytest.raises(RunError, match=named):
            r.run()
    assert main(["run", "--resume", "--out", str(run_copy)]) == 2
    assert main(["compare", str(run_copy), str(run_copy)]) == 2
