"""The report is a function of its results folder: solver families come from meta.json
(recorded at run time), the registry only for folders written before it recorded them;
the fit section simulates nothing and names the trajectories a folder lacks."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pandas as pd
import pytest

import scenarios
import solvers
from bench.errors import ReportError
from bench.fit.fitted import load_fitted
from bench.report import groups
from bench.report.document import Block, to_markdown
from bench.report.sections import fit, summary
from bench.results import claims, meta
from bench.results.reader import Results


def _results(solver_meta: dict[str, Any], names: list[str]) -> Results:
    jobs = pd.DataFrame({"solver": names, "mode": "replay", "profile": "mid"})
    empty = jobs.iloc[:0]
    return Results(Path("."), {"solvers": solver_meta}, jobs, empty, empty, empty)


# ---------------------------------------------------------------- meta.json's families


def test_meta_json_records_each_solvers_family_as_the_registry_declares_it() -> None:
    names = ["reference", "osqp", *solvers.names(family="network")[:1]]
    got = meta.solver_descriptions(names)
    assert {n: got[n]["family"] for n in names} == {n: solvers.family_of(n) for n in names}
    assert {"exact", "library", "network"} == {got[n]["family"] for n in names}


def test_meta_json_schema_refuses_a_family_that_is_not_text() -> None:
    m = {
        "command": [],
        "python": "3",
        "platform": "p",
        "cpu_model": "c",
        "packages": {},
        "solvers": {"osqp": {"how": "h", "family": 3, "packages": [], "settings": {}}},
        "unavailable_solvers": {},
        "profiles": {},
        "scenarios": {},
        "timing_notes": [],
    }
    with pytest.raises(ReportError, match="solvers.osqp.family"):
        meta.validate(m, "meta.json", ReportError)


def test_the_recorded_family_wins_over_the_registry() -> None:
    # a folder whose run knew "osqp" as a network: the report groups it so, whatever the
    # registry of the machine writing the report says
    res = _results({"osqp": {"family": "network"}, "reference": {"family": "exact"}}, ["osqp"])
    g = groups.load_groups().with_families(res.solver_families)
    assert g.group_of("osqp") == groups.NETWORK
    assert groups.load_groups().group_of("osqp") != groups.NETWORK
    assert "osqp" in res.networks
    assert res.unrecorded_families == []


def test_an_older_folder_falls_back_to_the_registry_and_says_so() -> None:
    res = _results({"osqp": {"how": "h"}}, ["osqp", "reference"])
    assert res.solver_families == {}
    assert res.unrecorded_families == ["osqp", "reference"]
    g = groups.load_groups().with_families(res.solver_families)
    assert g.group_of("reference") == groups.EXACT  # from this machine's registry
    note = summary._registry_note(res.unrecorded_families)
    assert note is not None and "registry" in note.text and "2 of" in note.text
    assert summary._registry_note([]) is None


# ---------------------------------------------------------------- fit: no simulation


def _fit_blocks(monkeypatch: pytest.MonkeyPatch, have: set[str]) -> list[Block]:
    """The fit section of a quick run on ``case_i`` whose shipped claims were judged and
    whose folder holds the reference trajectories of ``have`` only."""

    def no_simulation(*_a: Any, **_k: Any) -> None:
        raise AssertionError("the report simulated a scenario")

    monkeypatch.setattr(scenarios, "simulate", no_simulation)
    frame = pd.DataFrame({"step": [0], "t": [0.0]})
    res = SimpleNamespace(
        trajectory=lambda name, *a: frame if name in have else None,
        meta={"plan": {"suite": "quick"}},
        scenario_names=["case_i"],
    )
    cl = [c for c in claims.load_claims() if c.scenario == "case_i"]
    shipped = [claims.Verdict(c, "x", True) for c in cl]
    return fit.blocks(res, cl, shipped, Path("/somewhere/q"))


def test_a_missing_fitted_trajectory_is_named_with_the_command_that_stores_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    md = to_markdown(_fit_blocks(monkeypatch, have=set()))
    case_i = next(f for f in load_fitted() if f.case == "case_i")
    assert f"`{case_i.scenario}`, `{case_i.free}`" in md
    assert (
        f"python -m bench run --suite quick --scenario case_i,{case_i.scenario},{case_i.free} "
        "--out q_fit" in md
    )
    assert "fitted: measured" not in md  # no table of claims judged on nothing


def test_with_its_trajectories_a_fitted_case_is_judged_and_nothing_is_missing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    case_i = next(f for f in load_fitted() if f.case == "case_i")
    seen: list[list[str]] = []

    def judge(mine: list[claims.Claim], trajectory: Any, ready: list[Any]) -> list[Any]:
        seen.append([f.case for f in ready])
        assert trajectory(case_i.scenario) is not None  # the folder's own trajectory
        return [claims.Verdict(c, "fitted value", False) for c in mine]

    monkeypatch.setattr(fit, "judge", judge)
    md = to_markdown(_fit_blocks(monkeypatch, have={case_i.scenario, case_i.free}))
    assert seen == [["case_i"]]
    assert "Not judged under the fitted reading" not in md
    assert "fitted: measured" in md and "fitted value" in md
