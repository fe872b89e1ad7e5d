"""bench.report on a small real run: its tables against the results files, its files."""

from __future__ import annotations

import base64
import functools
import re
from pathlib import Path

import pandas as pd
import pytest

from bench import report
from bench.cli import main as cli
from bench.errors import ReportError
from bench.report import tables as report_tables
from bench.report.sections import headline, sweep
from bench.results import claims, storage
from bench.results import reader as results
from tests.bench.report_runs import copy_run, fast_solvers, small_run


def md_tables(text: str) -> dict[str, list[dict[str, str]]]:
    """Markdown tables by their one-line bold title: rows as {header: cell} (bold kept)."""
    out: dict[str, list[dict[str, str]]] = {}
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if (
            line.startswith("**")
            and line.endswith("**")
            and i + 2 < len(lines)
            and lines[i + 2].startswith("| ")
        ):
            header = [h.strip() for h in lines[i + 2].strip("|").split(" | ")]
            rows = []
            for row in lines[i + 4 :]:
                if not row.startswith("| "):
                    break
                cells = [c.strip() for c in re.split(r"(?<!\\)\|", row.strip()[1:-1])]
                rows.append(dict(zip(header, cells)))
            out[line.strip("*")] = rows
    return out


def plain(cell: str) -> str:
    return cell.replace("**", "")


def table_starting(tables: dict, prefix: str) -> list[dict[str, str]]:
    hits = [t for title, t in tables.items() if title.startswith(prefix)]
    assert len(hits) == 1, f"{prefix!r}: {len(hits)} tables; titles: {list(tables)}"
    return hits[0]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The report of the shared run, written through the CLI hook (GIF frames thinned)."""
    out = tmp_path_factory.mktemp("report") / "rep"
    real = report.write_report
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(report, "write_report", functools.partial(real, gif_stride=40))
        rc = cli.main(["report", str(small_run()), "--out", str(out)])
    assert rc == 0
    return out, (out / "report.md").read_text()


def steps() -> pd.DataFrame:
    return pd.read_parquet(small_run() / "steps.parquet")


def test_p50_and_errors_equal_values_computed_from_steps(built):
    _, md = built
    tables = md_tables(md)
    st = steps()
    for scenario in ("case_i", "case_i_free"):
        rows = {
            plain(r["solver"]): r
            for r in table_starting(tables, f"Replay, {scenario}, profile mid")
        }
        sel = st[(st["scenario"] == scenario) & (st["mode"] == "replay")]
        for solver, d in sel.groupby("solver"):
            native = d["native_time"].where(d["native_time"].notna(), d["solve_time"])
            per_step = native.groupby(d["step"]).median()  # median over repeats
            assert plain(rows[solver]["native p50 (us)"]) == f"{per_step.median() * 1e6:.1f}"
            call = d.groupby("step")["call_time"].median()  # the time a user pays
            assert plain(rows[solver]["call p50 (us)"]) == f"{call.median() * 1e6:.1f}"
            assert plain(rows[solver]["call max (us)"]) == f"{call.max() * 1e6:.1f}"
            assert plain(rows[solver]["err max"]) == f"{d['err_u'].max():.1e}"
            assert plain(rows[solver]["success"]) == f"{d['passed'].mean() * 100:.1f}%"


def test_every_solver_appears_in_every_solver_table(built):
    _, md = built
    tables = md_tables(md)
    st = steps()
    assert set(st["solver"]) == set(fast_solvers())
    for prefix in (
        "Replay, all scenarios",
        "Replay, case_i,",
        "Replay, case_i_free",
        "Closed loop, all scenarios",
        "Closed loop, case_i,",
        "Closed loop, case_i_free",
    ):
        shown = {plain(r["solver"]) for r in table_starting(tables, prefix)}
        assert shown == set(st["solver"]), prefix


def test_rows_sorted_and_best_marked(built):
    _, md = built
    rows = table_starting(md_tables(md), "Replay, case_i, profile mid")
    # sorted by the call-time SGM ratio (the headline), the backend's beside it
    ratios = [float(plain(r["call SGM ratio"])) for r in rows]
    assert ratios == sorted(ratios) and ratios[0] == 1.0
    assert rows[0]["call SGM ratio"].startswith("**")
    backend = [float(plain(r["native SGM ratio"])) for r in rows]
    assert min(backend) == 1.0
    p50 = [float(plain(r["call p50 (us)"])) for r in rows]
    best = [r["call p50 (us)"].startswith("**") for r in rows]
    assert best == [v == min(p50) for v in p50]


def test_html_is_self_contained_and_embeds_every_figure(built):
    out, md = built
    html = (out / "report.html").read_text()
    # nothing is fetched: every source is embedded; links go to anchors or local files
    assert not re.search(r"""src\s*=\s*["'](?!data:)""", html), "an image is not embedded"
    assert not re.search(r"""href\s*=\s*["'](?:[a-z]+:|//)""", html), "a link to a URL"
    assert "http://" not in html and "https://" not in html
    figures = re.findall(r"!\[[^\]]*\]\((figures/[^)]+)\)", md)
    # a figure is an embedded image, or (solver figures) its SVG inline
    parts = re.findall(r'<img [^>]*src="([^"]+)"|<figure class="ia"[^>]*><div class="zoom">', html)
    assert len(parts) == len(figures) > 0
    inline = [rel for rel, src in zip(figures, parts) if not src]
    assert inline, "no interactive figure"
    for rel, src in zip(figures, parts):
        if not src:
            continue
        kind = "gif" if rel.endswith(".gif") else "png"
        assert src.startswith(f"data:image/{kind};base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == (out / rel).read_bytes()
    # every solver line of an inline SVG is marked for the toggles, and each figure has
    # a check box per solver it draws
    for rel in inline:
        svg = (out / rel).with_suffix(".svg").read_text()
        for name in set(re.findall(r'id="solver:([^"]+)"', svg)):
            assert f'<input type="checkbox" checked data-solver="{name}">' in html


def test_figures_are_png_and_svg_and_gif_small(built):
    out, md = built
    figs = re.findall(r"!\[[^\]]*\]\((figures/[^)]+)\)", md)
    kinds = {re.sub(r"^(case_i_free|case_i|overall)_", "", Path(f).stem) for f in figs}
    assert {
        "motion",
        "joint_velocities",
        "clearance",
        "animation",
        "ecdf_mid",
        "performance_profile_mid",
        "work_precision",
    } <= kinds
    for f in figs:
        p = out / f
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
            svg = p.with_suffix(".svg").read_text()
            assert "<svg" in svg
        else:
            from PIL import Image

            assert p.stat().st_size < 1_000_000
            with Image.open(p) as im:
                assert im.format == "GIF" and im.n_frames > 2
    # the obstacle case has a clearance figure; the free twin has none
    assert (out / "figures" / "case_i_clearance.png").is_file()
    assert not (out / "figures" / "case_i_free_clearance.png").exists()


def test_tables_hold_no_timestamps(built):
    _, md = built
    for title, rows in md_tables(md).items():
        for r in rows:
            for cell in r.values():
                assert not re.search(r"\d{4}-\d{2}-\d{2}T\d{2}:", cell), (title, cell)


def test_claims_table_lists_every_claim_of_the_runs_scenarios_once(built):
    _, md = built
    rows = table_starting(md_tables(md), "Reported behaviour vs simulation")
    ids = [r["id"] for r in rows]
    # the run holds case_i and its twin: case_ii's claims are named below, not as rows
    assert ids == [c.id for c in claims.load_claims() if c.scenario in ("case_i", "case_i_free")]
    for r in rows:
        assert r["match?"] in ("yes", "no", "n/a")
    assert "Not in this run: " in md
    # tracking holds for the exact solver's run (its path error is far below 1 mm)
    t2 = next(r for r in rows if r["id"] == "t.2")
    assert t2["match?"] == "yes"


def test_a_job_that_did_not_finish_is_still_listed(tmp_path):
    run = copy_run(tmp_path / "run")
    job = "case_i/osqp/mid/replay"
    (run / "steps.parquet" / storage.part_name(job)).unlink()
    ledger = storage.Ledger(run)
    row = next(r for r in ledger.rows if r["job_id"] == job)
    ledger.add(
        dict(
            row,
            outcome="crashed",
            message="worker killed by SIGSEGV before returning a result",
            repeats=0,
        )
    )
    res = results.read_results(run)
    t = report_tables.replay_table(res, "case_i", "mid")
    names = [plain(r[0]) for r in t.rows]
    assert "osqp (crashed)" in names and names[-1] == "osqp (crashed)"
    failed = report_tables.failed_jobs_table(res)
    assert failed is not None and failed.rows[0][:5] == [
        "case_i",
        "osqp",
        "mid",
        "replay",
        "crashed",
    ]
    assert "SIGSEGV" in failed.rows[0][5]


def test_out_may_name_the_markdown_file_or_a_folder(tmp_path):
    assert report.out_paths(tmp_path, tmp_path / "x" / "r.md") == (
        tmp_path / "x",
        tmp_path / "x" / "r.md",
    )
    assert report.out_paths(tmp_path, tmp_path / "x") == (
        tmp_path / "x",
        tmp_path / "x" / "report.md",
    )
    assert report.out_paths(tmp_path, None) == (tmp_path, tmp_path / "report.md")


def test_not_a_results_folder(tmp_path):
    with pytest.raises(ReportError, match="no jobs.parquet"):
        report.write_report(tmp_path)


def test_work_precision_file_is_found_and_read_as_curves(tmp_path):
    assert report.find_work_precision(tmp_path) is None
    # the summary.csv of `python -m bench work-precision` (docs/RESULTS.md), sweep rows only
    wp = pd.DataFrame(
        {
            "part": ["sweep"] * 4,
            "set": ["paper_n3"] * 4,
            "solver": ["lagrangian"] * 2 + ["lagrangian-mdmm"] * 2,
            "config": ["dt=1e-3"] * 4,
            "level": [1e-3, 1e-6] * 2,
            "problems": [8] * 4,
            "reached": [1.0, 1.0, 1.0, 0.25],
            "us_med": [10.0, 100.0, 20.0, 200.0],
        }
    )
    (tmp_path / "work_precision").mkdir()
    wp.to_csv(tmp_path / "work_precision" / "summary.csv", index=False)
    found = report.find_work_precision(tmp_path)
    assert found == tmp_path / "work_precision" / "summary.csv"
    curves = headline.work_precision_curves(report.read_work_precision(found))
    # one curve per (solver, config); a level most problems did not reach is left out
    assert list(curves["label"]) == ["lagrangian dt=1e-3"] * 2 + ["lagrangian-mdmm dt=1e-3"]
    assert list(curves["time_s"]) == pytest.approx([1e-5, 1e-4, 2e-5])
    assert list(curves["error"]) == [1e-3, 1e-6, 1e-3]
    t = sweep.generic_table("wp", wp)
    assert t.header == list(wp.columns) and len(t.rows) == 4 and t.rows[0][4] == "0.001"
    wp.drop(columns=["us_med"]).to_csv(tmp_path / "other.csv", index=False)
    with pytest.raises(ReportError, match="no column.s. us_med"):
        report.read_work_precision(tmp_path / "other.csv")


def test_findings_first_appendix_last(built):
    _, md = built
    heads = re.findall(r"^## (.+)$", md, flags=re.M)
    assert heads[0] == "Findings"
    first_appendix = next(i for i, h in enumerate(heads) if h.startswith("Appendix"))
    assert all(h.startswith("Appendix") for h in heads[first_appendix:])
    assert md.index("## Findings") < md.index("Solvers at a glance") < md.index("Package versions")


def test_focused_and_summary_only_reports(tmp_path):
    out = tmp_path / "focus"
    rc = cli.main(
        ["report", str(small_run()), "--out", str(out), "--solver", "osqp", "--summary-only"]
    )
    assert rc == 0
    md = (out / "report.md").read_text()
    glance = table_starting(md_tables(md), "Solvers at a glance")
    assert [plain(r["solver"]) for r in glance] == ["osqp"]
    assert "**Focused report** (--solver osqp)" in md and "## Figures" not in md
    assert not (out / "figures").exists() or not any((out / "figures").iterdir())
    with pytest.raises(ReportError, match="--solver 'nope'"):
        report.write_report(small_run(), tmp_path / "x", solvers=["nope"], summary_only=True)
    with pytest.raises(ReportError, match="--family 'nope'.*case_i"):
        report.write_report(small_run(), tmp_path / "x", families=["nope"], summary_only=True)


def test_the_animation_is_sampled_to_a_fixed_frame_budget():
    """Issue 10, class 6: a 16,000-step run's GIF once grew without bound."""
    from bench.report.animation import MAX_FRAMES, frame_stride

    assert frame_stride(100, 4) == 4
    for steps in (1_000, 16_000, 2_000_000):
        stride = frame_stride(steps, 4)
        frames = len(range(0, steps + 1, stride)) + 1  # the last pose is always added
        assert frames <= MAX_FRAMES, steps


def test_the_settings_looser_than_the_library_defaults_are_listed(built):
    """Every (solver, profile, parameter) looser than its library default is a row, with
    whether the rule kept the default; the small run's qpsolvers-daqp at mid is one."""
    from solvers.profiles import looser_settings

    _, md = built
    rows = table_starting(md_tables(md), "Profile settings looser than the library's default")
    got = {(plain(r["solver"]), plain(r["profile"]), plain(r["parameter"])): r for r in rows}
    want = {
        (s, "mid", x.param): x for s in set(steps()["solver"]) for x in looser_settings(s, "mid")
    }
    assert set(got) == set(want) and ("qpsolvers-daqp", "mid", "dual_tol") in got
    for key, x in want.items():
        assert plain(got[key]["ran"]).startswith("kept default" if x.kept_default else "looser")
        assert plain(got[key]["library default"]) == f"{x.default:.3g}"


def test_fit_section_names_the_fitted_trajectories_the_folder_lacks(built):
    """The run holds case_i and its twin, not their fitted readings: the report says so
    and how to store them, and simulates nothing to fill the gap."""
    from bench.fit.fitted import load_fitted

    _, md = built
    assert "## The paper's claims under the fitted readings" in md
    fit = {f.case: f for f in load_fitted()}["case_i"]
    assert f"reference-driven trajectory of `{fit.scenario}`, `{fit.free}`" in md
    assert f"--scenario case_i,case_i_free,{fit.scenario},{fit.free}" in md
    assert not [t for t in md_tables(md) if t.startswith("Claims under the shipped reading")]


def test_fit_section_shows_the_claims_under_both_readings(tmp_path):
    """A folder holding the fitted scenarios' reference runs: their claims are judged
    under both readings from the folder alone."""
    import subprocess
    import sys

    from bench.fit.fitted import load_fitted
    from bench.report.document import to_markdown
    from bench.report.sections import fit as fit_section

    fit = {f.case: f for f in load_fitted()}["case_i"]
    out = tmp_path / "run"
    names = f"case_i,case_i_free,{fit.scenario},{fit.free}"
    cmd = [sys.executable, "-m", "bench", "run", "--scenario", names, "--solver", "reference"]
    cmd += ["--profile", "mid", "--mode", "replay", "--repeats", "1", "--out", str(out)]
    proc = subprocess.run(cmd + ["--quiet"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = results.read_results(out)
    cl = claims.load_claims()
    shipped = claims.evaluate_all(cl, lambda s: res.trajectory(s))
    md = to_markdown(fit_section.blocks(res, cl, shipped, out))
    rows = table_starting(md_tables(md), "Claims under the shipped reading")
    assert [plain(r["id"]) for r in rows] == [
        c.id for c in cl if c.scenario in ("case_i", "case_i_free")
    ]
    assert [plain(r["id"]) for r in rows if plain(r["fitted"]) == "yes"] == list(fit.held)
    assert "Not judged under the fitted reading" not in md
