"""The command line's help loads no solver library (a 17 s stall on a fresh machine): the
solvers register when the registry is first asked (``solvers.registry.load_plugins``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[3]
HEAVY = ("casadi", "cvxpy", "osqp", "qpsolvers", "daqp", "proxsuite", "dask", "distributed")

PROBE = """
import sys
from bench.cli import main as cli
try:
    cli.main({argv!r})
except SystemExit:
    pass
print("LOADED:" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


def _loaded_after(argv: list[str]) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(argv=argv, heavy=HEAVY)],
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    (line,) = [ln for ln in out.stdout.splitlines() if ln.startswith("LOADED:")]
    return [m for m in line.removeprefix("LOADED:").split(",") if m]


def test_help_imports_no_solver_library():
    assert _loaded_after(["--help"]) == []
    assert _loaded_after(["run", "--help"]) == []


def test_the_registry_loads_the_solvers_when_first_asked():
    code = (
        "import sys, solvers; before = 'osqp' in sys.modules; names = solvers.names(); "
        "print('SEEN:', before, 'osqp' in sys.modules, 'reference' in names)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    (line,) = [ln for ln in out.stdout.splitlines() if ln.startswith("SEEN:")]
    assert line.split()[1:] == ["False", "True", "True"]
