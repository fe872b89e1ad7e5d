"""bench.plan.formulations and ``run --formulation``: every scenario under every kind, the
variants recorded in meta.json and rebuilt by --resume; without the option nothing changes."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

import scenarios
from bench.cli import main as cli
from bench.plan.suites import get_suite
from bench.results import storage
from bench.results.meta import sha256
from bench.results.reader import Results
from tests.bench.fakes import FakeAPI, FakeExact, FakeScenario, registered


@dataclass(frozen=True)
class Form:
    kind: str = "fuzzy_weighting"

    @property
    def variant(self) -> str:  # hard tracking: the variant is the kind
        return self.kind


@dataclass(frozen=True)
class FormScenario(FakeScenario):
    formulation: Form = Form()


class FormAPI(FakeAPI):
    """FakeAPI with the formulation axis: ``with_formulation`` as ``scenarios``' contract
    (name gains ``@kind`` unless the kind is the scenario's own)."""

    def load(self, name: str) -> FormScenario:
        return FormScenario(**dataclasses.asdict(super().load(name)))

    def with_formulation(self, sc: FormScenario, kind: str) -> FormScenario:
        if kind == sc.formulation.kind:
            return sc
        return dataclasses.replace(sc, name=f"{sc.name}@{kind}", formulation=Form(kind))


def run(tmp_path, *argv: str) -> tuple[int, dict]:
    argv = ("run", *argv, "--out", str(tmp_path / "r"), "--quiet")
    args = cli.build_parser().parse_args(list(argv))
    rc = cli.cmd_run(args, list(argv), api=FormAPI(steps=3), log=lambda _: None)
    return rc, json.loads((tmp_path / "r" / "meta.json").read_text())


SELECTION = ("--scenario", "fake_a,fake_b", "--solver", "fake-exact", "--mode", "replay")
SELECTION += ("--repeats", "1", "--warmup", "0")


def test_each_scenario_runs_under_each_kind_and_resume_rebuilds_the_variants(tmp_path):
    with registered(FakeExact):
        rc, meta = run(tmp_path, *SELECTION, "--formulation", "velocity_damper,fuzzy_weighting")
        assert rc == 0
        jobs = meta["plan"]["jobs"]
        assert sorted({j.split("/")[0] for j in jobs}) == [
            "fake_a",  # the scenario's own kind keeps its name
            "fake_a@velocity_damper",
            "fake_b",
            "fake_b@velocity_damper",
        ]
        assert meta["plan"]["formulations"]["fake_b@velocity_damper"] == [
            "fake_b",
            "velocity_damper",
        ]
        assert meta["scenarios"]["fake_a@velocity_damper"]["formulation"] == "velocity_damper"
        assert meta["scenarios"]["fake_a"]["formulation"] == "fuzzy_weighting"
        # drop two ledger rows, as if the run had been killed, then resume from the plan alone
        path = tmp_path / "r" / "jobs.parquet"
        ledger = pq.read_table(path).to_pandas()
        kept = ledger[~ledger["scenario"].str.endswith("@velocity_damper")]
        storage.write_atomic(storage.to_table(storage.JOBS, kept.reset_index(drop=True)), path)
        argv = ["run", "--resume", "--out", str(tmp_path / "r"), "--quiet"]
        rc = cli.cmd_run(
            cli.build_parser().parse_args(argv), argv, api=FormAPI(steps=3), log=lambda _: None
        )
        assert rc == 0
        done = pq.read_table(path).to_pandas()
        assert sorted(done["job_id"]) == sorted(jobs)
        assert (done["outcome"] == "done").all()


def test_without_the_option_a_run_has_no_formulation_axis(tmp_path):
    with registered(FakeExact):
        rc, meta = run(tmp_path, *SELECTION)
    assert rc == 0
    assert "formulations" not in meta["plan"]
    assert sorted({j.split("/")[0] for j in meta["plan"]["jobs"]}) == ["fake_a", "fake_b"]


def test_an_unknown_kind_is_one_line_naming_it(capsys):
    rc = cli.main(["run", "--scenario", "case_i", "--formulation", "barrier"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert "--formulation: unknown kind 'barrier'; valid: fuzzy_weighting" in err[0]


def test_the_report_reader_loads_a_variant_under_its_recorded_kind():
    src = scenarios.load("case_i").source
    meta = {
        "scenarios": {
            "case_i@both": {"source": str(src), "sha256": sha256(src), "formulation": "both"}
        }
    }
    empty = pd.DataFrame()
    res = Results(Path("."), meta, empty, empty, empty, empty)
    sc = res.scenario("case_i@both")
    assert sc.formulation.kind == "both" and sc.name == "case_i@both"


@pytest.mark.parametrize("suite", ["paper", "quick"])
def test_the_existing_suites_have_no_formulation_axis(suite):
    assert get_suite(suite).formulations == ()


def test_the_formulations_suite_covers_every_kind_on_shipped_scenarios():
    s = get_suite("formulations")
    # every kind with hard and soft tracking; the yielding variant is the safety suite's
    hard_and_soft = {v for v in scenarios.FORMULATIONS if not v.endswith("+yield")}
    assert set(s.formulations) == hard_and_soft
    assert "fuzzy_weighting+yield" in get_suite("safety").formulations
    assert set(s.scenarios) <= set(scenarios.names())
