"""Named suites (data: ``bench/plan/suites.toml``) and the resolution of a selection into jobs.

One job = (scenario, solver, profile, mode). A suite gives the default lists; options on
the command line replace any of them. ``ALL`` means every available solver (or every
profile) at the time the suite is resolved. A suite with a ``family`` runs the scenarios
``scenarios.generate(family, seed, n=n)`` for its seeds and joint counts; one with
``[[suites.NAME.families]]`` tables (``family``, ``seeds``, optional ``n``) does so for
each family with its own seeds and joint counts (``Suite.families``).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import solvers
from bench.errors import SelectionError

__all__ = [
    "ALL",
    "MODES",
    "REPRODUCER_MAX_PATH_ERROR",
    "SUITES",
    "SUITES_FILE",
    "FamilySeeds",
    "Job",
    "JobSet",
    "SelectionError",
    "Suite",
    "get_suite",
    "load_suites",
    "parse_ints",
    "resolve",
    "resolve_profiles",
    "resolve_solvers",
    "split_values",
]

ALL = "all"
MODES = ("replay", "closed_loop")
SUITES_FILE = Path(__file__).with_name("suites.toml")


@dataclass(frozen=True)
class FamilySeeds:
    """One family of a suite: its scenarios are ``generate(family, seed, n=n)`` for every
    seed and every n (empty n: the family draws it)."""

    family: str
    seeds: tuple[int, ...]
    n: tuple[int, ...] = ()


@dataclass(frozen=True)
class JobSet:
    """Jobs a suite runs beside its own lists (``[[suites.NAME.also]]``): these solvers,
    profiles and modes on ``scenarios`` (empty: the suite's; names outside the suite are
    loaded only when no ``--scenario`` is given), e.g. a setting that only some solvers
    take, as a profile, for those solvers alone."""

    solvers: tuple[str, ...]
    profiles: tuple[str, ...]
    modes: tuple[str, ...]
    scenarios: tuple[str, ...] = ()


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
    family: str | None = None  # scenarios generated from this family ...
    seeds: tuple[int, ...] = ()  # ... for these seeds ...
    n: tuple[int, ...] = ()  # ... and joint counts (empty: the family draws n)
    #: formulation kinds every scenario runs under (``bench.plan.formulations``); empty: each
    #: scenario's own
    formulations: tuple[str, ...] = ()
    #: the generated families, each with its seeds and n: ``family``/``seeds``/``n`` as
    #: one entry, or the suite's ``families`` tables; empty for a suite of named scenarios
    families: tuple[FamilySeeds, ...] = ()
    #: seconds per job before its worker is killed and the job recorded ``timed_out``
    #: (``bench run --timeout`` replaces it); None: the command line's default
    timeout: float | None = None
    #: job sets beside the suite's own lists (``JobSet``); an explicit --solver or
    #: --profile replaces them with the suite's lists
    also: tuple[JobSet, ...] = ()

    def __post_init__(self) -> None:
        if self.family is not None and not self.families:  # one family, as before
            object.__setattr__(self, "families", (FamilySeeds(self.family, self.seeds, self.n),))

    def also_scenarios(self) -> list[str]:
        """The scenarios only the ``also`` job sets name (loaded beside the suite's own
        when no ``--scenario`` is given)."""
        named = (n for extra in self.also for n in extra.scenarios)
        return [n for n in dict.fromkeys(named) if n not in self.scenarios]


def parse_ints(text: str, what: str = "--seeds", limit: int | None = None) -> tuple[int, ...]:
    """``"0-4,7"`` -> (0, 1, 2, 3, 4, 7): comma-separated integers >= 0 and ranges a-b;
    with ``limit``, a text naming more than ``limit`` numbers is refused before any range
    is expanded."""
    out: list[int] = []
    for part in (p.strip() for p in str(text).split(",")):
        lo, sep, hi = part.partition("-")
        try:
            a, b = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise SelectionError(
                f"{what} {text!r}: expected integers and ranges like 0-49, comma-separated"
            ) from None
        if a < 0 or b < a:
            raise SelectionError(
                f"{what} {text!r}: {part!r} is not a range low-high of integers >= 0"
            )
        if limit is not None and len(out) + (b - a + 1) > limit:
            raise SelectionError(f"{what} {text!r}: more than {limit} numbers; at most {limit}")
        out.extend(range(a, b + 1))
    return tuple(dict.fromkeys(out))


_SUITE_KEYS: dict[str, type | tuple[type, ...]] = {
    "description": str,
    "scenarios": list,
    "solvers": (list, str),
    "profiles": (list, str),
    "modes": list,
    "repeats": int,
    "skip_unavailable": bool,
    "family": str,
    "seeds": (list, str),
    "n": list,
    "formulations": list,
    "families": list,
    "timeout": (int, float),
    "also": list,
}
_ALSO_KEYS = ("solvers", "profiles", "modes", "scenarios")
_FAMILY_KEYS: dict[str, type | tuple[type, ...]] = {"family": str, "seeds": (list, str), "n": list}


def load_suites(path: Path = SUITES_FILE) -> tuple[dict[str, Suite], float]:
    """The suites of ``path`` and the reproducers' path-error threshold (m).

    Raises ``SelectionError`` naming the file, the key and the value.
    """
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SelectionError(f"{path}: unreadable suites file ({exc})") from None

    def bad(key: str, value: Any, expected: str) -> SelectionError:
        return SelectionError(f"{path}: {key} = {value!r}: expected {expected}")

    threshold = data.get("reproducers", {}).get("max_path_error_mm")
    if not isinstance(threshold, (int, float)) or isinstance(threshold, bool) or threshold <= 0:
        raise bad("reproducers.max_path_error_mm", threshold, "a number > 0")
    out: dict[str, Suite] = {}
    for name, t in data.get("suites", {}).items():
        for key, value in t.items():
            kind = _SUITE_KEYS.get(key)
            if kind is None:
                raise bad(f"suites.{name}.{key}", value, f"one of {sorted(_SUITE_KEYS)}")
            if not isinstance(value, kind) or (isinstance(value, bool) and kind is int):
                raise bad(f"suites.{name}.{key}", value, f"a {kind}")
        for key in ("description", "solvers", "profiles", "modes", "repeats"):
            if key not in t:
                raise bad(f"suites.{name}.{key}", "missing", "a value")
        given = [k for k in ("scenarios", "family", "families") if k in t]
        if len(given) != 1:
            raise bad(f"suites.{name}", sorted(t), "exactly one of scenarios, family or families")
        bad_modes = [m for m in t["modes"] if m not in MODES]
        if bad_modes or t["repeats"] < 1:
            key, val = ("modes", t["modes"]) if bad_modes else ("repeats", t["repeats"])
            raise bad(f"suites.{name}.{key}", val, f"modes in {list(MODES)}, repeats >= 1")
        timeout = t.get("timeout")
        if timeout is not None and (isinstance(timeout, bool) or not timeout > 0):
            raise bad(f"suites.{name}.timeout", timeout, "a number of seconds > 0")
        seeds, ns = _seeds_and_n(path, f"suites.{name}", t)
        fams = _families(path, name, t["families"]) if "families" in t else ()

        def names(v: list[str] | str) -> tuple[str, ...] | str:
            return ALL if v == ALL else tuple(v)

        out[name] = Suite(
            name=name,
            description=t["description"],
            scenarios=tuple(t.get("scenarios", ())),
            solvers=names(t["solvers"]),
            profiles=names(t["profiles"]),
            modes=tuple(t["modes"]),
            repeats=t["repeats"],
            skip_unavailable=t.get("skip_unavailable", False),
            family=t.get("family"),
            seeds=seeds if "family" in t else (),
            n=ns,
            formulations=_kinds(path, name, t.get("formulations", [])),
            families=fams,
            timeout=None if timeout is None else float(timeout),
            also=_also(path, name, t.get("also", [])),
        )
    return out, float(threshold) * 1e-3


def _seeds_and_n(
    path: Path, where: str, t: dict[str, Any]
) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The ``seeds`` (default [0]; a list or a text like ``"0-49"``) and ``n`` of table
    ``t`` at ``where``, checked: seeds >= 0, n >= 2."""
    seeds_value = t.get("seeds", [0])
    try:
        seeds = (
            parse_ints(seeds_value, f"{path}: {where}.seeds")
            if isinstance(seeds_value, str)
            else tuple(int(x) for x in seeds_value)
        )
    except (TypeError, ValueError):
        raise SelectionError(
            f"{path}: {where}.seeds = {seeds_value!r}: expected integers >= 0"
        ) from None
    ns = tuple(t.get("n", []))
    if any(not isinstance(x, int) or isinstance(x, bool) or x < 2 for x in ns) or any(
        x < 0 for x in seeds
    ):
        raise SelectionError(
            f"{path}: {where} = { ({'n': ns, 'seeds': seeds})!r}: expected n >= 2 and seeds >= 0"
        )
    return seeds, ns


def _families(path: Path, suite: str, tables: list[Any]) -> tuple[FamilySeeds, ...]:
    """A suite's ``[[families]]`` tables: each a known family (planar or spatial) with its
    seeds and n; no family twice; at least one."""
    from scenarios import families, spatial_families

    known = families() + spatial_families()
    out: list[FamilySeeds] = []
    if not tables:
        raise SelectionError(
            f"{path}: suites.{suite}.families = []: expected at least one family table"
        )
    for i, t in enumerate(tables):
        where = f"suites.{suite}.families[{i}]"
        if not isinstance(t, dict):
            raise SelectionError(f"{path}: {where} = {t!r}: expected a table")
        for key, value in t.items():
            kind = _FAMILY_KEYS.get(key)
            if kind is None:
                raise SelectionError(
                    f"{path}: {where}.{key} = {value!r}: expected one of {sorted(_FAMILY_KEYS)}"
                )
            if not isinstance(value, kind):
                raise SelectionError(f"{path}: {where}.{key} = {value!r}: expected a {kind}")
        fam = t.get("family")
        if fam not in known:
            raise SelectionError(f"{path}: {where}.family = {fam!r}: expected one of {known}")
        if any(f.family == fam for f in out):
            raise SelectionError(f"{path}: {where}.family = {fam!r}: expected each family once")
        seeds, ns = _seeds_and_n(path, where, t)
        out.append(FamilySeeds(fam, seeds, ns))
    return tuple(out)


def _also(path: Path, suite: str, tables: list[Any]) -> tuple[JobSet, ...]:
    """A suite's ``[[also]]`` tables: each a non-empty list of solver names, of profile
    names and of modes, and optionally of scenarios: the suite's (narrowed by ``--scenario``
    like its own) or others, which run only when no ``--scenario`` is given (every name is
    checked when the suite is resolved, as its own)."""
    out = []
    for i, t in enumerate(tables):
        where = f"suites.{suite}.also[{i}]"
        if not isinstance(t, dict):
            raise SelectionError(f"{path}: {where} = {t!r}: expected a table")
        for key in sorted(set(t) - set(_ALSO_KEYS)):
            raise SelectionError(
                f"{path}: {where}.{key} = {t[key]!r}: expected one of {list(_ALSO_KEYS)}"
            )
        for key in (k for k in _ALSO_KEYS if k in t or k != "scenarios"):
            v = t.get(key)
            if not (isinstance(v, list) and v and all(isinstance(x, str) for x in v)):
                raise SelectionError(
                    f"{path}: {where}.{key} = {v!r}: expected a non-empty list of names"
                )
        bad_modes = [m for m in t["modes"] if m not in MODES]
        if bad_modes:
            raise SelectionError(
                f"{path}: {where}.modes = {t['modes']!r}: expected modes in {list(MODES)}"
            )
        out.append(
            JobSet(
                tuple(t["solvers"]),
                tuple(t["profiles"]),
                tuple(t["modes"]),
                tuple(t.get("scenarios", ())),
            )
        )
    return tuple(out)


def _kinds(path: Path, suite: str, kinds: list[Any]) -> tuple[str, ...]:
    """A suite's ``formulations`` list, each a known kind (``scenarios.FORMULATIONS``)."""
    from scenarios import FORMULATIONS

    bad = [k for k in kinds if k not in FORMULATIONS]
    if bad:
        raise SelectionError(
            f"{path}: suites.{suite}.formulations = {kinds!r}: expected kinds in "
            f"{list(FORMULATIONS)}"
        )
    return tuple(dict.fromkeys(kinds))


SUITES, REPRODUCER_MAX_PATH_ERROR = load_suites()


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
    if not (explicit_solvers or split_values(profiles)):
        for extra in s.also:
            extra_names = resolve_solvers(extra.solvers, skip_unavailable=s.skip_unavailable)
            extra_profs = resolve_profiles(extra.profiles)
            extra_scen = [
                n
                for n in (extra.scenarios or scen)
                if n in scen or (n not in s.scenarios and n in valid_scenarios)
            ]
            jobs |= {
                Job(sc, md, pr, so)
                for sc in dict.fromkeys(extra_scen)
                for md in extra.modes
                if md in mds  # --mode narrows them as it does the suite's own
                for pr in extra_profs
                for so in extra_names
            }
    return sorted(jobs)
