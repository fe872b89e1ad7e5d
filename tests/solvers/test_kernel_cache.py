"""solvers.kernel_cache: numba's compiled kernels are kept per version of the code."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from solvers import kernel_cache

ROOT = Path(__file__).parents[2]


def test_a_change_to_any_source_file_gives_a_new_cache_folder(tmp_path):
    copy = tmp_path / "solvers"
    shutil.copytree(kernel_cache.PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = kernel_cache.source_digest(copy)
    assert before == kernel_cache.source_digest(kernel_cache.PACKAGE)
    # the callee of the networks' kernels: its own file, not theirs, changes
    claims = copy / "claims.py"
    claims.write_text(claims.read_text() + "\n# changed\n")
    assert kernel_cache.source_digest(copy) != before


def _numba_cache_dir(env: dict[str, str]) -> str:
    code = "import solvers, numba; print(numba.config.CACHE_DIR)"
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={**env, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return out.stdout.strip().splitlines()[-1]


def test_numba_uses_the_folder_of_this_code_unless_the_user_chose_one(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    expected = tmp_path / "fuzzy-nn-qp-bench" / f"numba-{kernel_cache.source_digest()}"
    assert _numba_cache_dir(env) == str(expected)
    chosen = tmp_path / "mine"
    assert _numba_cache_dir({**env, "NUMBA_CACHE_DIR": str(chosen)}) == str(chosen)


_FIRST_MAKE = (
    "import solvers, sys; solvers.make('simplified-dual-neural-network'); "
    "print('made', file=sys.stderr)"
)


def _stderr_of_first_make(cache: Path) -> list[str]:
    """The stderr lines of a process whose first act is to make a network (its kernels
    compiled, or loaded from the numba cache ``cache``)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run(
        [sys.executable, "-c", _FIRST_MAKE],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return [line for line in out.stderr.splitlines() if line.startswith("solvers: compil")]


def test_a_cold_cache_says_it_compiles_and_how_long_a_warm_one_says_nothing(tmp_path):
    cold = _stderr_of_first_make(tmp_path)
    where = f"(once per environment; cached in {tmp_path})"
    for what in ("the claim check's kernels", "simplified-dual-neural-network's kernels"):
        start, done = [line for line in cold if what in line]  # exactly these two
        assert start == f"solvers: compiling {what} {where} ...", cold
        assert re.fullmatch(rf"solvers: compiled {what} in \d+\.\d s {re.escape(where)}", done)
    assert len(cold) == 4, cold
    assert _stderr_of_first_make(tmp_path) == []  # loaded from the cache: no line


def test_an_uncacheable_kernel_says_it_compiles_once_per_process(capsys):
    from numba import njit

    @njit(cache=False)
    def twice(x):
        return 2.0 * x

    with kernel_cache.compile_notice("the test's kernel", cacheable=False):
        assert twice(1.5) == 3.0
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2, lines
    assert all("once per process; numba cannot cache" in line for line in lines)
    with kernel_cache.compile_notice("the test's kernel", cacheable=False):
        assert twice(2.5) == 5.0  # compiled already: nothing to say
    assert capsys.readouterr().err == ""


_DAQP_TWICE = """
import sys
import numpy as np
import solvers
from solvers import StepQP
from solvers.adapters import daqp_compiled
if not daqp_compiled.UNAVAILABLE:
    qp = StepQP(G=np.array([1.0, 2.0]), uhat=np.array([0.5, -0.5]), A=np.array([[1.0, 1.0]]),
                b=np.array([0.2]), lb=np.array([-1.0, -1.0]), ub=np.array([1.0, 1.0]))
    s = solvers.make("daqp")
    for _ in range(2):
        assert s.solve_batch([qp, qp]).ok.all()
print("unavailable" if daqp_compiled.UNAVAILABLE else "available")
"""


def test_the_daqp_loop_says_it_compiles_once_per_process():
    # the environment's own numba cache: the loop is compiled whatever it holds
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", _DAQP_TWICE],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    if out.stdout.split()[-1] == "unavailable":
        pytest.skip("the compiled daqp batch is unavailable here")
    lines = [line for line in out.stderr.splitlines() if "daqp batch" in line]
    assert len(lines) == 2, out.stderr  # the start and the end, for the first batch only
    assert lines[0].startswith("solvers: compiling the daqp batch's serial loop")
    assert all("once per process; numba cannot cache" in line for line in lines)
