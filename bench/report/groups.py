"""Solver groups of a report: the exact solver, each library method class, the networks.

The method class of a library solver's backend, the groups' order and colour maps and the
number of solvers per group in the headline figures are data (``solver_groups.toml``
beside this module). A solver's family (exact / library / network) is the one the results
folder's meta.json records (``SolverGroups.with_families``), else, for a folder written
before it did, ``solvers.family_of`` of this machine's registry; a library solver's group
is its backend's method class.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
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
    #: solver -> family as a results folder records it (None: the solver declares none);
    #: a solver not in it is looked up in the registry
    families: Mapping[str, str | None] = field(default_factory=dict)

    def with_families(self, families: Mapping[str, str | None]) -> SolverGroups:
        """These groups, each solver of ``families`` given the family recorded there."""
        return replace(self, families=dict(families))

    def family_of(self, name: str) -> str | None:
        """The recorded family of ``name``, else the registry's (None when neither knows)."""
        if name in self.families:
            return self.families[name]
        try:
            return solvers.family_of(name)
        except solvers.SolverError:
            return None  # recorded in a results folder, not registered here

    def split(self, name: str) -> tuple[str, str]:
        """(front end, backend) of a solver name: ``("direct", name)`` without a known
        front-end prefix."""
        head, _, tail = name.partition("-")
        if tail and head in self.front_end:
            return self.front_end[head], tail
        return "direct", name

    def group_of(self, name: str) -> str:
        """The solver's group: ``exact``, ``network``, a method class, or ``other library``."""
        family = self.family_of(name)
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
