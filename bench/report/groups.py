"""Solver groups of a report: the exact solver, each library method class, the networks.

The method class of a library solver's backend, the groups' order and colour maps and the
number of solvers per group in the headline figures are data (``solver_groups.toml``
beside this module). A solver's family comes from ``solvers.family_of`` (exact / library
/ network); a library solver's group is its backend's method class.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import solvers

from ..errors import DataFileError

GROUPS_FILE = Path(__file__).with_name("solver_groups.toml")
#: the group of a library solver whose backend the file does not name
OTHER = "other library"
EXACT = "exact"
NETWORK = "network"


@dataclass(frozen=True)
class SolverGroups:
    """The contents of a solver-groups file (see ``solver_groups.toml``)."""

    order: tuple[str, ...]
    colours: Mapping[str, str]
    backend: Mapping[str, str]
    front_end: Mapping[str, str]
    best_per_group: int
    source: Path

    def split(self, name: str) -> tuple[str, str]:
        """(front end, backend) of a solver name: ``("direct", name)`` without a known
        front-end prefix."""
        head, _, tail = name.partition("-")
        if tail and head in self.front_end:
            return self.front_end[head], tail
        return "direct", name

    def group_of(self, name: str) -> str:
        """The solver's group: ``exact``, ``network``, a method class, or ``other library``."""
        try:
            family = solvers.family_of(name)
        except solvers.SolverError:
            family = None  # recorded in a results folder, not registered here
        if family == "exact":
            return EXACT
        if family == "network":
            return NETWORK
        return self.backend.get(self.split(name)[1], OTHER)

    def rank(self, group: str) -> int:
        """Position of ``group`` in the report's order (unknown groups last)."""
        return self.order.index(group) if group in self.order else len(self.order)

    def by_group(self, names: Iterable[str]) -> dict[str, list[str]]:
        """``names`` (sorted) under their groups, the groups in the file's order."""
        out: dict[str, list[str]] = {}
        for n in sorted(set(names), key=lambda s: (self.rank(self.group_of(s)), s)):
            out.setdefault(self.group_of(n), []).append(n)
        return out

    def headline(self, score: Mapping[str, float]) -> list[str]:
        """The solvers a headline figure draws: the ``best_per_group`` lowest ``score`` of
        each library group (ties by name; NaN last), every network and the exact solver."""
        out = []
        for group, names in self.by_group(score).items():
            if group in (EXACT, NETWORK):
                out += names
                continue
            ranked = sorted(names, key=lambda s: (_nan_last(score[s]), s))
            out += ranked[: self.best_per_group]
        return out


def _nan_last(x: float) -> float:
    return float("inf") if x != x else float(x)


def load_groups(path: Path | str = GROUPS_FILE) -> SolverGroups:
    """Read a solver-groups file.

    Raises
    ------
    DataFileError
        When the file is not TOML, or a key is missing or has a wrong value (the message
        names the file, the key and the value).
    """
    path = Path(path)
    try:
        data: dict[str, Any] = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise DataFileError(f"{path}: unreadable ({exc})") from None
    groups = data.get("group", [])
    if not groups:
        raise DataFileError(f"{path}: no [[group]] entries")
    order, colours = [], {}
    for i, g in enumerate(groups):
        for key in ("name", "colours"):
            if not isinstance(g.get(key), str):
                raise DataFileError(f"{path}: group[{i}].{key} = {g.get(key)!r}; expected text")
        order.append(g["name"])
        colours[g["name"]] = g["colours"]
    for key in ("backend", "front_end"):
        table = data.get(key, {})
        for k, v in table.items():
            if not isinstance(v, str) or (key == "backend" and v not in order):
                raise DataFileError(
                    f"{path}: {key}.{k} = {v!r}; expected one of the groups {', '.join(order)}"
                    if key == "backend"
                    else f"{path}: {key}.{k} = {v!r}; expected text"
                )
    best = data.get("figures", {}).get("best_per_group")
    if not isinstance(best, int) or isinstance(best, bool) or best < 1:
        raise DataFileError(f"{path}: figures.best_per_group = {best!r}; expected an integer >= 1")
    return SolverGroups(
        tuple(order),
        colours,
        dict(data.get("backend", {})),
        dict(data.get("front_end", {})),
        best,
        path,
    )
