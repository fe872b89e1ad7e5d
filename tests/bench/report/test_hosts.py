"""bench.report.hosts: a report says when its timings come from more than one CPU model."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from bench.report.document import Para, Table
from bench.report.hosts import mixed_cpu_blocks, timing_cpu_models
from bench.results.reader import Results


def _results(rows: list[dict], meta: dict) -> Results:
    jobs = pd.DataFrame(rows)
    empty = pd.DataFrame()
    return Results(Path("."), meta, jobs, empty, empty, empty)


def _job(solver: str, host: str, timing: bool = True, outcome: str = "done") -> dict:
    return {"solver": solver, "host": host, "timing": timing, "outcome": outcome}


CLUSTER = {
    "cluster": {
        "engine": "dask",
        "hosts": {"a": {"cpu_model": "Xeon X"}, "b": {"cpu_model": "EPYC Y"}},
    }
}


def test_two_cpu_models_are_flagged_with_their_hosts_and_jobs():
    res = _results([_job("osqp", "a"), _job("daqp", "b"), _job("daqp", "a")], CLUSTER)
    models = timing_cpu_models(res).set_index("cpu_model")
    assert models.loc["Xeon X", "jobs"] == 2 and models.loc["EPYC Y", "hosts"] == "b"
    para, table = mixed_cpu_blocks(res)
    assert isinstance(para, Para) and "2 CPU models" in para.text
    assert isinstance(table, Table) and len(table.rows) == 2


def test_one_model_or_accuracy_only_jobs_elsewhere_say_nothing():
    # the second host ran only accuracy-only (and failed) jobs: no timing comes from it
    rows = [_job("osqp", "a"), _job("daqp", "b", timing=False), _job("x", "b", outcome="crashed")]
    assert mixed_cpu_blocks(_results(rows, CLUSTER)) == []


def test_a_folder_without_cluster_or_host_is_one_machine():
    res = _results([{"solver": "osqp", "timing": True, "outcome": "done"}], {"cpu_model": "Xeon X"})
    models = timing_cpu_models(res)
    assert list(models["cpu_model"]) == ["Xeon X"] and mixed_cpu_blocks(res) == []


def test_a_resume_on_another_host_counts_that_hosts_model():
    meta = {
        "cluster": {"hosts": {"a": {"cpu_model": "Xeon X"}}},
        "resumed": [{"cluster": {"hosts": {"c": {"cpu_model": "Apple M"}}}}],
    }
    res = _results([_job("osqp", "a"), _job("osqp", "c"), _job("osqp", "zz")], meta)
    assert set(timing_cpu_models(res)["cpu_model"]) == {"Xeon X", "Apple M", "unknown"}
