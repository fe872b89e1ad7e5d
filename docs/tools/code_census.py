"""Counts of the seams the re-housing of bench/ and scenarios/ is judged on.

Reads the shipped packages' source with ``ast`` (nothing is imported) and prints:
import circles between modules (module-level and function-level imports alike), the
function-level imports, contracts typed ``Any`` (parameters and attributes annotated
``Any`` or ``api: Any``-style), bare ``raise ValueError(...)`` outside the ``errors``
modules, ``type: ignore`` comments and code comments that cite an issue number.

    python docs/tools/code_census.py            # totals
    python docs/tools/code_census.py --detail   # every circle and place
"""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("bench", "solvers", "scenarios")
ISSUE_REF = re.compile(r"\bissues? \d+", re.IGNORECASE)


def modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of the shipped packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out[".".join(parts)] = path
    return out


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(mod: str, path: Path, known: set[str]) -> list[tuple[str, bool, int]]:
    """(imported project module, at function level?, line) for each import in ``mod``."""
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"
    found: list[tuple[str, bool, int]] = []

    def visit(node: ast.AST, nested: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = nested or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue  # type-only imports are no run-time dependency
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = _resolve(mod, is_pkg, child)
                targets = [f"{base}.{a.name}" for a in child.names] + [base]
            else:
                visit(child, inner)
                continue
            for t in targets:
                while t and t not in known:
                    t = t.rpartition(".")[0]
                if t and t != mod:
                    found.append((t, nested, child.lineno))
                    break

    visit(tree, False)
    return found


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def package_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """Module graph with each package's ``__init__`` re-exports seen through: an import of
    a package counts as an edge to the package module itself."""
    known = set(mods)
    return {m: {t for t, _, _ in imports(m, p, known)} for m, p in mods.items()}


def is_bare_value_error(node: ast.AST) -> bool:
    """``raise ValueError(...)`` or ``raise ValueError``: the builtin, not one of the
    project's classes (which the errors modules define as ValueError subclasses)."""
    if not isinstance(node, ast.Raise) or node.exc is None:
        return False
    exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
    return isinstance(exc, ast.Name) and exc.id == "ValueError"


def census(detail: bool) -> dict[str, int]:
    mods = modules()
    known = set(mods)
    graph = package_graph(mods)
    circ = circles(graph)
    nested = [(m, t, ln) for m, p in mods.items() for t, n, ln in imports(m, p, known) if n]
    any_params: list[str] = []
    bare_value_errors: list[str] = []
    ignores: list[str] = []
    issue_refs: list[str] = []
    for m, p in mods.items():
        text = p.read_text()
        tree = ast.parse(text)
        for node in ast.walk(tree):
            ann = None
            if isinstance(node, ast.arg) and node.annotation is not None:
                ann = node.annotation
            elif isinstance(node, ast.AnnAssign):
                ann = node.annotation
            if ann is not None and ast.unparse(ann) == "Any":
                any_params.append(f"{m}:{node.lineno}")
            if is_bare_value_error(node) and m.rpartition(".")[2] != "errors":
                bare_value_errors.append(f"{m}:{node.lineno}")
        for i, line in enumerate(text.splitlines(), 1):
            if "type: ignore" in line:
                ignores.append(f"{m}:{i}")
            if ISSUE_REF.search(line):
                issue_refs.append(f"{m}:{i}")
    counts = {
        "import circles": len(circ),
        "function-level imports (project modules)": len(nested),
        "parameters/attributes typed Any": len(any_params),
        "bare raise ValueError": len(bare_value_errors),
        "type: ignore": len(ignores),
        "lines (comments, docstrings) citing an issue number": len(issue_refs),
    }
    if detail:
        for c in circ:
            print("circle:", " <-> ".join(c))
        for m, t, ln in nested:
            print(f"function-level import: {m}:{ln} -> {t}")
        for label, places in (
            ("Any", any_params),
            ("ValueError", bare_value_errors),
            ("type: ignore", ignores),
            ("issue ref", issue_refs),
        ):
            for place in places:
                print(f"{label}: {place}")
    return counts


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--detail", action="store_true", help="list every circle and place")
    for k, v in census(p.parse_args().detail).items():
        print(f"{k}: {v}")
