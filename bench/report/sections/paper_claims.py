"""The paper's claims (``bench.report.claims``, ``claims.toml``) judged on the
reference-driven run and on each solver's own closed loop."""

from __future__ import annotations

from ..document import Heading, Para, Table
from ..writer import Writer, display_path


def section(w: Writer) -> None:
    """The claims table and the same claims on every solver's closed loop."""
    res = w.res
    claim_file, cl = w.claims_file, w.claim_list
    w.add(
        Heading(2, "The paper's claims"),
        Para(
            "Each sentence of the paper's reported behaviour (section 4, Figs 4-7) as a "
            "check on the "
            "reference-driven run (the exact solver's closed loop). Definitions and "
            "tolerances: "
            f"`{display_path(claim_file)}`. Links and joints are numbered from 1 as in the "
            "paper."
        ),
    )
    verdicts = w.verdicts
    rows = [
        [v.claim.id, v.claim.scenario, v.claim.text, v.measured, v.match_text] for v in verdicts
    ]
    held = sum(v.match is True for v in verdicts)
    judged = sum(v.match is not None for v in verdicts)
    w.add(
        Table(
            f"Reported behaviour vs simulation (reference-driven run): {held} of {judged} "
            "judged claims hold",
            ["id", "scenario", "claim", "measured", "match?"],
            rows,
            ["l", "l", "l", "l", "l"],
            anchor=w.anchors["claims"],
        )
    )
    # the same claims on every solver's own closed loop
    cl_jobs = res.closed_loop(table="jobs")[["solver", "profile"]].drop_duplicates()
    rows = []
    for solver, profile in sorted(cl_jobs.itertuples(index=False)):
        vs = w.judge(cl, lambda s: res.trajectory(s, solver, profile, "closed_loop"))
        ok = [v.claim.id for v in vs if v.match is True]
        bad = [v.claim.id for v in vs if v.match is False]
        na = [v.claim.id for v in vs if v.match is None]
        rows.append(
            [
                solver,
                profile,
                f"{len(ok)} of {len(ok) + len(bad)}",
                ", ".join(bad) or "none",
                str(len(na)),
            ]
        )
    if rows:
        w.add(
            Table(
                "The same claims on each solver's own closed loop",
                ["solver", "profile", "hold", "do not hold", "n/a"],
                rows,
                ["l", "l", "r", "l", "r"],
            )
        )
