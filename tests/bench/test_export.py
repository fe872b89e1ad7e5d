"""bench.export: a run's QPs as a qpbenchmark test set that qpbenchmark runs unchanged.

qpbenchmark (a test dependency) loads the exported module with its own loader, runs two
qpsolvers backends on the first problems with its mid_accuracy settings, and its success
rate for DAQP must agree with this project's rate by qpbenchmark's criterion for
qpsolvers-daqp on the same problems (``bench.export.qpbenchmark_criterion_rates``) within
one problem of the export (the stated margin: 1 / N).
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bench import export
from bench.cli import main as cli
from bench.results.rows import qp_of_row
from tests.bench.report_runs import small_run

qpbenchmark = pytest.importorskip("qpbenchmark")

#: problems exported for the run (the first of case_i's replay sequence)
N = 12

#: problems of the export that qpbenchmark's own command line runs (every solver it has)
N_CLI = 3


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("qpb") / "arm_small.parquet"
    rc = cli.main(
        ["export", str(small_run()), "--format", "qpbenchmark", "--out", str(out)]
        + ["--max-problems", str(N)]
    )
    assert rc == 0
    return out


def test_the_module_loads_with_qpbenchmarks_loader_and_holds_the_stored_qps(exported):
    from qpbenchmark.benchmark import load_test_set

    ts = load_test_set(str(exported.with_suffix(".py")))
    assert type(ts).__name__ == export.test_set_class_name("arm_small") == "ArmSmall"
    got = list(ts)
    probs = export.stored_problems(small_run()).iloc[:N]
    assert [p.name for p in got] == [f"case_i_replay_{k:05d}" for k in range(N)]
    for pb, (_, row) in zip(got, probs.iterrows()):
        qp = qp_of_row(row)
        np.testing.assert_array_equal(pb.P, qp.P)
        np.testing.assert_array_equal(pb.q, qp.q)
        np.testing.assert_array_equal(pb.A, qp.A)
        np.testing.assert_array_equal(pb.lb, qp.lb)
        assert pb.G is None and pb.h is None  # no C u <= d rows in case_i


def test_qpbenchmark_solves_the_export_and_agrees_with_the_project(exported, tmp_path):
    from qpbenchmark.benchmark import load_test_set
    from qpbenchmark.results import Results
    from qpbenchmark.run import run

    ts = load_test_set(str(exported.with_suffix(".py")))
    res = Results(str(tmp_path / "qpb.csv"), ts)
    for solver in ("daqp", "quadprog"):
        run(ts, res, only_solver=solver, only_settings="mid_accuracy")
    df = res.df
    assert len(df) == 2 * N and df["found"].all(), df[~df["found"]]
    tol = ts.tolerances["mid_accuracy"]
    rates = res.build_success_rate_df(
        {"mid_accuracy": tol.primal}, {"mid_accuracy": tol.dual}, {"mid_accuracy": tol.gap}
    )
    theirs = float(rates.loc["daqp", "mid_accuracy"]) / 100.0
    steps = pd.read_parquet(small_run() / "steps.parquet")
    probs = export.stored_problems(small_run()).iloc[:N]
    ours = export.qpbenchmark_criterion_rates(steps, probs, tolerance=1e-6)
    assert abs(float(ours["qpsolvers-daqp"]) - theirs) <= 1.0 / N, (ours, theirs)
    # its primal residuals (its own cold DAQP solves) match the ones this project stored
    # for its warm-started qpsolvers-daqp answers to the same problems
    theirs_res = df[df["solver"] == "daqp"].set_index("problem")["primal_residual"]
    st = steps[(steps["solver"] == "qpsolvers-daqp") & (steps["mode"] == "replay")]
    st = st[(st["scenario"] == "case_i") & (st["step"] < N) & (st["repeat"] == 0)]
    ours_res = st[["eq_residual", "bound_violation"]].max(axis=1)
    names = [f"case_i_replay_{k:05d}" for k in st["step"]]
    np.testing.assert_allclose(theirs_res.loc[names].to_numpy(), ours_res.to_numpy(), atol=1e-9)


def test_a_bad_output_name_is_one_line_naming_it(tmp_path, capsys):
    for bad in ("x.csv", "1x.parquet", "my-set.parquet"):
        out = tmp_path / bad
        rc = cli.main(["export", str(small_run()), "--format", "qpbenchmark", "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and err.count("\n") == 1 and str(out) in err, err
    rc = cli.main(["export", str(tmp_path), "--format", "qpbenchmark", "--out", "a.parquet"])
    err = capsys.readouterr().err
    assert rc == 2 and "not a results folder" in err


def _export(out: Path, capsys, n: int) -> str:
    """Export the first ``n`` problems of the shared run to ``out``; the printed text."""
    rc = cli.main(
        ["export", str(small_run()), "--format", "qpbenchmark", "--out", str(out)]
        + ["--max-problems", str(n)]
    )
    printed = capsys.readouterr().out
    assert rc == 0, printed
    return printed


def _qpbenchmark_script() -> str:
    """The ``qpbenchmark`` console script of this environment (beside its python first:
    the venv need not be activated)."""
    here = Path(sys.executable).with_name("qpbenchmark")
    found = str(here) if here.exists() else shutil.which("qpbenchmark")
    assert found, "qpbenchmark is importable but its command is not installed"
    return found


def test_the_printed_qpbenchmark_command_runs_as_printed_without_a_terminal(tmp_path, capsys):
    out = tmp_path / "arm_cli.parquet"
    printed = _export(out, capsys, N_CLI)
    (line,) = [ln for ln in printed.splitlines() if ln.startswith("run it: ")]
    argv = shlex.split(line.removeprefix("run it: "))
    assert argv[0] == "qpbenchmark"
    proc = subprocess.run(
        [_qpbenchmark_script(), *argv[1:]],
        cwd=tmp_path,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = pd.read_csv(tmp_path / "arm_cli_results.csv")
    assert set(res["problem"]) == {f"case_i_replay_{k:05d}" for k in range(N_CLI)}
    assert set(res["settings"]) == {export.QPBENCHMARK_SETTINGS}
    assert res.groupby("solver").size().eq(N_CLI).all() and res["found"].any()
    report = (tmp_path / "arm_cli.md").read_text(encoding="utf-8")
    assert export.QPBENCHMARK_AUTHOR in report and "daqp" in report


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_the_exported_files_are_created_as_open_creates_them(tmp_path, capsys, umask):
    old = os.umask(umask)
    try:
        out = tmp_path / "arm_mode.parquet"
        _export(out, capsys, 2)
    finally:
        os.umask(old)
    for path in (out, out.with_suffix(".py")):
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask, (path, oct(path.stat().st_mode))
