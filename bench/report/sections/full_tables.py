"""The full solver tables over all scenarios (replay and closed loop, per profile)."""

from __future__ import annotations

from .. import hosts, tables
from ..document import Heading, Para
from ..writer import Writer


def section(w: Writer) -> None:
    """Every per-step problem pooled: the replay and closed-loop tables per profile."""
    res = w.res
    w.add(
        Heading(2, "Full solver tables, all scenarios"),
        Para(
            "Every per-step problem of every scenario pooled: replay tables rank solvers on "
            "the same QPs "
            "(the reference-driven closed loop's sequence); closed-loop tables show what each "
            "solver's own "
            "answers did to the arm."
        ),
        *hosts.mixed_cpu_blocks(res),
    )
    for i, p in enumerate(res.profiles):
        w.add(
            tables.replay_table(res, None, p, note=i == 0),
            tables.closed_loop_table(res, None, p, note=i == 0),
        )
