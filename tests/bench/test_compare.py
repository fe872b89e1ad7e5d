"""bench.compare on a real run and on copies of it changed on purpose."""

from __future__ import annotations

import pytest

from bench import compare
from bench.cli import main as cli
from tests.bench.report_runs import copy_run, read_part, small_run, write_part

REPLAY = "case_i/{}/mid/replay"
CLOSED = "case_i/{}/mid/closed_loop"


def scale_times(run, job: str, factor_per_repeat) -> None:
    """Replace the job's native (and solve) times by its repeat-0 times times
    factor_per_repeat(repeat), so the per-repeat spread is exactly what the test sets."""
    df = read_part(run, "steps", job)
    for col in ("native_time", "solve_time"):
        base = df[df["repeat"] == 0].set_index("step")[col]
        df[col] = [base[s] * factor_per_repeat(r) for s, r in zip(df["step"], df["repeat"])]
    write_part(run, "steps", job, df)


def test_a_run_against_itself_passes(tmp_path):
    out = tmp_path / "cmp.md"
    assert compare.compare(small_run(), small_run(), out) == 0
    text = out.read_text()
    assert "**No regression.**" in text
    for solver in ("osqp", "reference"):
        assert f"| case_i | {solver} | mid | " in text


def test_slower_solver_and_new_failures_are_named(tmp_path):
    b = copy_run(tmp_path / "b")
    scale_times(b, REPLAY.format("osqp"), lambda r: 3.0)
    df = read_part(b, "steps", REPLAY.format("reference"))
    bad = df["step"].isin(range(10, 17))
    df.loc[bad, "status"] = "error"
    df.loc[bad, "passed"] = False
    df["u"] = [[] if b else u for b, u in zip(bad, df["u"])]
    write_part(b, "steps", REPLAY.format("reference"), df)
    runs = read_part(b, "runs", CLOSED.format("osqp"))
    runs["collisions"] = runs["collisions"] + 4
    write_part(b, "runs", CLOSED.format("osqp"), runs)

    out = tmp_path / "cmp.md"
    rc = cli.main(["compare", str(small_run()), str(b), "--out", str(out)])
    assert rc == 1
    text = out.read_text()
    regs = [line for line in text.splitlines() if line.startswith("| case_i/")]
    assert any(row.startswith(f"| {REPLAY.format('osqp')} | median time |") for row in regs)
    assert any(
        row.startswith(f"| {REPLAY.format('reference')} | new failed steps | 0 | 7 (error: 7) |")
        for row in regs
    )
    assert any(row.startswith(f"| {CLOSED.format('osqp')} | collisions |") for row in regs)
    assert not any(row.startswith(f"| {REPLAY.format('qpsolvers-daqp')} |") for row in regs)


def test_a_job_that_no_longer_finishes_is_a_regression(tmp_path):
    b = copy_run(tmp_path / "b")
    from bench.results import storage

    job = REPLAY.format("osqp")
    (b / "steps.parquet" / storage.part_name(job)).unlink()
    ledger = storage.Ledger(b)
    row = next(r for r in ledger.rows if r["job_id"] == job)
    ledger.add(
        dict(
            row,
            outcome="timed_out",
            message="no result within the time limit of 120 s (worker killed)",
        )
    )
    text, regs = compare.build(
        *(compare.read_results(p) for p in (small_run(), b)), compare.Thresholds.load()
    )
    assert [(r.job, r.what) for r in regs] == [(job, "job outcome")]
    assert "timed_out: no result within" in regs[0].b


@pytest.mark.parametrize("noisy, expected", [(True, 0), (False, 1)])
def test_a_slowdown_within_the_run_to_run_spread_is_not_a_regression(tmp_path, noisy, expected):
    # A and B with the same per-repeat pattern; B 1.5x slower. With repeat 1 at 1.6x repeat 0
    # the spread (relative IQR of the two per-repeat medians, A's plus B's) is about 0.46,
    # so the limit is 1.25 x 1.46 > 1.5; with identical repeats the spread is 0 and 1.5 > 1.25.
    a, b = copy_run(tmp_path / "a"), copy_run(tmp_path / "b")
    job = REPLAY.format("osqp")
    pattern = (lambda r: 1.0 + 0.6 * r) if noisy else (lambda r: 1.0)
    scale_times(a, job, pattern)
    scale_times(b, job, lambda r: 1.5 * pattern(r))
    rc = compare.compare(a, b, tmp_path / "cmp.md")
    assert rc == expected
    row = next(
        row
        for row in (tmp_path / "cmp.md").read_text().splitlines()
        if row.startswith("| case_i | osqp | mid |")
    )
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[5]) == pytest.approx(1.5, abs=0.01)  # ratio B/A
    spread = float(cells[6])
    assert (spread > 0.3) if noisy else (spread == 0.0)


def test_repeat_spread_by_hand():
    import pandas as pd

    rows = [
        {
            "scenario": "s",
            "solver": "x",
            "profile": "p",
            "mode": "replay",
            "step": k,
            "repeat": r,
            "solve_time": t,
        }
        for r, t in enumerate([1.0, 2.0, 3.0, 4.0])
        for k in range(3)
    ]
    sp = compare.repeat_spread(pd.DataFrame(rows)).iloc[0]
    # per-repeat medians 1, 2, 3, 4: median 2.5, IQR 3.25 - 1.75 = 1.5
    assert sp["rep_median"] == 2.5 and sp["rel_iqr"] == pytest.approx(1.5 / 2.5)


def test_a_machine_wide_slowdown_is_drift_not_a_regression(tmp_path):
    # Every replay job 1.6x slower (a busier machine): the run-wide drift absorbs it. The
    # same slowdown on one job only, with the others unchanged, is a regression.
    import pandas as pd

    a, b = copy_run(tmp_path / "a"), copy_run(tmp_path / "b")
    jobs = pd.read_parquet(b / "jobs.parquet")
    replay = [
        j
        for j, m, o in zip(jobs["job_id"], jobs["mode"], jobs["outcome"])
        if m == "replay" and o == "done" and "replay-source" not in j
    ]
    for job in replay:
        scale_times(a, job, lambda r: 1.0)
        scale_times(b, job, lambda r: 1.6)
    assert compare.compare(a, b, tmp_path / "all.md") == 0
    assert "run-wide drift 1.60" in (tmp_path / "all.md").read_text()
    if len(replay) >= 3:
        for job in replay[1:]:
            scale_times(b, job, lambda r: 1 / 1.6)  # scale_times starts from B's own (1.6x) times
        assert compare.compare(a, b, tmp_path / "one.md") == 1


def _set_sha(run, name: str, sha: str) -> None:
    import json

    meta = json.loads((run / "meta.json").read_text())
    meta["scenarios"][name]["sha256"] = sha
    meta["scenarios"][name]["content_sha256"] = sha
    (run / "meta.json").write_text(json.dumps(meta))


def test_a_changed_scenario_is_a_different_job_and_nothing_in_common_is_an_error(tmp_path):
    """Issue 10, class 4: the same name with another scenario behind it is not compared."""
    b = copy_run(tmp_path / "b")
    _set_sha(b, "case_i", "0" * 64)
    out = tmp_path / "cmp.md"
    assert compare.compare(small_run(), b, out) == 0
    text = out.read_text()
    assert "| case_i | osqp |" not in text and "| case_i_free | osqp |" in text
    assert "Not compared: scenario(s) `case_i` changed" in text
    _set_sha(b, "case_i_free", "1" * 64)
    rc = cli.main(["compare", str(small_run()), str(b), "--out", str(out)])
    assert rc == 2  # no verdict, not "No regression"
    with pytest.raises(compare.ReportError, match="no job in common"):
        compare.compare(small_run(), b, out)


def test_a_damaged_folder_is_refused_by_compare(tmp_path, capsys):
    b = copy_run(tmp_path / "b")
    (b / "steps.parquet" / compare_part("osqp")).unlink()
    rc = cli.main(["compare", str(small_run()), str(b)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and "steps part missing" in err


def compare_part(solver: str) -> str:
    from bench.results import storage

    return storage.part_name(REPLAY.format(solver))


def test_a_changed_base_changes_the_content_hash(tmp_path):
    """A file's own hash misses a change in the file it inherits from."""
    from bench.results.meta import content_sha256, sha256

    base, child = tmp_path / "b.toml", tmp_path / "c.toml"
    base.write_text('base = "case_i"\n')
    child.write_text('base = "b.toml"\n')
    before = (sha256(child), content_sha256(child))
    base.write_text('base = "case_i"\n[control]\nstep_s = 0.04\n')
    assert sha256(child) == before[0] and content_sha256(child) != before[1]
    assert content_sha256(tmp_path / "nope.toml") is None


def _set_protocol(run, **changes) -> None:
    """Rewrite the run's meta.json timing_protocol with ``changes``."""
    import json

    path = run / "meta.json"
    m = json.loads(path.read_text())
    m["timing_protocol"] = {**m["timing_protocol"], **changes}
    path.write_text(json.dumps(m))


@pytest.mark.parametrize(
    "changes", [{"order": "interleaved"}, {"side_by_side": 2}], ids=["order", "side-by-side"]
)
def test_different_timing_protocols_compare_accuracy_only_unless_allowed(tmp_path, changes):
    b = copy_run(tmp_path / "b")
    _set_protocol(b, **changes)
    scale_times(b, REPLAY.format("osqp"), lambda r: 3.0)  # a slowdown the protocol hides
    df = read_part(b, "steps", REPLAY.format("reference"))
    bad = df["step"].isin(range(10, 13))
    df.loc[bad, "status"] = "error"
    df.loc[bad, "passed"] = False
    df["u"] = [[] if b else u for b, u in zip(bad, df["u"])]
    write_part(b, "steps", REPLAY.format("reference"), df)

    refused = tmp_path / "refused.md"
    assert cli.main(["compare", str(small_run()), str(b), "--out", str(refused)]) == 1
    text = refused.read_text()
    assert "**Timing protocols differ**" in text and "timings not compared" in text
    regs = [line for line in text.splitlines() if line.startswith("| case_i/")]
    assert not any("median time" in row for row in regs)  # no time verdict
    assert any(f"| {REPLAY.format('reference')} | new failed steps |" in r for r in regs)
    assert "not compared" in next(r for r in text.splitlines() if r.startswith("| case_i | osqp"))

    allowed = tmp_path / "allowed.md"
    args = ["compare", str(small_run()), str(b), "--out", str(allowed)]
    assert cli.main(args + ["--allow-protocol-mismatch"]) == 1
    text = allowed.read_text()
    assert "timings compared anyway (--allow-protocol-mismatch)" in text
    assert any(
        line.startswith(f"| {REPLAY.format('osqp')} | median time |") for line in text.splitlines()
    )


def test_the_same_protocol_is_no_mismatch_and_an_old_folder_reads_as_alone(tmp_path):
    import json

    b = copy_run(tmp_path / "b")
    m = json.loads((b / "meta.json").read_text())
    del m["timing_protocol"]  # written before the protocol was recorded
    (b / "meta.json").write_text(json.dumps(m))
    out = tmp_path / "cmp.md"
    assert compare.compare(small_run(), b, out) == 0
    assert "Timing protocols differ" not in out.read_text()
