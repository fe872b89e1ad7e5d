"""Where a tolerance profile sets a solver looser than the library's own default.

One table per report: for every solver of the run with recorded library defaults
(``[defaults."SOLVER"]`` in ``solvers/profiles.toml``) and every profile of the run, each
parameter the profile writes looser (larger) than the default, the default's source, and
whether the profile's ``keep_stricter_default`` rule kept the default
(``solvers.profiles.looser_settings``). The comparison is of the profile file as it is
now; the settings the run itself used are in the tolerance-mapping table beside it (a run
made before the rule existed ran at the written values).
"""

from __future__ import annotations

from bench.results.reader import Results
from solvers.profiles import get, library_defaults, looser_settings

from .document import Table


def _offline(source: str) -> str:
    """A citation as plain text: the report opens offline and links to nothing outside, so
    an address is written without its scheme (``osqp.org/docs/...``)."""
    return source.replace("https://", "").replace("http://", "")


def looser_table(res: Results) -> Table:
    """Solver, profile, parameter, the profile's value, the library default, what ran
    (``kept default`` or ``looser``, and whether this run's recorded setting matches) and
    the default's source; rows sorted by solver, profile, parameter."""
    defaults = library_defaults()
    recorded = res.meta.get("solvers", {})
    names = sorted(set(res.jobs["solver"]))
    rows = []
    for name in names:
        for profile in res.profiles:
            for loose in looser_settings(name, profile):
                ran = recorded.get(name, {}).get("settings", {}).get(profile, {}).get(loose.param)
                verdict = "kept default" if loose.kept_default else "looser"
                if ran is not None and ran != (
                    loose.default if loose.kept_default else loose.profile_value
                ):
                    verdict += f" (this run: {ran:.3g})"
                rows.append(
                    [
                        name,
                        profile,
                        loose.param,
                        f"{loose.profile_value:.3g}",
                        f"{loose.default:.3g}",
                        verdict,
                        _offline(loose.source),
                    ]
                )
    untracked = [n for n in names if n not in defaults and n != "reference"]
    rules = ", ".join(
        f"{p} {'keeps' if get(p).keep_stricter_default else 'does not keep'} stricter defaults"
        for p in res.profiles
    )
    note = (
        "A profile writes every tolerance parameter at its tolerance; where the library's own "
        "default is stricter (smaller), the rule `keep_stricter_default` of solvers/profiles.toml "
        f"keeps the default ({rules}). No row: every setting of the profile is at least as "
        "strict as the default. Defaults not recorded (never compared): "
        + (", ".join(untracked) or "none")
        + "."
    )
    return Table(
        f"Profile settings looser than the library's default: {len(rows)}",
        ["solver", "profile", "parameter", "profile value", "library default", "ran", "source"],
        rows,
        ["l", "l", "l", "r", "r", "l", "l"],
        note,
        anchor="looser-than-default",
    )
