"""The paper's claims (``bench.results.claims``, ``claims.toml``) judged on the
reference-driven run and on each solver's own closed loop."""

from __future__ import annotations

from bench.results import claims as claims_mod

from ..document import Heading, Para, Table
from ..writer import Writer, display_path


def section(w: Writer) -> None:
    """The claims table and the same claims on every solver's closed loop."""
    res = w.res
    claim_file, cl = w.claims_file, w.claim_list
    run = set(res.scenario_names)

    def holds(name: str) -> bool:
        return name in run and res.is_shipped(name)

    verdicts, absent = claims_mod.split_by_run(w.verdicts, holds)
    foreign = [n for n in claims_mod.claim_scenarios(cl) if n in run and not holds(n)]
    w.add(Heading(2, claims_mod.SECTION))
    if not verdicts:
        # no claim's scenario in the run: one line, not a table of n/a
        w.add(Para(claims_mod.none_held_text(cl, foreign)))
        return
    w.add(
        Para(
            "Each sentence of the paper's reported behaviour (section 4, Figs 4-7) as a "
            "check on the "
            "reference-driven run (the exact solver's closed loop). Definitions and "
            "tolerances: "
            f"`{display_path(claim_file)}`. Links and joints are numbered from 1 as in the "
            "paper."
        ),
    )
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
    if absent:
        w.add(Para(claims_mod.not_in_run_text(absent, foreign)))
    mine = [v.claim for v in verdicts]
    # the same claims on every solver's own closed loop
    cl_jobs = res.closed_loop(table="jobs")[["solver", "profile"]].drop_duplicates()
    rows = []
    for solver, profile in sorted(cl_jobs.itertuples(index=False)):
        vs = w.judge(mine, lambda s: res.trajectory(s, solver, profile, "closed_loop"))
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
