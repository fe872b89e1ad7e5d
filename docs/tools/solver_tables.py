"""Rewrite the solver count and the solver tables of README.md and docs/SOLVERS.md from the
registry, so that the docs list exactly the solvers ``python -m bench list`` shows.

Each generated part sits between marker comments, and only the text between them is
rewritten:

    <!-- solvers:count -->42<!-- /solvers:count -->
    <!-- solvers:table -->
    | family | solvers | life cycle |
    ...
    <!-- /solvers:table -->

``solvers:table`` is README's table (family, the names, the life cycle), and
``solvers:registered`` docs/SOLVERS.md's (family, the names, the names registered as
unavailable with the reason). The rows are the shipped solvers (modules under
``solvers.``; a plug-in's solvers are the user's, not the docs'), grouped by the module
that implements them; each group's wording (its family label, life cycle, a note) is kept
here, and a shipped solver whose module has no group here is an error, so a new adapter
cannot be left out of the docs.

    PYTHONPATH=. python docs/tools/solver_tables.py          # rewrite the files
    PYTHONPATH=. python docs/tools/solver_tables.py --check  # exit 1 if one would change

tests/test_docs_examples.py fails when a file differs from what this script writes.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
SOLVERS_MD = ROOT / "docs" / "SOLVERS.md"


@dataclass(frozen=True)
class Group:
    """One row of the tables: the solvers of ``modules``, with its wording."""

    label: str  # README's family column
    solvers_label: str  # docs/SOLVERS.md's family column
    modules: tuple[str, ...]  # implementing modules (``cls.__module__``), prefix match
    life_cycle: str  # README's life-cycle column
    prefix: str = ""  # the front end's name prefix, written once (``cvxpy-{a,b}``)
    note: str = ""  # docs/SOLVERS.md: what is installed but not offered, and why


GROUPS: tuple[Group, ...] = (
    Group(
        "exact",
        "exact",
        ("solvers.reference",),
        "active-set enumeration for n <= 5, beyond it quadprog's active set re-solved "
        "exactly and KKT-checked; the yardstick of every error figure",
    ),
    Group(
        "library, direct",
        "direct (each library's own API)",
        (
            "solvers.adapters.osqp",
            "solvers.adapters.daqp",
            "solvers.adapters.proxqp",
            "solvers.adapters.piqp",
            "solvers.adapters.clarabel",
            "solvers.adapters.quadprog",
            "solvers.adapters.highs",
        ),
        "each library's own API: set up once per structure, updated per step, "
        "warm-started where the library allows",
    ),
    Group(
        "library, CasADi",
        "CasADi",
        ("solvers.adapters.casadi",),
        "`nlpsol` / `conic` built once, called through CasADi's buffers",
        prefix="casadi-",
    ),
    Group(
        "library, CVXPY",
        "CVXPY",
        ("solvers.adapters.cvxpy",),
        "a DPP problem built once, new parameter values per step",
        prefix="cvxpy-",
        note="GLPK, SCIPY, ECOS_BB are installed but solve LPs / MIPs only, so they are "
        "not offered",
    ),
    Group(
        "library, qpsolvers",
        "qpsolvers",
        ("solvers.adapters.qpsolvers",),
        "one `solve_problem` per step, the previous answer as `initvals`",
        prefix="qpsolvers-",
    ),
    Group(
        "network",
        "network",
        ("solvers.networks",),
        "integrated in time by numba kernels, warm-started from the previous step's neurons",
    ),
)


class UngroupedSolverError(RuntimeError):
    """A shipped solver whose module no ``Group`` names."""


def shipped() -> dict[Group, list[str]]:
    """The registered shipped solvers by group, in the registry's (sorted) order."""
    import solvers

    out: dict[Group, list[str]] = {g: [] for g in GROUPS}
    for name in solvers.names():
        module = solvers.solver_class(name).__module__
        if not module.startswith("solvers."):
            continue  # a plug-in's
        group = next((g for g in GROUPS if module.startswith(g.modules)), None)
        if group is None:
            raise UngroupedSolverError(
                f"solver {name!r} (module {module}) is in no group of {__file__}: add it"
            )
        out[group].append(name)
    return out


def _names(group: Group, names: list[str]) -> str:
    """The group's names as code: ``a``, ``b`` or, under a prefix, ``prefix{a,b}``."""
    if group.prefix and len(names) > 1:
        tails = ",".join(n.removeprefix(group.prefix) for n in names)
        return f"`{group.prefix}{{{tails}}}`"
    return ", ".join(f"`{n}`" for n in names)


def count() -> str:
    """The number of shipped solvers registered here."""
    return str(sum(len(v) for v in shipped().values()))


def readme_table() -> str:
    """README's table: family, solvers, life cycle."""
    rows = ["| family | solvers | life cycle |", "|---|---|---|"]
    for g, names in shipped().items():
        if names:
            rows.append(f"| {g.label} | {_names(g, names)} | {g.life_cycle} |")
    return "\n".join(rows)


def registered_table() -> str:
    """docs/SOLVERS.md's table: family, registered, unavailable (reason)."""
    import solvers

    gone = solvers.unavailable()
    rows = ["| family | registered | unavailable (reason) |", "|---|---|---|"]
    for g, names in shipped().items():
        if not names:
            continue
        missing = [
            f"`{n}`: {reason.replace('|', '/').rstrip('.')}"
            for n, reason in sorted(gone.items())
            if g.prefix and n.startswith(g.prefix)
        ]
        if g.note:
            missing.append(g.note)
        listed = ", ".join(f"`{n}`" for n in names)
        rows.append(f"| {g.solvers_label} | {listed} | {'; '.join(missing) or '-'} |")
    return "\n".join(rows)


def _replace(text: str, marker: str, body: str, path: Path, inline: bool = False) -> str:
    """``text`` with what lies between ``<!-- marker -->`` and ``<!-- /marker -->``
    replaced by ``body`` (on lines of its own unless ``inline``)."""
    pattern = re.compile(rf"(<!-- {marker} -->)(.*?)(<!-- /{marker} -->)", re.S)
    if not pattern.search(text):
        raise ValueError(f"{path}: no <!-- {marker} --> ... <!-- /{marker} --> markers")
    inner = body if inline else f"\n{body}\n"
    return pattern.sub(lambda m: m.group(1) + inner + m.group(3), text)


def rendered() -> dict[Path, str]:
    """Each file's text as this script writes it."""
    readme = README.read_text()
    readme = _replace(readme, "solvers:count", count(), README, inline=True)
    readme = _replace(readme, "solvers:table", readme_table(), README)
    solvers_md = _replace(
        SOLVERS_MD.read_text(), "solvers:registered", registered_table(), SOLVERS_MD
    )
    return {README: readme, SOLVERS_MD: solvers_md}


def stale() -> list[Path]:
    """The files whose text differs from what this script writes."""
    return [p for p, text in rendered().items() if p.read_text() != text]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if stale")
    args = parser.parse_args(argv)
    if args.check:
        old = stale()
        for p in old:
            print(f"{p.relative_to(ROOT)} is stale: run python docs/tools/solver_tables.py")
        return 1 if old else 0
    for p, text in rendered().items():
        if p.read_text() != text:
            p.write_text(text)
            print(f"rewrote {p.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
