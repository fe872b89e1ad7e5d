"""The fitted readings shipped as scenario files, and their recorded claim counts.

``bench/fit/fitted.toml`` lists, per paper case, the fitted scenario and its free twin
(``scenarios/data/<case>_fit.toml``, ``<case>_fit_free.toml``), the search that found
them, and the claims that held when they were fitted; ``judge`` re-judges the claims on
any trajectories (a results folder's, or fresh reference runs), so the report and the
tests check that the shipped files still reproduce what was recorded.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from bench.results.claims import Claim, Verdict, evaluate_all

from ..errors import DataFileError

FITTED_FILE = Path(__file__).with_name("fitted.toml")


@dataclass(frozen=True)
class Fitted:
    """One case's fitted reading: the scenario names and what its search recorded."""

    case: str
    scenario: str
    free: str
    held: tuple[str, ...]
    judged: int
    search: str


def load_fitted(path: Path | str = FITTED_FILE) -> list[Fitted]:
    """Read the record; DataFileError naming the file, table and key on bad input."""
    path = Path(path)
    data = tomllib.loads(path.read_text())
    out = []
    for case, entry in data.items():
        for key in ("scenario", "free", "held", "judged", "search"):
            if key not in entry:
                raise DataFileError(f"{path}: [{case}] lacks {key!r}")
        held = entry["held"]
        if not (isinstance(held, list) and all(isinstance(c, str) for c in held)):
            raise DataFileError(f"{path}: [{case}] held = {held!r}; a list of claim ids")
        out.append(
            Fitted(
                case,
                str(entry["scenario"]),
                str(entry["free"]),
                tuple(held),
                int(entry["judged"]),
                str(entry["search"]),
            )
        )
    return out


def renamed(fitted: list[Fitted]) -> dict[str, str]:
    """Claim scenario name -> the fitted scenario judged in its place."""
    out = {}
    for f in fitted:
        out[f.case] = f.scenario
        out[f"{f.case}_free"] = f.free
    return out


def judge(
    claims: list[Claim],
    trajectory: Callable[[str], pd.DataFrame | None],
    fitted: list[Fitted] | None = None,
) -> list[Verdict]:
    """The claims of the fitted cases judged on the fitted scenarios' trajectories
    (``trajectory(name)``); claims of other scenarios are left out."""
    names = renamed(load_fitted() if fitted is None else fitted)
    mine = [c for c in claims if c.scenario in names]
    return evaluate_all(mine, lambda s: trajectory(names.get(s, s)), free_suffix="_free")
