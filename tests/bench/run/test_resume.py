"""A real `python -m bench run` killed mid-suite keeps every finished job; --resume completes
it with each job exactly once. (Real scenarios, the quick suite, SIGKILL to the parent.)"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

from bench.results import storage

REPO = Path(__file__).resolve().parents[3]


def _ledger(out: Path) -> pd.DataFrame | None:
    try:
        return pq.read_table(out / "jobs.parquet").to_pandas()
    except (OSError, ValueError):
        return None


def _processes_mentioning(text: str) -> list[int]:
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if text in (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(
                    errors="replace"
                ):
                    pids.append(int(d.name))
            except OSError:
                pass
    return pids


def test_kill_then_resume(tmp_path):
    out = tmp_path / "killed-run"
    cmd = [sys.executable, "-m", "bench", "run", "--suite", "quick", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(
        cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 90
    ledger = None
    while time.monotonic() < deadline and proc.poll() is None:
        ledger = _ledger(out)
        if ledger is not None and len(ledger) >= 1:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"run ended before it could be killed: {proc.communicate()}"
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)

    meta_plan = pd.read_json(out / "meta.json", typ="series")["plan"]
    planned = meta_plan["jobs"]
    before = _ledger(out)
    assert 1 <= len(before) < len(planned), "the kill must land mid-suite"
    assert before["job_id"].is_unique and (before["outcome"] == "done").all()
    # every finished job kept all of its rows
    steps = storage.read_table(out, "steps")
    for job in before.itertuples():
        rows = steps[
            (steps.solver == job.solver)
            & (steps["mode"] == job.mode)
            & (steps.scenario == job.scenario)
        ]
        assert len(rows) > 0 and len(rows) == rows["step"].nunique() * job.repeats, job.job_id
    # the worker of the job in flight died with its parent (no orphan keeps running)
    time.sleep(0.5)
    assert _processes_mentioning(str(out)) == []

    res = subprocess.run(
        [sys.executable, "-m", "bench", "run", "--resume", "--out", str(out), "--quiet"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    after = _ledger(out)
    assert sorted(after["job_id"]) == sorted(planned)  # each job exactly once
    assert (after["outcome"] == "done").all(), after[["job_id", "outcome", "message"]]
    kept = after.set_index("job_id").loc[before["job_id"]]
    # jobs finished before the kill were not redone
    assert list(kept["worker_pid"]) == list(before["worker_pid"])
    assert list(kept["finished"]) == list(before["finished"])
    steps = storage.read_table(out, "steps")
    assert not steps.duplicated(["scenario", "solver", "profile", "mode", "step", "repeat"]).any()
    assert set(zip(steps.solver, steps["mode"])) == {
        (j.split("/")[1], j.split("/")[3]) for j in planned
    }
    parts = [p for p in (out / "steps.parquet").iterdir() if not p.name.startswith(".")]
    assert len(parts) == len(planned)
    meta = pd.read_json(out / "meta.json", typ="series")
    assert meta["finished"] is not None and len(meta["resumed"]) == 1


def test_ctrl_c_keeps_finished_jobs_and_says_how_to_resume(tmp_path):
    out = tmp_path / "interrupted-run"
    cmd = [sys.executable, "-m", "bench", "run", "--suite", "quick", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(
        cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        ledger = _ledger(out)
        if ledger is not None and len(ledger) >= 1:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "--resume --out" in err and "Traceback" not in err
    meta = pd.read_json(out / "meta.json", typ="series")
    assert bool(meta["interrupted"]) and meta["finished"] is not None
    ledger = _ledger(out)
    assert 1 <= len(ledger) < len(meta["plan"]["jobs"]) and ledger["job_id"].is_unique
