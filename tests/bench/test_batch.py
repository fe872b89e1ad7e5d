"""Batch mode (bench/experiments/batch.py) and its report section (bench/report/batch.py)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

from bench import cli
from bench.experiments import batch
from bench.report import batch as report_batch
from bench.report import figures
from bench.report.build import SECTIONS
from bench.report.document import Heading, Table

TINY = dict(n=[3], k=[1, 3], seeds=2, steps=3, baselines=["osqp"], repeats=1)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("batch")
    argv = ["batch", "--out", str(out), "--n", "3", "--k", "1,3", "--seeds", "2"]
    argv += ["--steps", "3", "--baselines", "osqp", "--repeats", "1", "--quiet"]
    assert cli.main(argv) == 0
    return out


def test_one_row_per_n_k_solver_mode_with_the_qps_counted(tiny):
    df = pd.read_csv(tiny / "throughput.csv")
    assert list(df.columns) == list(batch.COLUMNS)
    got = set(zip(df["k"], df["solver"], df["mode"]))
    want = {(k, s, m) for k in (1, 3) for s, m in batch_plan()}
    assert got == want
    # steps 1 and 2 of every episode timed (step 0 sets up): K x 2 QPs
    assert (df["qps"] == 2 * df["k"]).all()
    assert (df["qps_per_s"] - df["qps"] / df["seconds"]).abs().max() < 1e-6 * df["qps_per_s"].max()
    assert df["ok_share"].between(0, 1).all()


def batch_plan() -> list[tuple[str, str]]:
    return [
        ("projection-network", "batched"),
        ("projection-network", "materialised"),
        ("projection-network", "core"),
        ("projection-network", "loop"),
        ("osqp", "loop"),
    ]


def test_ratio_is_batched_over_the_best_looping_solver(tiny):
    df = pd.read_csv(tiny / "throughput.csv")
    rt = batch.ratios(df, "projection-network")
    assert list(rt["k"]) == [1, 3]
    for r in rt.itertuples():
        g = df[df["k"] == r.k].set_index(["solver", "mode"])["qps_per_s"]
        assert r.best_loop_solver == "osqp"
        for col, mode in (("ratio", "batched"), ("materialised_ratio", "materialised")):
            want = g["projection-network", mode] / g["osqp", "loop"]
            assert getattr(r, col) == pytest.approx(want)
        assert r.core_ratio == pytest.approx(g["projection-network", "core"] / g["osqp", "loop"])
    text = (tiny / "summary.md").read_text()
    assert "| 3 | 3 |" in text
    assert all(f"- {mode}: {what}" in text for mode, what in batch.MODES.items())


def test_ok_share_from_the_arrays_equals_the_one_from_the_solutions(tiny):
    df = pd.read_csv(tiny / "throughput.csv")
    net = df[df["solver"] == "projection-network"].set_index(["k", "mode"])["ok_share"]
    for k in (1, 3):
        assert net[k, "batched"] == net[k, "materialised"] > 0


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
    report_batch.write(w)
    heads = [b for b in w.blocks if isinstance(b, Heading)]
    assert [h.text for h in heads] == ["Batched solving: throughput"]
    (table,) = [b for b in w.blocks if isinstance(b, Table)]
    rt = batch.ratios(pd.read_csv(tiny / "throughput.csv"), "projection-network")
    assert [r[:2] for r in table.rows] == [["3", "1"], ["3", "3"]]
    assert table.header == list(batch.HEADER)
    assert [r[8] for r in table.rows] == [f"{x:.2f}" for x in rt["ratio"]]
    assert [r[9] for r in table.rows] == [f"{x:.2f}" for x in rt["materialised_ratio"]]
    assert [r[10] for r in table.rows] == [f"{x:.2f}" for x in rt["core_ratio"]]
    assert [p.name for p in w.saved] == ["batch_throughput.png", "batch_throughput.svg"]
    assert ("batch", report_batch.write, False) in SECTIONS


def test_a_table_from_before_the_split_reads_its_batched_rows_as_materialised(tiny, tmp_path):
    df = pd.read_csv(tiny / "throughput.csv")
    old = df[df["mode"] != "materialised"]  # as written before: "batched" built every Solution
    (tmp_path / "batch").mkdir()
    old.to_csv(tmp_path / "batch" / "throughput.csv", index=False)
    got = report_batch.read(tmp_path / "batch" / "throughput.csv")
    assert "batched" not in set(got["mode"]) and (got["mode"] == "materialised").sum() == 2
    w = Writer(tmp_path)
    report_batch.write(w)
    (table,) = [b for b in w.blocks if isinstance(b, Table)]
    assert [r[2] for r in table.rows] == ["-", "-"]  # no arrays-read figure in such a table


def test_no_throughput_file_no_section(tmp_path):
    w = Writer(tmp_path)
    report_batch.write(w)
    assert w.blocks == [] and w.saved == []


def test_a_foreign_csv_is_refused_naming_it(tmp_path):
    f = tmp_path / "throughput.csv"
    f.write_text("a,b\n1,2\n")
    with pytest.raises(Exception, match="throughput.csv: not a batch throughput table"):
        report_batch.read(f)
