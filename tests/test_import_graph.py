"""The shipped packages' import graph: no circles, and dependencies point one way.

``docs/tools/code_census.py`` reads every module with ``ast`` (nothing is imported) and
counts function-level imports as edges too: a circle through a function-level import is
as real at run time as one at the top.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

TOOL = Path(__file__).parents[1] / "docs" / "tools" / "code_census.py"


def _census():
    spec = importlib.util.spec_from_file_location("code_census", TOOL)
    assert spec is not None and spec.loader is not None
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def test_no_import_circles():
    tool = _census()
    assert tool.circles(tool.package_graph(tool.modules())) == []


def test_dependencies_point_from_bench_to_scenarios_to_solvers():
    tool = _census()
    graph = tool.package_graph(tool.modules())
    rank = {"solvers": 0, "scenarios": 1, "bench": 2}
    upward = sorted(
        f"{m} -> {t}"
        for m, targets in graph.items()
        for t in targets
        if rank[t.split(".")[0]] > rank[m.split(".")[0]]
    )
    assert upward == []


# Inside bench, folders in one direction: the command line on top, then the commands
# (report reads the experiments' tables and the fit; compare renders with the report's
# document), then a results folder's files and readers, then the plan. A newcomer's walk
# from `bench run` to the report's first table moves down this list, never back up.
BENCH_LAYERS = {
    "bench.cli": 6,
    "bench.compare": 5,
    "bench.report": 4,
    "bench.run": 3,
    "bench.experiments": 3,
    "bench.fit": 3,
    "bench.export": 3,
    "bench.results": 2,
    "bench.plan": 1,
    "bench.errors": 0,
    "bench.arguments": 0,
}


def _bench_layer(module: str) -> int | None:
    parts = module.split(".")
    return BENCH_LAYERS.get(".".join(parts[:2])) if parts[0] == "bench" else None


def test_bench_folders_depend_downward_only():
    tool = _census()
    graph = tool.package_graph(tool.modules())
    unplaced = sorted(
        m
        for m in graph
        if m.startswith("bench.") and m != "bench.__main__" and _bench_layer(m) is None
    )
    assert unplaced == [], "every bench module belongs to a layer of BENCH_LAYERS"
    upward = sorted(
        f"{m} -> {t}"
        for m, targets in graph.items()
        for t in targets
        if (lm := _bench_layer(m)) is not None
        and (lt := _bench_layer(t)) is not None
        and lt > lm
    )
    assert upward == []
