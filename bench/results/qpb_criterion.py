"""qpbenchmark's success criterion, judged per step beside the reference-based one.

qpbenchmark (github.com/qpsolvers/qpbenchmark) counts a result as a success when the
solver found a solution and its primal residual, dual residual and duality gap (qpsolvers'
``Solution.primal_residual`` / ``dual_residual`` / ``duality_gap``; ``solvers.kkt`` computes
the same three from a solver's ``Duals``) are each strictly below the thresholds of its
settings (``Results.build_success_rate_df``, ``qpbenchmark/results.py``). The thresholds,
per profile of this project, live in ``qpb_criterion.toml`` beside this module, whose
comments cite where qpbenchmark defines them.

``found`` follows qpbenchmark: the library itself reported success (its claim, before this
project's claim check turned an ``optimal`` with poor residuals into ``inaccurate``: then
``info["claimed_status"]`` keeps it). A step whose solver returned a vector but no
multipliers cannot be judged: its ``qpb_success`` is None (null in steps.parquet).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from bench.errors import BenchError

#: the thresholds file shipped beside this module
CRITERION_FILE = Path(__file__).with_name("qpb_criterion.toml")


class CriterionError(BenchError, ValueError):
    """A thresholds file that is not as documented (names the file, key and value)."""


@dataclass(frozen=True)
class Thresholds:
    """qpbenchmark's thresholds for one profile (absolute; module docstring)."""

    settings: str  # the qpbenchmark settings name
    primal: float  # primal residual, units of u
    dual: float  # dual residual, cost-gradient units
    gap: float  # duality gap, cost units


def _positive(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CriterionError(f"{path}: {key} must be a number > 0, got {value!r}")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise CriterionError(f"{path}: {key} must be a finite number > 0, got {value!r}")
    return x


def load(path: Path | str = CRITERION_FILE) -> dict[str, Thresholds]:
    """The thresholds of every profile in ``path`` (validated).

    Raises
    ------
    CriterionError
        If the file cannot be read or parsed, a profile is not one of
        ``solvers/profiles.toml``'s, or a key is missing, unknown or out of range.
    """
    from solvers import profiles

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise CriterionError(f"{path}: cannot read: {exc}") from exc
    extra = sorted(set(data) - {"profiles"})
    if extra:
        raise CriterionError(f"{path}: unknown top-level key(s) {extra}; valid: ['profiles']")
    table = data.get("profiles")
    if not isinstance(table, dict) or not table:
        raise CriterionError(f"{path}: profiles: expected a table of profiles, got {table!r}")
    known = set(profiles())
    out: dict[str, Thresholds] = {}
    for name, entry in table.items():
        where = f"profiles.{name}"
        if name not in known:
            raise CriterionError(f"{path}: {where}: unknown profile; valid: {sorted(known)}")
        if not isinstance(entry, dict):
            raise CriterionError(f"{path}: {where}: expected a table, got {entry!r}")
        keys = {"settings", "primal", "dual", "gap"}
        bad = sorted(set(entry) - keys)
        missing = sorted(keys - set(entry))
        if bad or missing:
            raise CriterionError(f"{path}: {where}: unknown key(s) {bad}, missing key(s) {missing}")
        settings = entry["settings"]
        if not isinstance(settings, str) or not settings:
            raise CriterionError(f"{path}: {where}.settings: expected text, got {settings!r}")
        out[name] = Thresholds(
            settings=settings,
            primal=_positive(path, f"{where}.primal", entry["primal"]),
            dual=_positive(path, f"{where}.dual", entry["dual"]),
            gap=_positive(path, f"{where}.gap", entry["gap"]),
        )
    return out


@lru_cache(maxsize=4)
def _shipped() -> dict[str, Thresholds]:
    return load(CRITERION_FILE)


def thresholds(profile: str) -> Thresholds | None:
    """The shipped thresholds of ``profile`` (None for a profile the file does not map)."""
    return _shipped().get(profile)


def claimed_success(status: str, info: dict[str, Any]) -> bool:
    """qpbenchmark's ``found``: the library said ``optimal`` (module docstring)."""
    return status == "optimal" or info.get("claimed_status") == "optimal"


def qpb_success(
    found: bool,
    primal: float,
    dual: float,
    gap: float,
    limits: Thresholds | None,
) -> bool | None:
    """qpbenchmark's verdict on one step: ``found`` and each measure strictly below its
    threshold; None when it cannot be judged (no thresholds for the profile, or a vector
    without multipliers: ``dual`` / ``gap`` NaN); False when not ``found``."""
    if not found:
        return False
    if limits is None or math.isnan(dual) or math.isnan(gap):
        return None
    return bool(primal < limits.primal and dual < limits.dual and gap < limits.gap)
