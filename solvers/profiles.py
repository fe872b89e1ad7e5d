"""Tolerance profiles, loaded from ``profiles.toml`` beside this file and validated."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from .errors import SolverError

PROFILES_FILE = Path(__file__).with_name("profiles.toml")


class ProfileError(SolverError, ValueError):
    """A malformed profiles file or an unknown profile name."""


@dataclass(frozen=True)
class Profile:
    name: str
    tolerance: float  # absolute accuracy a result must reach to pass
    description: str


@dataclass(frozen=True)
class Limits:
    """Per-solve limits applied under every profile (``[limits]`` in ``profiles.toml``).

    Attributes
    ----------
    solve_time_s : float
        The time limit of one solve (s).
    options : dict
        Solver name -> the library's own options that impose it.
    unbounded : dict
        Solver name -> what bounds a solver with no time option (one line).
    """

    solve_time_s: float
    options: dict[str, dict[str, Any]]
    unbounded: dict[str, str]


def _limits(path: Path, entry: Any) -> Limits:
    if not isinstance(entry, dict):
        raise ProfileError(f"{path}: limits must be a table, got {entry!r}")
    extra = set(entry) - {"solve_time_s", "solver", "none"}
    if extra:
        raise ProfileError(
            f"{path}: limits: unknown key(s) {sorted(extra)}; valid: solve_time_s, solver, none"
        )
    t = entry.get("solve_time_s")
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not (0 < t < math.inf):
        raise ProfileError(f"{path}: limits.solve_time_s must be a positive number, got {t!r}")
    options = entry.get("solver", {})
    unbounded = entry.get("none", {})
    for name, opts in options.items():
        if not isinstance(opts, dict) or not opts:
            raise ProfileError(f"{path}: limits.solver.{name} must be a non-empty table")
        if name in unbounded:
            raise ProfileError(f"{path}: limits: {name!r} is in both limits.solver and limits.none")
    for name, why in unbounded.items():
        if not isinstance(why, str) or not why.strip():
            raise ProfileError(f"{path}: limits.none.{name} must be a one-line reason")
    return Limits(float(t), {k: dict(v) for k, v in options.items()}, dict(unbounded))


@lru_cache(maxsize=None)
def limits(path: Path = PROFILES_FILE) -> Limits:
    """The per-solve limits of ``profiles.toml`` (validated)."""
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{path}: not valid TOML: {exc}") from exc
    if "limits" not in data:
        raise ProfileError(f"{path}: the [limits] table is missing")
    return _limits(path, data["limits"])


def limit_settings(solver: str) -> dict[str, Any]:
    """The library options that bound one solve of ``solver`` (empty: it has none)."""
    return dict(limits().options.get(solver, {}))


@lru_cache(maxsize=None)
def _load(
    path: Path = PROFILES_FILE,
) -> tuple[dict[str, Profile], dict[str, dict[str, dict[str, Any]]]]:
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{path}: not valid TOML: {exc}") from exc
    unknown = set(data) - {"profiles", "solver", "limits"}
    if unknown:
        raise ProfileError(
            f"{path}: unknown top-level key(s) {sorted(unknown)}; valid: profiles, solver, limits"
        )
    profiles: dict[str, Profile] = {}
    for name, entry in data.get("profiles", {}).items():
        tol = entry.get("tolerance")
        if not isinstance(tol, (int, float)) or not math.isfinite(tol) or tol <= 0:
            raise ProfileError(
                f"{path}: profiles.{name}.tolerance must be a positive number, got {tol!r}"
            )
        extra = set(entry) - {"tolerance", "description"}
        if extra:
            raise ProfileError(f"{path}: profiles.{name}: unknown key(s) {sorted(extra)}")
        profiles[name] = Profile(name, float(tol), str(entry.get("description", "")))
    if "default" not in profiles:
        raise ProfileError(f"{path}: profiles.default is missing")
    solver_settings: dict[str, dict[str, dict[str, Any]]] = {}
    for solver, by_profile in data.get("solver", {}).items():
        for pname, params in by_profile.items():
            if pname not in profiles:
                raise ProfileError(
                    f"{path}: solver.{solver}.{pname}: unknown profile {pname!r}; valid: "
                    f"{sorted(profiles)}"
                )
            if pname == "default" and params:
                raise ProfileError(
                    f"{path}: solver.{solver}.default must be empty (default means the solver's "
                    "own)"
                )
        solver_settings[solver] = by_profile
    return profiles, solver_settings


def profiles() -> dict[str, Profile]:
    """Every profile by name."""
    return dict(_load()[0])


def solver_settings() -> dict[str, dict[str, dict[str, Any]]]:
    """Every solver's parameters by profile, as ``profiles.toml`` gives them
    (solver -> profile -> parameters; ``default`` is always empty)."""
    return {k: {p: dict(v) for p, v in by.items()} for k, by in _load()[1].items()}


def get(name: str) -> Profile:
    table = _load()[0]
    if name not in table:
        raise ProfileError(f"unknown profile {name!r}; valid: {', '.join(sorted(table))}")
    return table[name]


def settings_for(solver: str, profile: str) -> dict[str, Any]:
    """The solver's own parameters for ``profile`` (empty: the solver's defaults)."""
    get(profile)  # validates the name
    return dict(_load()[1].get(solver, {}).get(profile, {}))
