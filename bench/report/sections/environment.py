"""The appendix: environment, settings, package versions, tolerance mapping and the
profile settings looser than the library defaults (``profile_defaults``)."""

from __future__ import annotations

from .. import profile_defaults, tables
from ..document import Bullets, Heading, Para
from ..writer import Writer


def section(w: Writer) -> None:
    """The appendix tables and the timing notes meta.json records."""
    res = w.res
    w.add(
        Heading(2, "Appendix: environment and settings"),
        tables.environment_bullets(res),
        tables.scenarios_table(res),
        tables.solvers_table(res),
        *tables.tolerance_tables(res),
        profile_defaults.looser_table(res),
        tables.packages_table(res),
        tables.unavailable_table(res),
    )
    notes = res.meta.get("timing_notes", [])
    if notes:
        w.add(Para("How times were taken:"), Bullets(list(notes)))
