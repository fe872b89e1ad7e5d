"""Which scenarios of a run get their figures: the first ``max_scenarios`` (the setting
in ``scenario_figures.toml``, checked here) in a stated order, shipped scenarios first by
content, then the others by name; the rest are listed with the command that draws one."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from bench.results.reader import Results

from ..errors import ReportError

SETTINGS_FILE = Path(__file__).with_name("scenario_figures.toml")
KEYS = ("max_scenarios",)
#: most names of the scenarios past the budget a report lists (the rest are counted)
MAX_LISTED = 20


@dataclass(frozen=True)
class Budget:
    """``max_scenarios``: most scenarios drawn per report (>= 0)."""

    max_scenarios: int
    source: Path


def load_budget(path: Path | str | None = None) -> Budget:
    """Read and check the settings file (default ``SETTINGS_FILE``).

    Raises
    ------
    ReportError
        Naming the file, the key and the value: unreadable TOML, an unknown or missing
        key, or ``max_scenarios`` not an integer >= 0.
    """
    path = Path(SETTINGS_FILE if path is None else path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ReportError(f"{path}: unreadable ({exc})") from None
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise ReportError(f"{path}: unknown key {unknown[0]!r}; valid: {', '.join(KEYS)}")
    if "max_scenarios" not in data:
        raise ReportError(f"{path}: missing key 'max_scenarios' (an integer >= 0)")
    n = data["max_scenarios"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ReportError(f"{path}: max_scenarios = {n!r}; expected an integer >= 0")
    return Budget(n, path)


def order(res: Results) -> list[str]:
    """The run's scenarios in drawing order: the shipped ones (same content as the
    shipped file) first, then the others, each part by name."""
    names = res.scenario_names
    return sorted(names, key=lambda n: (not res.is_shipped(n), n))


def split(res: Results, budget: Budget) -> tuple[list[str], list[str]]:
    """(scenarios drawn, scenarios past the budget), each in ``order``."""
    ranked = order(res)
    return ranked[: budget.max_scenarios], ranked[budget.max_scenarios :]


def left_out_text(res: Results, budget: Budget, left: list[str], source_name: str) -> str:
    """The sentence listing the scenarios past the budget and how to draw one."""
    shown = ", ".join(f"`{n}`" for n in left[:MAX_LISTED])
    more = f" and {len(left) - MAX_LISTED} more" if len(left) > MAX_LISTED else ""
    return (
        f"Figures are drawn for the first {budget.max_scenarios} of the run's "
        f"{len(res.scenario_names)} scenarios (shipped scenarios first, then by name; "
        f"`max_scenarios` in `{source_name}`). Not drawn: {shown}{more}; draw one with "
        f"`python -m bench report {res.path} --scenario NAME --out OTHER_FOLDER`."
    )
