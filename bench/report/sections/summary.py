"""The report's first section: the findings (each computed from the results, with a link
to its detail), the solver groups, and the solvers at a glance per profile."""

from __future__ import annotations

from .. import aggregate, findings, hosts
from ..document import Bullets, Heading, Para
from ..writer import Writer, display_path


def section(w: Writer) -> None:
    """Findings, solver groups and the solvers at a glance (one table per profile)."""
    res = w.res
    w.findings = findings.compute(res, w.groups, w.verdicts, w.anchors)
    fo: dict[str, dict[str, int]] = {
        p: findings.false_optima(res, p, "").values["false_optima"] for p in res.profiles
    }
    w.add(
        Heading(2, "Findings"),
        *hosts.mixed_cpu_blocks(res),  # a ranking across CPU models says so first
        Bullets([findings.as_text(f) for f in w.findings]),
        Para(
            "Solver groups (method class of each library solver's backend, "
            f"`{display_path(w.groups.source)}`): "
            + "; ".join(f"**{g}** {len(v)}" for g, v in w.by_group.items())
            + "."
        ),
        _registry_note(res.unrecorded_families),
    )
    for p in res.profiles:
        w.add(
            aggregate.overview(
                res,
                p,
                w.groups,
                w.anchors["solvers"] if p == res.profiles[0] else f"solvers-{p}",
                fo[p],
            )
        )


def _registry_note(unrecorded: list[str]) -> Para | None:
    """One line when meta.json records no family for some solvers (a folder written
    before it did): their groups come from the registry of the machine writing the
    report, so for them the report is not a function of the folder alone."""
    if not unrecorded:
        return None
    return Para(
        f"meta.json records no solver family for {len(unrecorded)} of this run's solvers "
        "(a folder written before it did): their groups come from the solver registry of "
        "the machine writing this report."
    )
