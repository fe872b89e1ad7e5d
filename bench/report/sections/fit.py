"""The report's section on the fitted readings (issue 18): the paper's claims under the
shipped and the fitted reading side by side, and the robustness study of each fit.

The fitted scenarios' trajectories come from the run when it holds them (reference,
closed loop); otherwise they are simulated here with the exact reference solver (two
closed loops per case, about a second), so the paper suite need not run every solver on
them. The robustness tables are read from every ``RESULTS_DIR/fit/<name>/robustness.csv``,
written by ``python -m bench fit ... --out RESULTS_DIR/fit/<name>``, when present.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from ...fit.fitted import FITTED_FILE, judge, load_fitted
from ..claims import Claim, Verdict
from ..document import Block, Heading, Para, Table
from ..writer import Writer

#: where ``section`` looks for robustness tables, below the results folder
FIT_DIR = "fit"


#: reference runs of shipped fitted scenarios, by (name, content sha256): one per process
_SIMULATED: dict[tuple[str, str], pd.DataFrame] = {}


def _simulated(name: str) -> pd.DataFrame | None:
    """The reference closed loop of shipped scenario ``name`` (lean frame), or None."""
    import scenarios
    import solvers
    from scenarios.catalog import content_sha256

    from ...fit.search import lean_frame

    try:
        key = (name, content_sha256(name))
        if key not in _SIMULATED:
            sc = scenarios.load(name)
            _SIMULATED[key] = lean_frame(scenarios.simulate(sc, solvers.make("reference")))
    except scenarios.ScenarioError:
        return None
    return _SIMULATED[key]


def _trajectory(res: Any) -> Any:
    def get(name: str) -> pd.DataFrame | None:
        tr = res.trajectory(name)
        return _simulated(name) if tr is None else tr

    return get


def blocks(res: Any, claims: list[Claim], shipped: list[Verdict], results_dir: Path) -> list[Block]:
    """Blocks of the section; empty when the run judges none of the fitted cases."""
    fitted = load_fitted()
    cases = {f.case for f in fitted}
    if not any(
        v.claim.scenario.removesuffix("_free") in cases and v.match is not None for v in shipped
    ):
        return []
    # only the claims this run judges on the shipped reading, side by side
    judged = {v.claim.id for v in shipped if v.match is not None}
    mine = [c for c in claims if c.id in judged]
    fit_verdicts = {v.claim.id: v for v in judge(mine, _trajectory(res), fitted)}
    rows = []
    for v in shipped:
        fv = fit_verdicts.get(v.claim.id)
        if fv is None:
            continue
        rows.append([v.claim.id, v.claim.text, v.match_text, fv.measured, fv.match_text])
    held = [sum(r[i] == "yes" for r in rows) for i in (2, 4)]
    blocks: list[Block] = [
        Heading(2, "The paper's claims under the fitted readings"),
        Para(
            "The same claims judged on the best-supported reading of each case found by "
            "`python -m bench fit` ("
            + "; ".join(f"`{f.scenario}` / `{f.free}`: {f.search}" for f in fitted)
            + f"; recorded in `bench/fit/{FITTED_FILE.name}`). docs/MODEL.md, "
            '"Fitting the open readings", says what the fit means for the missing figures '
            "and gap 1."
        ),
        Table(
            f"Claims under the shipped reading ({held[0]} of {len(rows)} hold) and the fitted "
            f"one ({held[1]} of {len(rows)})",
            ["id", "claim", "shipped", "fitted: measured", "fitted"],
            rows,
            ["l", "l", "l", "l", "l"],
        ),
    ]
    for path in sorted((Path(results_dir) / FIT_DIR).glob("*/robustness.csv")):
        t = [
            {str(k): v for k, v in r.items()}
            for r in pd.read_csv(path).fillna("").to_dict("records")
        ]
        blocks.append(
            Table(
                f"Robustness of the fit in {FIT_DIR}/{path.parent.name} (robustness.csv: the "
                "share of plausible readings under which each claim holds, and whether it "
                "survives the perturbations of the best reading)",
                ["claim", "share of readings", "best", "perturbations held", "verdict", "reason"],
                [
                    [
                        f"{r['claim']} {r['text']}",
                        f"{100 * float(r['share']):.0f}%",
                        "yes" if str(r["held_best"]) == "True" else "no",
                        f"{int(r['perturbations_held'])} of {int(r['perturbations'])}",
                        str(r["verdict"]),
                        str(r["reason"]),
                    ]
                    for r in t
                ],
                ["l", "r", "l", "r", "l", "l"],
            )
        )
    return blocks


def section(w: Writer) -> None:
    """The claims under the fitted readings and their robustness (``build.SECTIONS``)."""
    w.add(*blocks(w.res, w.claim_list, w.verdicts, w.res.path))
