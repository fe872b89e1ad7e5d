"""Batch mode (bench/experiments/batch.py) and its report section (report/sections/batch.py)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

from bench.cli import main as cli
from bench.experiments import batch
from bench.report import figures
from bench.report.build import SECTIONS
from bench.report.document import Heading, Table
from bench.report.sections import batch as report_batch

TINY = dict(n=[3], k=[1, 3], seeds=2, steps=3, baselines=["osqp"], repeats=1)
#: the tiny run: K = 1, 16 at n = 3, 2 steps (1 timed), both workloads, the daqp compiled
#: loop and CasADi's map over qrqp beside the network, osqp looped up to K = 1
KS = (1, 16)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("batch")
    argv = ["batch", "--out", str(out), "--n", "3", "--k", "1,16", "--seeds", "2"]
    argv += ["--steps", "2", "--baselines", "osqp", "--repeats", "1", "--quiet"]
    argv += ["--arena", "daqp,casadi-qrqp", "--threads", "2", "--loop-k-max", "1"]
    assert cli.main(argv) == 0
    return out


def test_one_row_per_workload_n_k_entry_with_the_qps_counted(tiny):
    df = pd.read_csv(tiny / "throughput.csv")
    assert list(df.columns) == list(batch.COLUMNS)
    got = set(zip(df["workload"], df["k"], df["solver"], df["mode"], df["threads"]))
    want = {
        (w, k, s, m, t or batch._threads(s, "mid", k))  # the network's: numba's, or 1
        for w in batch.WORKLOADS
        for k in KS
        for s, m, t in batch_plan()
        if m != "loop" or k == 1  # loops only up to --loop-k-max
    }
    assert got == want
    # step 1 of every episode timed (step 0 sets up): K QPs
    assert (df["qps"] == df["k"]).all()
    assert (df["qps_per_s"] - df["qps"] / df["seconds"]).abs().max() < 1e-6 * df["qps_per_s"].max()
    assert df["ok_share"].between(0, 1).all()
    assert (
        df["wait_policy"].str.startswith("numba layer").all() and df["wait_policy"].nunique() == 1
    )
    # the library's own time where it reports one (daqp), the compiled call of the network's
    # loop, none for CasADi's map (no statistics per problem)
    native = df.set_index(["workload", "k", "solver", "mode", "threads"])["native_us_per_qp"]
    assert (native.xs(("daqp", "compiled"), level=("solver", "mode")) > 0).all()
    assert (native.xs(("projection-network", "loop"), level=("solver", "mode")) > 0).all()
    assert native.xs(("casadi-qrqp", "map"), level=("solver", "mode")).isna().all()


def batch_plan() -> list[tuple[str, str, int]]:
    """The tiny run's entries (solver, mode, threads)."""
    net = "projection-network"
    return [
        (net, "batched", 0),  # 0: the network's own choice
        (net, "materialised", 0),
        (net, "core", 0),
        (net, "loop", 1),
        ("daqp", "compiled", 1),
        ("daqp", "compiled", 2),
        ("casadi-qrqp", "map", 2),
        ("osqp", "loop", 1),
    ]


def test_the_cold_workload_is_the_same_qps_shuffled():
    eps, refs = batch.episodes("scale", 3, 2, 3)
    lock = [[eps[e % 2][t] for e in range(4)] for t in range(3)]
    lock_ref = [[refs[e % 2][t] for e in range(4)] for t in range(3)]
    cold, cold_ref = batch._workload(lock, lock_ref, "cold")
    assert [len(b) for b in cold] == [4, 4, 4]
    flat = [id(q) for b in lock for q in b]
    assert sorted(id(q) for b in cold for q in b) == sorted(flat)
    assert [id(q) for b in cold for q in b] != flat
    # each QP keeps its own reference answer
    where = {id(q): r for b, rb in zip(lock, lock_ref) for q, r in zip(b, rb)}
    assert all(where[id(q)] is r for b, rb in zip(cold, cold_ref) for q, r in zip(b, rb))
    assert batch._workload(lock, lock_ref, "lockstep") == (lock, lock_ref)


def test_goals_are_judged_on_the_rows_given():
    def row(solver, mode, threads, qps, native, n=7, k=4096, workload="lockstep"):
        return dict(
            n=n, k=k, solver=solver, mode=mode, threads=threads, workload=workload,
            qps_per_s=qps, native_us_per_qp=native, us_per_qp=1e6 / qps, ok_share=1.0,
        )  # fmt: skip

    net = "projection-network"
    rows = [
        row(net, "loop", 1, 1e5, 3.0, k=1),
        row("daqp", "loop", 1, 5e4, 1.0, k=1),
        row(net, "batched", 2, 2e6, float("nan")),
        row("daqp", "compiled", 2, 1e6, 0.5),
    ]
    gs = {(g["goal"], g["n"], g["k"]): g for g in batch.goals(pd.DataFrame(rows), net, 2)}
    step = gs[batch.GOAL_STEP, 7, 1]
    assert step["ratio"] == pytest.approx(3.0) and step["met"] is False
    big = gs[batch.GOAL_BATCH, 7, 4096]
    assert big["ratio"] == pytest.approx(2.0) and big["met"] is True
    rows[2] = row(net, "batched", 2, 5e5, float("nan"))
    rows[0] = row(net, "loop", 1, 1e5, 1.5, k=1)
    gs = {g["goal"]: g for g in batch.goals(pd.DataFrame(rows), net, 2)}
    assert gs[batch.GOAL_STEP]["met"] is True and gs[batch.GOAL_BATCH]["met"] is False
    # on other threads the daqp floor is not in the rows: not judged, and said why
    (other,) = [g for g in batch.goals(pd.DataFrame(rows), net, 4) if g["goal"] == batch.GOAL_BATCH]
    assert other["met"] is None and "4 threads not in this run" in other["why"]


def test_the_tiny_run_states_both_goals_from_its_figures(tiny):
    text = (tiny / "summary.md").read_text()
    assert "## Goals (from this run's figures)" in text
    df = pd.read_csv(tiny / "throughput.csv")
    gs = batch.goals(df, "projection-network", 2)
    assert {(g["goal"], g["workload"]) for g in gs} == {
        (goal, w) for goal in (batch.GOAL_STEP, batch.GOAL_BATCH) for w in batch.WORKLOADS
    }
    for g in gs:
        if g["goal"] == batch.GOAL_STEP:  # n = 3 at K = 1: the network's loop and daqp's
            want = df[(df["k"] == 1) & (df["workload"] == g["workload"])]
            w = want.set_index(["solver", "mode", "threads"])["native_us_per_qp"]
            assert g["ratio"] == pytest.approx(
                w["projection-network", "loop", 1] / w["daqp", "compiled", 1]
            )
            assert g["met"] is (g["ratio"] <= 2.0)
        else:  # K = 4096, n = 7 not in the tiny run
            assert g["met"] is None and "not in this run" in g["why"]
    for cells in batch.goal_rows(gs):
        assert " | ".join(cells) in text


def test_ratio_is_batched_over_the_best_looping_solver(tiny):
    df = pd.read_csv(tiny / "throughput.csv")
    rt = batch.ratios(df, "projection-network")
    assert list(zip(rt["workload"], rt["k"])) == [
        (w, k) for w in sorted(batch.WORKLOADS) for k in KS
    ]
    for r in rt.itertuples():
        # the loops ran at K = 1 only: K = 16 is held against them
        g = df[(df["k"] == r.k) & (df["workload"] == r.workload)]
        g = g.set_index(["solver", "mode"])["qps_per_s"]
        loop = df[(df["k"] == 1) & (df["workload"] == r.workload)]
        loop = loop.set_index(["solver", "mode"])["qps_per_s"]
        assert r.best_loop_solver == "osqp"
        for col, mode in (("ratio", "batched"), ("materialised_ratio", "materialised")):
            want = g["projection-network", mode] / loop["osqp", "loop"]
            assert getattr(r, col) == pytest.approx(want)
        assert r.core_ratio == pytest.approx(g["projection-network", "core"] / loop["osqp", "loop"])
    text = (tiny / "summary.md").read_text()
    assert "| lockstep | 3 | 16 |" in text and "| cold | 3 | 16 |" in text
    assert all(f"- {mode}: {what}" in text for mode, what in batch.MODES.items())


def test_ok_share_from_the_arrays_equals_the_one_from_the_solutions(tiny):
    df = pd.read_csv(tiny / "throughput.csv")
    net = df[df["solver"] == "projection-network"]
    net = net.set_index(["workload", "k", "mode"])["ok_share"]
    for w in batch.WORKLOADS:
        for k in KS:
            assert net[w, k, "batched"] == net[w, k, "materialised"] > 0


def test_ok_count_from_arrays_equals_the_one_from_solutions():
    import numpy as np

    import solvers
    from solvers import StepQP

    eps, refs = batch.episodes("scale", 3, 2, 3)
    qps, ref = [e[1] for e in eps], [r[1] for r in refs]
    qp = qps[0]
    bad = StepQP(qp.G, qp.uhat, qp.A, qp.A @ (qp.ub * 10.0), qp.lb, qp.ub)  # infeasible
    qps, ref = qps + [bad, qps[1]], ref + [None, ref[1] + 1.0]  # no reference; a wrong one
    net = solvers.make("projection-network", "mid")
    out = net.solve_batch(qps)
    assert out.ok.tolist() == [True, True, False, True] and np.isnan(out.u[2]).all()
    for tol in (net.tolerance, 1e-12, 2.0):
        got = batch.ok_count_arrays(out, ref, tol)
        assert got == batch.ok_count(list(out), ref, tol)
    assert batch.ok_count_arrays(out, ref, net.tolerance) == 2


@pytest.mark.parametrize(
    "over, words",
    [
        ({"k": [0]}, ["'k'", "[0]"]),
        ({"steps": 1}, ["'steps'", "1"]),
        ({"family": "nope"}, ["'family'", "'nope'"]),
        ({"baselines": ["no-such-solver"]}, ["'baselines'", "no-such-solver"]),
        ({"profile": "max"}, ["'profile'", "'max'"]),
        ({"workloads": ["warm"]}, ["'workloads'", "warm"]),
        ({"arena": ["osqp"]}, ["'arena'", "osqp"]),
    ],
)
def test_bad_settings_name_file_key_and_value(over, words):
    with pytest.raises(ValueError) as exc:
        batch.load_settings(batch.SETTINGS_FILE, **{**TINY, **over})
    msg = str(exc.value)
    assert str(batch.SETTINGS_FILE) in msg and all(w in msg for w in words), msg


def test_unknown_key_in_a_settings_file(tmp_path):
    f = tmp_path / "b.toml"
    f.write_text(batch.SETTINGS_FILE.read_text() + "\nspeed = 3\n")
    with pytest.raises(ValueError, match=r"b.toml: unknown key\(s\) \['speed'\]"):
        batch.load_settings(f)


class Writer:
    """The part of the report writer (bench/report/build.py, _Writer) the section uses."""

    def __init__(self, folder: Path) -> None:
        self.res = SimpleNamespace(path=folder)
        self.blocks: list = []
        self.saved: list[Path] = []

    def add(self, *blocks) -> None:
        self.blocks += blocks

    def figure(self, fig, stem, caption, solvers=(), anchor="") -> None:
        self.saved += figures.save(fig, self.res.path / "figures", stem)


def test_report_section_table_and_figure(tiny, tmp_path):
    (tmp_path / "batch").mkdir()
    (tmp_path / "batch" / "throughput.csv").write_bytes((tiny / "throughput.csv").read_bytes())
    w = Writer(tmp_path)
    report_batch.section(w)
    heads = [b for b in w.blocks if isinstance(b, Heading)]
    assert [h.text for h in heads] == ["Batched solving: throughput"]
    table, arena, goals = [b for b in w.blocks if isinstance(b, Table)]
    df = pd.read_csv(tiny / "throughput.csv")
    rt = batch.ratios(df, "projection-network")
    assert [r[:3] for r in table.rows] == [
        [w, "3", str(k)] for w in sorted(batch.WORKLOADS) for k in KS
    ]
    assert table.header == list(batch.HEADER)
    assert [r[9] for r in table.rows] == [f"{x:.2f}" for x in rt["ratio"]]
    assert [r[10] for r in table.rows] == [f"{x:.2f}" for x in rt["materialised_ratio"]]
    assert [r[11] for r in table.rows] == [f"{x:.2f}" for x in rt["core_ratio"]]
    assert (arena.header, arena.rows) == batch.arena(df)
    assert "daqp compiled x2" in arena.header and "casadi-qrqp map x2" in arena.header
    assert goals.rows == batch.goal_rows(batch.goals(df, "projection-network", 2))
    assert [p.name for p in w.saved] == ["batch_throughput.png", "batch_throughput.svg"]
    assert ("batch", report_batch.section, False) in SECTIONS


def test_a_table_from_before_the_split_reads_its_batched_rows_as_materialised(tiny, tmp_path):
    df = pd.read_csv(tiny / "throughput.csv")
    old = df[df["mode"] != "materialised"]  # as written before: "batched" built every Solution
    (tmp_path / "batch").mkdir()
    old.to_csv(tmp_path / "batch" / "throughput.csv", index=False)
    got = report_batch.read(tmp_path / "batch" / "throughput.csv")
    assert "batched" not in set(got["mode"])
    assert (got["mode"] == "materialised").sum() == (df["mode"] == "batched").sum()
    w = Writer(tmp_path)
    report_batch.section(w)
    table = [b for b in w.blocks if isinstance(b, Table)][0]
    # no arrays-read figure in such a table
    assert [r[3] for r in table.rows] == ["-"] * len(table.rows)


def test_a_table_from_before_the_arena_reads_as_one_lockstep_workload(tiny, tmp_path):
    df = pd.read_csv(tiny / "throughput.csv")
    old = df[df["workload"] == "lockstep"].drop(
        columns=["workload", "native_us_per_qp", "wait_policy"]
    )
    (tmp_path / "batch").mkdir()
    old.to_csv(tmp_path / "batch" / "throughput.csv", index=False)
    got = report_batch.read(tmp_path / "batch" / "throughput.csv")
    assert set(got["workload"]) == {"lockstep"} and set(got["wait_policy"]) == {"unrecorded"}
    w = Writer(tmp_path)
    report_batch.section(w)
    table = [b for b in w.blocks if isinstance(b, Table)][0]
    assert [r[:3] for r in table.rows] == [["lockstep", "3", str(k)] for k in KS]


def test_no_throughput_file_no_section(tmp_path):
    w = Writer(tmp_path)
    report_batch.section(w)
    assert w.blocks == [] and w.saved == []


def test_a_foreign_csv_is_refused_naming_it(tmp_path):
    f = tmp_path / "throughput.csv"
    f.write_text("a,b\n1,2\n")
    with pytest.raises(Exception, match="throughput.csv: not a batch throughput table"):
        report_batch.read(f)
