"""One small real run shared by the report and compare tests (made once per session).

``python -m bench run`` on case_i and its obstacle-free twin with two or three fast
solvers, both modes, two repeats (so compare has a run-to-run spread): about 20 s.
"""

from __future__ import annotations

import atexit
import functools
import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

import solvers
from bench.results import storage

REPO = Path(__file__).resolve().parents[2]

#: a steps-table row of one trivial passing solve: every column of the schema (times 1 us,
#: residuals 0, no duals); ``step_row`` replaces what a test sets
_STEP = {
    "scenario": "s", "solver": "a", "profile": "mid", "mode": "replay", "step": 0,
    "repeat": 0, "status": "optimal", "setup_time": 0.0, "solve_time": 1e-6,
    "call_time": 1e-6, "native_time": 1e-6, "iterations": 1.0, "u": [0.0], "err_u": 0.0,
    "obj_gap": 0.0, "eq_residual": 0.0, "bound_violation": 0.0, "stationarity": 0.0,
    "ineq_violation": 0.0, "complementarity": 0.0, "dual_residual": math.nan,
    "duality_gap": math.nan, "dual_eq": None, "dual_lower": None, "dual_upper": None,
    "dual_rows": None, "qpb_success": None, "passed": True, "fallback": False,
    "network_time": math.nan, "raw_status": "", "info_times": "{}",
}  # fmt: skip


def step_row(**fields: object) -> dict[str, object]:
    """One steps-table row for a hand-built results folder: ``_STEP`` with ``fields``
    replacing its values (a time given as ``t`` sets solve, call and native time)."""
    if "t" in fields:
        t = fields.pop("t")
        fields = {"solve_time": t, "call_time": t, "native_time": t, **fields}
    unknown = sorted(set(fields) - set(_STEP))
    assert not unknown, f"not columns of the steps table: {unknown}"
    return {**_STEP, **fields}
PREFERRED = ("reference", "osqp", "qpsolvers-daqp")


def fast_solvers() -> list[str]:
    avail = solvers.available()
    return [s for s in PREFERRED if s in avail]


@functools.lru_cache(maxsize=None)
def small_run() -> Path:
    """Path of the shared run (read-only for tests: copy it before changing anything)."""
    root = Path(tempfile.mkdtemp(prefix="bench-report-test-"))
    atexit.register(shutil.rmtree, root, True)
    out = root / "run"
    cmd = [
        sys.executable,
        "-m",
        "bench",
        "run",
        "--suite",
        "quick",
        "--scenario",
        "case_i,case_i_free",
        "--solver",
        ",".join(fast_solvers()),
        "--profile",
        "mid",
        "--repeats",
        "2",
        "--out",
        str(out),
        "--quiet",
    ]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    return out


def copy_run(dst: Path) -> Path:
    """A private copy of the shared run at ``dst``."""
    shutil.copytree(small_run(), dst)
    return dst


def read_part(run: Path, table: str, job_id: str) -> pd.DataFrame:
    return pd.read_parquet(run / f"{table}.parquet" / storage.part_name(job_id))


def write_part(run: Path, table: str, job_id: str, df: pd.DataFrame) -> None:
    storage.write_part(run, table, job_id, df)
