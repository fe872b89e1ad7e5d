"""``python -m bench list`` loads no solver library once the listing is kept
(``bench.cli.solver_list``): the first listing asks every library (seconds), the later ones
read the kept answer."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from bench.cli import solver_list

ROOT = Path(__file__).parents[3]
HEAVY = ("casadi", "cvxpy", "osqp", "qpsolvers", "daqp", "proxsuite", "clarabel", "highspy")

PROBE = """
import sys
from bench.cli import main as cli
cli.main(["list"])
print("LOADED:" + ",".join(m for m in {heavy!r} if m in sys.modules))
"""


def _list(cache: Path) -> tuple[str, list[str], str]:
    """(stdout without the probe line, heavy modules loaded, stderr) of one listing."""
    out = subprocess.run(
        [sys.executable, "-c", PROBE.format(heavy=HEAVY)],
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "XDG_CACHE_HOME": str(cache)},
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    lines = out.stdout.splitlines()
    (probe,) = [ln for ln in lines if ln.startswith("LOADED:")]
    # the entries and headings only: a library may print a banner while it is probed
    # (qpOASES under CasADi writes one from C++ whose buffer Python cannot flush)
    text = "\n".join(ln for ln in lines if ln.startswith("  ") or ln.endswith("s:"))
    return text, [m for m in probe.removeprefix("LOADED:").split(",") if m], out.stderr


def test_a_second_listing_imports_no_solver_library_and_prints_the_same(tmp_path):
    first, loaded_first, err_first = _list(tmp_path)
    assert "osqp" in loaded_first  # the first one asked the libraries ...
    assert "asking every solver library" in err_first  # ... and said so
    second, loaded_second, err_second = _list(tmp_path)
    assert loaded_second == []
    assert err_second == ""
    assert second == first
    assert "  reference " in second


def test_the_kept_listing_is_what_is_printed(tmp_path):
    path = tmp_path / "list.json"
    path.write_text(json.dumps({"available": {"my-solver": "how it runs"}, "unavailable": {}}))
    got = solver_list.listing(path)
    assert got.available == {"my-solver": "how it runs"}


def test_an_unreadable_kept_listing_is_rebuilt_from_the_registry(tmp_path):
    import solvers

    path = tmp_path / "list.json"
    path.write_text("{not json")
    got = solver_list.listing(path)
    assert sorted(got.available) == solvers.available()
    assert json.loads(path.read_text())["available"] == got.available


def test_a_changed_plugin_module_or_a_new_distribution_names_another_listing(tmp_path, monkeypatch):
    from solvers.registry import ENTRY_POINT_GROUP

    before = solver_list.cache_file()
    site = tmp_path / "site"
    (site / "myplug").mkdir(parents=True)
    module = site / "myplug" / "__init__.py"
    module.write_text("")
    info = site / "myplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: myplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\nmine = myplug\n")
    monkeypatch.syspath_prepend(str(site))
    installed = solver_list.cache_file()
    assert installed != before
    os.utime(module, ns=(1, 1))  # the plug-in edited in place, same version
    assert solver_list.cache_file() != installed
