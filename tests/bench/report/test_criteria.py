"""The report's section with the two success criteria side by side (bench.report.criteria)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pandas as pd

from bench.report.document import Table, to_markdown
from bench.report.sections import criteria


def _steps() -> pd.DataFrame:
    """Solver a: 4 steps, both criteria pass 3, step 3 passes only qpbenchmark's; solver b:
    step 0 passes only the reference's, step 1 has no duals (not judged); a repeat of a's
    step 0 that disagrees must not count (first repeat only)."""
    base = dict(
        scenario="s",
        profile="mid",
        mode="replay",
        eq_residual=0.0,
        bound_violation=0.0,
        ineq_violation=0.0,
        duality_gap=1e-9,
    )
    rows = [
        dict(
            solver="a",
            step=k,
            repeat=0,
            passed=k < 3,
            qpb_success=True,
            err_u=1e-4 * (k == 3),
            dual_residual=1e-9,
        )
        for k in range(4)
    ]
    rows.append(
        dict(
            solver="a",
            step=0,
            repeat=1,
            passed=False,
            qpb_success=False,
            err_u=0.0,
            dual_residual=1e-9,
        )
    )
    rows.append(
        dict(
            solver="b",
            step=0,
            repeat=0,
            passed=True,
            qpb_success=False,
            err_u=0.0,
            dual_residual=1e-3,
        )
    )
    rows.append(
        dict(
            solver="b",
            step=1,
            repeat=0,
            passed=True,
            qpb_success=None,
            err_u=0.0,
            dual_residual=math.nan,
        )
    )
    return pd.DataFrame([{**base, **r} for r in rows])


def test_rates_count_each_step_once_and_leave_unjudged_steps_out():
    r = criteria.rates(_steps()).set_index("solver")
    assert r.loc["a", "steps"] == 4 and r.loc["a", "ref_rate"] == 0.75
    assert r.loc["a", "qpb_rate"] == 1.0 and r.loc["a", "only_qpb"] == 1
    assert r.loc["a", "only_ref"] == 0
    assert r.loc["b", "judged"] == 1 and r.loc["b", "qpb_rate"] == 0.0
    assert r.loc["b", "ref_rate"] == 1.0 and r.loc["b", "only_ref"] == 1


def test_the_section_lists_each_direction_of_disagreement():
    blocks = criteria.blocks(SimpleNamespace(steps=_steps()))
    tables = [b for b in blocks if isinstance(b, Table)]
    assert len(tables) == 3  # rates, only-qpb, only-ref
    assert "1 of 1 listed" in tables[1].title and tables[1].rows[0][1] == "a"
    assert tables[1].rows[0][5:7] == ["fail", "pass"]
    assert tables[2].rows[0][1] == "b" and tables[2].rows[0][5:7] == ["pass", "fail"]
    text = to_markdown(blocks)
    assert "mid_accuracy" in text


def test_results_without_the_column_get_no_section():
    steps = _steps().drop(columns=["qpb_success"])
    assert criteria.blocks(SimpleNamespace(steps=steps)) == []
