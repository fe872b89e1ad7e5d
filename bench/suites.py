"""Named suites (data) and the resolution of a selection into the list of jobs.

One job = (scenario, solver, profile, mode). A suite gives the default lists; options on
the command line replace any of them. ``ALL`` means every available solver (or every
profile) at the time the suite is resolved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import solvers

from .errors import SelectionError

__all__ = [
    "ALL",
    "MODES",
    "SUITES",
    "Job",
    "SelectionError",
    "Suite",
    "get_suite",
    "resolve",
    "resolve_profiles",
    "resolve_solvers",
    "split_values",
]

ALL = "all"
MODES = ("replay", "closed_loop")


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    scenarios: tuple[str, ...]
    solvers: tuple[str, ...] | str  # names, or ALL (every available solver)
    profiles: tuple[str, ...] | str  # names, or ALL
    modes: tuple[str, ...]
    repeats: int
    #: for a tuple of solvers: take those available and skip the rest (a smoke suite
    #: should run on a machine without every library); a user's explicit list never skips.
    skip_unavailable: bool = False
    #: formulation kinds every scenario runs under (``bench.formulations``); empty: each
    #: scenario's own
    formulations: tuple[str, ...] = ()


SUITES: dict[str, Suite] = {
    "paper": Suite(
        name="paper",
        description="the paper's two cases with and without obstacle; every available solver; "
        "profile mid; both modes",
        scenarios=("case_i", "case_i_free", "case_ii", "case_ii_free"),
        solvers=ALL,
        profiles=("mid",),
        modes=MODES,
        repeats=5,
    ),
    "quick": Suite(
        name="quick",
        description="smoke test: case_i, a handful of solvers, profile mid, both modes, one repeat",
        scenarios=("case_i",),
        solvers=("reference", "osqp", "qpsolvers-daqp", "casadi-qrqp", "projection-network"),
        profiles=("mid",),
        modes=MODES,
        repeats=1,
        skip_unavailable=True,
    ),
    "formulations": Suite(
        name="formulations",
        description="the paper cases under fuzzy_weighting, velocity_damper and both; every "
        "available solver; profile mid; both modes",
        scenarios=("case_i", "case_ii"),
        solvers=ALL,
        profiles=("mid",),
        modes=MODES,
        repeats=5,
        formulations=("fuzzy_weighting", "velocity_damper", "both"),
    ),
}


@dataclass(frozen=True, order=True)
class Job:
    scenario: str
    mode: str
    profile: str
    solver: str

    @property
    def job_id(self) -> str:
        return f"{self.scenario}/{self.solver}/{self.profile}/{self.mode}"

    @classmethod
    def from_id(cls, job_id: str) -> "Job":
        scenario, solver, profile, mode = job_id.split("/")
        return cls(scenario=scenario, mode=mode, profile=profile, solver=solver)


def get_suite(name: str) -> Suite:
    if name not in SUITES:
        raise SelectionError(f"unknown suite {name!r}; valid: {', '.join(SUITES)}")
    return SUITES[name]


def split_values(values: Iterable[str] | None) -> list[str] | None:
    """Accept repeated options and comma-separated lists alike."""
    if values is None:
        return None
    out = [v.strip() for item in values for v in item.split(",") if v.strip()]
    return out or None


def _check(kind: str, chosen: Sequence[str], valid: Sequence[str]) -> None:
    bad = [c for c in chosen if c not in valid]
    if bad:
        raise SelectionError(
            f"unknown {kind} {', '.join(map(repr, bad))}; valid: {', '.join(valid)}"
        )


def resolve_solvers(chosen: Sequence[str] | str, skip_unavailable: bool = False) -> list[str]:
    avail = solvers.available()
    if chosen == ALL or list(chosen) == [ALL]:
        return avail
    missing = [c for c in chosen if c not in avail]
    if skip_unavailable:
        return [c for c in chosen if c in avail]
    if missing:
        unavail = solvers.unavailable()
        known = [m for m in missing if m in unavail]
        if known:
            m = known[0]
            raise SelectionError(f"solver {m!r} is not available here: {unavail[m]}")
        raise SelectionError(
            f"unknown solver {', '.join(map(repr, missing))}; valid: {', '.join(avail)} (or all)"
        )
    return list(dict.fromkeys(chosen))


def resolve_profiles(chosen: Sequence[str] | str) -> list[str]:
    valid = sorted(solvers.profiles())
    if chosen == ALL or list(chosen) == [ALL]:
        return valid
    _check("profile", chosen, valid + [ALL])
    return list(dict.fromkeys(chosen))


def resolve(
    suite: str = "paper",
    scenarios: Iterable[str] | None = None,
    solver_names: Iterable[str] | None = None,
    profiles: Iterable[str] | None = None,
    modes: Iterable[str] | None = None,
    valid_scenarios: Sequence[str] = (),
) -> list[Job]:
    """The sorted job list for ``suite`` with any list replaced by the caller's.

    ``valid_scenarios``: the scenario names that can be loaded (shipped names, and any
    scenario file the caller already loaded). Raises ``SelectionError``.
    """
    s = get_suite(suite)
    scen = split_values(scenarios) or list(s.scenarios)
    _check("scenario", scen, list(valid_scenarios))
    explicit_solvers = split_values(solver_names)
    names = resolve_solvers(
        explicit_solvers or s.solvers, skip_unavailable=s.skip_unavailable and not explicit_solvers
    )
    if not names:
        raise SelectionError(
            f"suite {suite!r}: none of its solvers is available here; available: "
            f"{', '.join(solvers.available())}"
        )
    profs = resolve_profiles(split_values(profiles) or s.profiles)
    mds = split_values(modes) or list(s.modes)
    _check("mode", mds, list(MODES))
    jobs = {
        Job(sc, md, pr, so)
        for sc in dict.fromkeys(scen)
        for md in dict.fromkeys(mds)
        for pr in profs
        for so in names
    }
    return sorted(jobs)
