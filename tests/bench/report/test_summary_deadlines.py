"""``bench report DIR --summary-only`` opens with "which solver for my arm": per QP size n
one short table, a row per deadline naming the fastest solver that passes every replay
step with its call p99 within it; and ``bench report`` says when each section is done."""

from __future__ import annotations

import re

import pandas as pd
import pytest

from bench import report
from bench.report import build
from tests.bench.report_runs import copy_run, read_part, small_run, write_part

SLOW = 2e-3  # s: past every deadline


def _tables(md: str) -> dict[str, list[list[str]]]:
    """The "which solver" tables of a report: title -> rows (cells stripped)."""
    part = md.split("## Which solver for my arm", 1)[1].split("\n## ", 1)[0]
    out: dict[str, list[list[str]]] = {}
    for title, body in re.findall(r"\*\*(n = \d+[^*]*)\*\*\n\n((?:\|.*\n)+)", part):
        rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in body.splitlines()]
        out[title] = rows[2:]
    return out


def _slow(run, pick):
    """Make every replay call of the solvers ``pick(steps)`` names 2 ms; returns them."""
    st = pd.read_parquet(run / "steps.parquet")
    st = st[(st["mode"] == "replay") & (st["solver"] != "reference")]
    names = pick(st)
    for (sc, solver, profile), _ in st[st["solver"].isin(names)].groupby(
        ["scenario", "solver", "profile"]
    ):
        job = f"{sc}/{solver}/{profile}/replay"
        part = read_part(run, "steps", job)
        part["call_time"] = SLOW
        write_part(run, "steps", job, part)
    return names


@pytest.fixture(scope="module")
def slowed(tmp_path_factory):
    """The shared run with every call of the fastest non-exact solver made 2 ms."""
    run = copy_run(tmp_path_factory.mktemp("deadlines") / "run")
    (victim,) = _slow(run, lambda st: [str(st.groupby("solver")["call_time"].median().idxmin())])
    return run, victim


def test_summary_only_opens_with_one_short_table_per_size_and_deadline(tmp_path):
    md = report.write_report(small_run(), tmp_path, summary_only=True).read_text()
    assert md.index("## Which solver for my arm") < md.index("## Findings")
    tables = _tables(md)
    assert list(tables) == ["n = 3, profile mid: fastest solver per deadline"]
    (rows,) = tables.values()
    assert [r[0] for r in rows] == ["10 us", "100 us", "1 ms"]
    part = md.split("## Which solver for my arm", 1)[1].split("\n## ", 1)[0]
    assert max(len(ln) for ln in part.splitlines() if ln.startswith("|")) <= 80


def test_the_named_solver_passes_every_step_within_the_deadline(slowed, tmp_path):
    run, victim = slowed
    md = report.write_report(run, tmp_path, summary_only=True).read_text()
    (rows,) = _tables(md).values()
    st = pd.read_parquet(run / "steps.parquet")
    st = st[st["mode"] == "replay"]
    ps = st.groupby(["solver", "scenario", "step"]).agg(
        call=("call_time", "median"), passed=("passed", "all")
    )
    for (label, deadline), row in zip((("10 us", 1e-5), ("100 us", 1e-4), ("1 ms", 1e-3)), rows):
        assert row[0] == label
        if row[1] in ("none", "-"):
            continue
        assert row[1] not in (victim, "reference")  # too slow / the yardstick
        mine = ps.loc[row[1]]
        assert mine["passed"].all()
        assert mine["call"].quantile(0.99) <= deadline
        assert float(row[3]) == pytest.approx(mine["call"].quantile(0.99) * 1e6, abs=0.06)
        faster = ps.groupby("solver")["call"].median().loc[lambda s: s < mine["call"].median()]
        for other in faster.index.difference(["reference"]):  # none faster that qualifies
            o = ps.loc[other]
            assert not (o["passed"].all() and o["call"].quantile(0.99) <= deadline)


def test_with_no_solver_within_a_deadline_its_row_says_none(tmp_path):
    run = copy_run(tmp_path / "run")
    _slow(run, lambda st: sorted(st["solver"].unique()))
    md = report.write_report(run, tmp_path / "rep", summary_only=True).read_text()
    (rows,) = _tables(md).values()
    assert [r[1] for r in rows] == ["none", "none", "none"]


def test_each_section_prints_one_progress_line(tmp_path, capsys):
    report.write_report(small_run(), tmp_path, summary_only=True)
    err = capsys.readouterr().err.splitlines()
    names = [n for n, _, in_summary in build.SECTIONS if in_summary]
    lines = [ln for ln in err if ln.startswith("bench report: [")]
    assert [ln.split("] ")[1].split(":")[0] for ln in lines] == names
    assert all(re.search(r": \d+\.\d s$", ln) for ln in lines)
