"""Generated scenarios through the CLI and the runner: files kept, reproducers, resume."""

from __future__ import annotations

import scenarios
from bench.cli import main as cli
from bench.results import storage


def test_scenario_command_writes_the_file_that_loads_back(capsys, tmp_path):
    out = tmp_path / "s.toml"
    argv = ["scenario", "--family", "random", "--seed", "5", "--n", "3", "--out", str(out)]
    assert cli.main(argv) == 0
    first = out.read_bytes()
    assert cli.main(argv) == 0
    assert out.read_bytes() == first  # byte for byte
    sc = scenarios.load(out)
    assert sc.text == scenarios.generate("random", 5, n=3).text == first.decode()
    assert "random-n3-s5" in capsys.readouterr().err


def test_family_run_keeps_scenario_files_and_writes_reproducers(capsys, tmp_path):
    out = tmp_path / "res"
    argv = [
        "run", "--family", "scale", "--seeds", "0", "--n", "3", "--solver", "reference",
        "--mode", "closed_loop", "--quiet", "--out", str(out),
    ]  # fmt: skip
    assert cli.main(argv) == 0
    sc = scenarios.generate("scale", 0, n=3)
    kept = storage.scenario_file(out, sc.name)
    assert kept.read_text() == sc.text
    runs = storage.read_table(out, storage.RUNS)
    row = runs[(runs["solver"] == "reference") & (runs["mode"] == "closed_loop")].iloc[0]
    repro = storage.reproducer_file(out, f"{sc.name}/reference/mid/closed_loop")
    bad = row["collisions"] > 0 or row["fallbacks"] > 0 or row["max_path_error"] > 1e-3
    assert repro.is_file() == bad
    if bad:
        assert repro.read_text().startswith("# reproducer of")
        assert scenarios.load(repro).text == sc.text
    # resume finds the generated scenario again in the folder's own file
    assert cli.main(["run", "--resume", "--out", str(out), "--quiet"]) == 0
    assert "already done" in capsys.readouterr().err
    # a closed-loop run has no replay steps to pool: no family-by-size tables of dashes
    from bench.report import write_report

    md = write_report(out, tmp_path / "rep", animate=False).read_text()
    assert "## By scenario family and size" not in md and "## Findings" in md


def test_report_of_a_family_run_has_the_families_section(tmp_path):
    from bench.report import write_report

    out = tmp_path / "res"
    argv = [
        "run", "--family", "random", "--seeds", "0", "--n", "2,3", "--solver", "reference",
        "--quiet", "--out", str(out),
    ]  # fmt: skip
    assert cli.main(argv) == 0
    md = write_report(out, tmp_path / "rep", animate=False).read_text()
    assert "## Scenario families" in md
    assert "| `reference` |" in md and "n = 2" in md and "n = 3" in md
    assert (tmp_path / "rep" / "figures" / "family_random_vs_n.png").is_file()
    assert "Difficulty axis" in md
