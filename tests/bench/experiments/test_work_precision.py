"""A smoke run of the work-precision benchmark's command."""

from __future__ import annotations

import pandas as pd

from bench.experiments import work_precision as wp


def test_quick_run_writes_its_tables(tmp_path, capsys) -> None:
    assert (
        wp.main(["--quick", "--count", "2", "--parts", "target,modes", "--out", str(tmp_path)]) == 0
    )
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert set(summary["solver"]) == {"projection-network", "osqp", "lagrangian", "lagrangian-mdmm"}
    assert (tmp_path / "runs.parquet").exists() and (tmp_path / "modes.csv").exists()
    assert "## Target" in capsys.readouterr().out
