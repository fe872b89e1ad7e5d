"""Solver x scenario-family / size matrices of the replay steps (success, p50; p95 and
max on demand)."""

from __future__ import annotations

from .. import aggregate
from ..document import Details, Heading, Para
from ..writer import Writer


def section(w: Writer) -> None:
    """The matrices per profile; nothing for a run without replay steps."""
    res = w.res
    if res.replay(table="summary").empty:
        return  # replay figures only: a closed-loop run would get tables of dashes
    w.add(
        Heading(2, "By scenario family and size"),
        Para(
            "Replay steps pooled per column (a family: the scenarios of one case or of one "
            "generated family; a size: the scenarios with n joints)."
        ),
    )
    for p in res.profiles:
        w.add(*aggregate.matrices(res, p, w.groups, ["success_rate", "p50_call_time"], "m"))
        w.add(
            Details(
                f"p95 call time, p50 / p95 / max native time by family and size, profile {p}",
                list(
                    aggregate.matrices(
                        res,
                        p,
                        w.groups,
                        ["p95_call_time", "p50_time", "p95_time", "max_time"],
                        "m",
                    )
                ),
            )
        )
