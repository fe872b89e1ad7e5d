"""The report's two success criteria side by side: this project's and qpbenchmark's.

This project's pass test (``bench.results.metrics.passed``) holds a step's answer against the
exact reference: max |u - u_ref| and the equality, bound and row residuals within the
profile's tolerance. qpbenchmark's (``bench.results.qpb_criterion``, from the steps table's
``qpb_success``) needs no reference: the library reported success and the primal residual,
dual residual and duality gap computed from its own multipliers are each below
qpbenchmark's thresholds for the profile. Per (profile, mode) and solver the section gives
both rates over the same steps, how many steps each criterion alone passes, and the
largest dual residual and duality gap; then the steps where the two verdicts differ, each
direction in its own table (at most ``MAX_LISTED / 2`` each, with the count).

A step whose solver returned a vector but no multipliers cannot be judged by qpbenchmark's
criterion (``qpb_success`` null): its rate is over the judged steps and the table says how
many were. Results stored before the duals were logged have no such column and get no
section.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from bench.results.qpb_criterion import thresholds
from bench.results.reader import Results

from ..document import Block, Heading, Para, Table
from ..formats import NA, count, pct, sci
from ..writer import Writer

#: the most disagreeing steps listed, half per direction (the counts of all are given)
MAX_LISTED = 40

_KEYS = ["scenario", "solver", "profile", "mode", "step"]


def _judged(steps: pd.DataFrame) -> pd.DataFrame:
    """One row per (run, step): its first repeat, with ``qpb`` (True / False / NaN)."""
    s = steps.sort_values(_KEYS + ["repeat"]).drop_duplicates(_KEYS, keep="first")
    qpb = s["qpb_success"].map(lambda v: np.nan if v is None or v is pd.NA else float(bool(v)))
    return s.assign(qpb=qpb.astype(float)).reset_index(drop=True)


def rates(steps: pd.DataFrame) -> pd.DataFrame:
    """Per (profile, mode, solver): ``steps``, ``ref_rate`` (fraction that passed),
    ``judged`` (steps with a qpbenchmark verdict), ``qpb_rate`` (fraction of the judged
    that succeed by it; NaN when none), ``only_ref`` / ``only_qpb`` (judged steps that
    pass by one criterion alone), ``max_dual_residual`` and ``max_duality_gap``; over the
    first repeat of each step."""
    s = _judged(steps)
    if s.empty:
        return pd.DataFrame()
    judged = s["qpb"].notna()
    passed = s["passed"].astype(bool)
    out = (
        s.assign(
            _j=judged,
            _ref=passed.astype(float),
            _only_ref=(judged & passed & (s["qpb"] == 0.0)).astype(int),
            _only_qpb=(judged & ~passed & (s["qpb"] == 1.0)).astype(int),
        )
        .groupby(["profile", "mode", "solver"], sort=True, observed=True)
        .agg(
            steps=("step", "size"),
            ref_rate=("_ref", "mean"),
            judged=("_j", "sum"),
            qpb_rate=("qpb", "mean"),
            only_ref=("_only_ref", "sum"),
            only_qpb=("_only_qpb", "sum"),
            max_dual_residual=("dual_residual", "max"),
            max_duality_gap=("duality_gap", "max"),
        )
    )
    return out.reset_index()


def disagreements(steps: pd.DataFrame) -> pd.DataFrame:
    """The (run, step) rows (first repeat) whose two verdicts differ, the largest
    ``err_u`` first."""
    s = _judged(steps)
    if s.empty:
        return s
    differ = s["qpb"].notna() & (s["passed"].astype(float) != s["qpb"])
    return s[differ].sort_values("err_u", ascending=False, na_position="last")


def _threshold_text(profile: str) -> str:
    t = thresholds(profile)
    if t is None:
        return f"{profile}: no qpbenchmark thresholds"
    return (
        f"`{profile}` -> qpbenchmark `{t.settings}`: primal < {t.primal:g}, dual < "
        f"{t.dual:g}, gap < {t.gap:g}"
    )


def _primal(x: Any) -> float:
    """qpbenchmark's primal residual of one steps row: the largest violation."""
    return max(float(x.eq_residual), float(x.bound_violation), float(x.ineq_violation))


def _verdict(v: Any) -> str:
    return NA if v is None or (isinstance(v, float) and np.isnan(v)) else ("pass" if v else "fail")


def blocks(res: Results) -> list[Block]:
    """The section's blocks (empty for results without the ``qpb_success`` column)."""
    steps = res.steps
    if steps.empty or "qpb_success" not in steps or steps["qpb_success"].isna().all():
        return []
    r = rates(steps)
    blocks: list[Block] = [
        Heading(2, "Success by qpbenchmark's criterion"),
        Para(
            "Two verdicts on the same steps. *Reference*: this project's pass test, the "
            "answer within the profile's tolerance of the exact reference (max |u - u_ref|) "
            "and feasible to it. *qpbenchmark*: the criterion of qpbenchmark, the reference "
            "QP benchmark, which needs no reference answer: the library reported success "
            "and the primal residual, the dual residual and the duality gap computed from "
            "the solver's own multipliers are each below its thresholds ("
            + "; ".join(_threshold_text(p) for p in sorted(set(r["profile"])))
            + "; bench/results/qpb_criterion.toml cites where qpbenchmark sets them). A step "
            "without multipliers is not judged by it. *Only ref* / *only qpb*: steps that "
            "pass by one criterion alone (first repeat of each step)."
        ),
    ]
    for (profile, mode), g in r.groupby(["profile", "mode"], sort=True):
        rows = [
            [
                str(x.solver),
                count(x.steps),
                pct(x.ref_rate),
                pct(x.qpb_rate),
                f"{count(x.judged)}/{count(x.steps)}",
                count(x.only_ref),
                count(x.only_qpb),
                sci(x.max_dual_residual),
                sci(x.max_duality_gap),
            ]
            for x in g.sort_values(["qpb_rate", "ref_rate"], ascending=False).itertuples()
        ]
        blocks.append(
            Table(
                f"Success rates, reference vs qpbenchmark criterion ({profile}, {mode})",
                [
                    "solver",
                    "steps",
                    "reference",
                    "qpbenchmark",
                    "judged",
                    "only ref",
                    "only qpb",
                    "max dual residual",
                    "max duality gap",
                ],
                rows,
            )
        )
    d = disagreements(steps)
    if d.empty:
        blocks.append(Para("The two criteria agree on every judged step."))
        return blocks
    only_qpb = d[~d["passed"].astype(bool)]
    only_ref = d[d["passed"].astype(bool)].sort_values(
        "dual_residual", ascending=False, na_position="last"
    )
    for part, what in (
        (only_qpb, "qpbenchmark's criterion passes, the reference fails (largest error first)"),
        (
            only_ref,
            "the reference passes, qpbenchmark's criterion fails (largest dual residual first)",
        ),
    ):
        if part.empty:
            continue
        listed = part.head(MAX_LISTED // 2)
        blocks.append(
            _disagreement_table(listed, f"Steps where {what}: {len(listed)} of {len(part)} listed")
        )
    return blocks


def _disagreement_table(listed: pd.DataFrame, title: str) -> Table:
    return Table(
        title,
        [
            "scenario",
            "solver",
            "profile",
            "mode",
            "step",
            "reference",
            "qpbenchmark",
            "max |u - u_ref|",
            "primal residual",
            "dual residual",
            "duality gap",
        ],
        [
            [
                str(x.scenario),
                str(x.solver),
                str(x.profile),
                str(x.mode),
                count(x.step),
                _verdict(bool(x.passed)),
                _verdict(x.qpb),
                sci(x.err_u),
                sci(_primal(x)),
                sci(x.dual_residual),
                sci(x.duality_gap),
            ]
            for x in listed.itertuples()
        ],
        align=["l", "l", "l", "l"] + ["r"] * 7,
    )


def section(w: Writer) -> None:
    """The section's builder for ``bench.report.build.SECTIONS`` (``w``: the writer)."""
    w.add(*blocks(w.res))
