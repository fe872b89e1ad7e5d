"""The report's section on the fitted readings: the paper's claims under the shipped and
the fitted reading side by side, and the robustness study of each fit.

The fitted scenarios' trajectories come from the results folder alone (the reference-
driven run a replay job stores): a report is a function of its folder, so where the
folder lacks one the section names the missing trajectories and the command whose run
stores them, and judges the other cases. The robustness tables are read from every
``RESULTS_DIR/fit/<name>/robustness.csv``, written by ``python -m bench fit ... --out
RESULTS_DIR/fit/<name>``, when present.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from bench.results.claims import Claim, Verdict

from ...fit.fitted import FITTED_FILE, Fitted, judge, load_fitted
from ..document import Block, Heading, Para, Table
from ..writer import Writer

#: where ``section`` looks for robustness tables, below the results folder
FIT_DIR = "fit"


def missing_trajectories(res: Any, fitted: list[Fitted]) -> list[str]:
    """The fitted scenarios (and free twins) of ``fitted`` whose reference-driven
    trajectory the results folder does not hold, in ``fitted``'s order."""
    names = [n for f in fitted for n in (f.scenario, f.free)]
    return [n for n in names if res.trajectory(n) is None]


def missing_text(res: Any, missing: list[str], results_dir: Path) -> str:
    """Which trajectories are missing and the command that stores them: the same run with
    the fitted scenarios added (the report simulates nothing itself)."""
    suite = (res.meta.get("plan") or {}).get("suite") or "paper"
    scenarios = ",".join(dict.fromkeys([*res.scenario_names, *missing]))
    return (
        "Not judged under the fitted reading: this results folder holds no "
        "reference-driven trajectory of "
        + ", ".join(f"`{n}`" for n in missing)
        + " (the report reads the folder and simulates nothing). A run with them stores it: "
        f"`python -m bench run --suite {suite} --scenario {scenarios} --out "
        f"{Path(results_dir).name}_fit`, then `python -m bench report` on that folder."
    )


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
    cases_judged = {v.claim.scenario.removesuffix("_free") for v in shipped if v.match is not None}
    wanted = [f for f in fitted if f.case in cases_judged]
    missing = missing_trajectories(res, wanted)
    ready = [f for f in wanted if f.scenario not in missing and f.free not in missing]
    fit_verdicts = {v.claim.id: v for v in judge(mine, res.trajectory, ready)} if ready else {}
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
    ]
    if missing:
        blocks.append(Para(missing_text(res, missing, results_dir)))
    if rows:
        blocks.append(
            Table(
                f"Claims under the shipped reading ({held[0]} of {len(rows)} hold) and the "
                f"fitted one ({held[1]} of {len(rows)})",
                ["id", "claim", "shipped", "fitted: measured", "fitted"],
                rows,
                ["l", "l", "l", "l", "l"],
            )
        )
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
