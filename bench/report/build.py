"""``python -m bench report DIR [--out PATH]``: a results folder -> report.md + report.html.

The report (docs/RESULTS.md is the input's schema) is a list of sections, each a builder
in ``SECTIONS`` (add one there to add a section), read top down by a user who wants the
answer first:

0. a warning when the timings were taken with jobs side by side or on a loaded machine
   (``protocol``);
1. findings (``findings``: each line computed from the results, with its numbers and a
   link to its detail), the solvers at a glance (``aggregate.overview``) and the share
   of solves within 10 us / 100 us / 1 ms per QP size (``deadlines``);
2. the headline figures: time ECDF, Dolan-More profile and work-precision drawn for the
   best few solvers of each group plus every network (``groups``, ``solver_groups.toml``),
   and the same figures with one panel per group drawing all of its solvers;
3. solver x scenario-family / size matrices (success, p50; p95 and max on demand);
4. the jobs where something failed, each with its reproducer file (``failures``);
   then the reference-based success rate beside qpbenchmark's criterion (``criteria``);
5. the paper's claims (``claims``), the paper cases' figures and per-scenario tables;
6. the full solver tables over all scenarios;
7. the appendix: environment, settings, package versions, tolerance mapping and the
   profile settings looser than the library defaults (``profile_defaults``).

Every solver keeps one colour, line style and marker across the report's figures (shades
of its group's colour). Figures are written to ``figures/`` beside the report as PNG and
SVG; report.html embeds them (the solver figures as inline SVG one can zoom and toggle
solvers in), has sortable and filterable tables, and opens offline. Every number comes
from ``bench.results.metrics`` or the stored trajectories.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import pandas as pd

from bench.results import claims as claims_mod
from bench.results import metrics
from bench.results.reader import Results, pooled, read_results

from ..errors import ReportError
from . import figures, findings, protocol, scenario_figures
from .document import Block, Bullets, Figure, Heading, Para, to_html, to_markdown
from .groups import GROUPS_FILE, SolverGroups, load_groups
from .sections import (
    batch,
    cases,
    criteria,
    deadlines,
    environment,
    failing,
    families,
    fit,
    formulations,
    full_tables,
    headline,
    literature,
    matrices,
    motion,
    paper_claims,
    safety,
    spatial,
    summary,
    sweep,
)
from .selection import run_title, select
from .writer import FIGURES, Writer

#: where ``write_report`` looks for a work-precision summary when none is given: the
#: ``summary.csv`` of ``python -m bench work-precision --out RESULTS_DIR/work_precision``
WORK_PRECISION_SUMMARY = Path("work_precision") / "summary.csv"
#: the columns of that summary the report reads (docs/RESULTS.md gives the whole schema)
WORK_PRECISION_COLUMNS = ("part", "set", "solver", "config", "level", "reached", "us_med")
#: anchors the findings link to
ANCHORS = {
    "solvers": "solvers-at-a-glance",
    "failures": "failing-jobs",
    "closed_loop": "failing-jobs",
    "jobs": "failing-jobs",
    "claims": "claims-table",
    "safety": safety.ANCHOR,
}


def out_paths(results_dir: Path, out: Path | None) -> tuple[Path, Path]:
    """(folder, markdown file) of a report: ``out`` may name the .md file or the folder to
    write into; None means ``results_dir``."""
    if out is None:
        return results_dir, results_dir / "report.md"
    out = Path(out)
    if out.suffix.lower() == ".md":
        return out.parent, out
    return out, out / "report.md"


class _Writer:
    """Collects blocks and figure files for one report."""

    def __init__(
        self,
        res: Results,
        folder: Path,
        groups: SolverGroups,
        gif_stride: int,
        pose_every: int,
        animate: bool,
        claims_file: Path,
        wp: pd.DataFrame | None,
        wp_source: Path | None,
    ) -> None:
        self.res = res
        self.anchors = ANCHORS
        self.folder = folder
        self.fig_dir = folder / FIGURES
        self.blocks: list[Block] = []
        self.written: set[Path] = set()
        self.groups = groups
        self.by_group = groups.by_group(res.jobs["solver"].tolist())
        self.styles = figures.solver_styles(
            res.jobs["solver"].tolist(), self.by_group, groups.colours
        )
        self.gif_stride = gif_stride
        self.pose_every = pose_every
        self.animate = animate
        self.claims_file = claims_file
        self.claim_list = claims_mod.load_claims(claims_file)
        self.verdicts = self.judge(self.claim_list, lambda s: res.trajectory(s))
        self.wp, self.wp_source = wp, wp_source
        self.findings: list[findings.Finding] = []
        self._headline: dict[str, list[str]] = {}
        self.budget = scenario_figures.load_budget()
        self.drawn, self.left = scenario_figures.split(res, self.budget)

    def judge(
        self, claims: list[claims_mod.Claim], trajectory: Callable[[str], pd.DataFrame | None]
    ) -> list[claims_mod.Verdict]:
        """``claims_mod.evaluate_all``, judging a claim only when its scenario (and its free
        twin) is the shipped one by content: the paper's claims are about those files, and
        a file of the user's that only shares a name says nothing about them."""
        res = self.res
        run = set(res.scenario_names)

        def foreign(name: str) -> bool:
            return name in run and not res.is_shipped(name)

        out = []
        for v in claims_mod.evaluate_all(claims, lambda s: None if foreign(s) else trajectory(s)):
            name = v.claim.scenario
            bad = [n for n in (name, name + "_free") if foreign(n)]
            if bad:
                v = claims_mod.Verdict(
                    v.claim,
                    f"not judged: scenario {bad[0]} of this run is not the shipped one "
                    "(its content differs)",
                    None,
                )
            out.append(v)
        return out

    def add(self, *blocks: Block | None) -> None:
        self.blocks.extend(b for b in blocks if b is not None)

    def figure(
        self, fig: Any, stem: str, caption: str, solvers: Sequence[str] = (), anchor: str = ""
    ) -> None:
        """Save ``fig`` and add it; ``solvers``: the solvers it draws (interactive in HTML)."""
        png, svg = figures.save(fig, self.fig_dir, stem)
        self.written |= {png, svg}
        rel = Path(FIGURES)
        self.add(
            Figure(
                rel / png.name,
                caption,
                [rel / svg.name],
                anchor=anchor or f"fig-{stem}".replace("_", "-"),
                solvers=list(solvers),
            )
        )

    def headline_names(self, profile: str) -> list[str]:
        """The solvers of the headline figures for ``profile`` (``SolverGroups.headline``
        scored by the pooled replay call-time SGM ratio)."""
        if profile in self._headline:
            return self._headline[profile]
        st = self.res.replay(profile)
        if st.empty:  # a profile only closed loops ran (the literature's noise runs)
            self._headline[profile] = []
            return []
        summ = metrics.summarise_steps(pooled(st))
        score = dict(zip(summ["solver"], summ["sgm_call_ratio"].astype(float)))
        self._headline[profile] = self.groups.headline(score)
        return self._headline[profile]


#: the report's sections in order: (name, ``section(w: Writer) -> None``, in a
#: ``--summary-only`` report)
Section = tuple[str, Callable[[Writer], None], bool]
SECTIONS: list[Section] = [
    ("summary", summary.section, True),
    # which formulation and solver keep the arm safe: closed loop under several kinds
    ("safety", safety.section, True),
    # the share of solves within 10 us / 100 us / 1 ms, after the solvers at a glance
    ("deadlines", deadlines.section, True),
    ("figures", headline.section, False),
    ("matrices", matrices.section, True),
    # generated scenarios by family and size, formulations side by side
    ("families", families.section, False),
    ("formulations", formulations.section, False),
    # batched solving against per-call solvers looping
    ("batch", batch.section, False),
    ("failures", failing.section, True),
    ("motion", motion.section, False),  # velocity spikes, redundant-joint switching
    # the reference-based success rate beside qpbenchmark's criterion
    ("criteria", criteria.section, False),
    ("claims", paper_claims.section, False),
    ("fit", fit.section, False),  # the claims under the fitted readings
    # the literature's published cases and networks: nothing unless the run has one
    ("literature", literature.section, False),
    ("cases", cases.section, False),
    # spatial arms in 3-D: nothing unless the run has spatial scenarios
    ("spatial", spatial.section, False),
    ("full tables", full_tables.section, False),
    ("environment", environment.section, False),
    ("sweep", sweep.section, False),
]


def find_work_precision(results_dir: Path) -> Path | None:
    """``RESULTS_DIR/work_precision/summary.csv`` when it exists, else None."""
    path = Path(results_dir) / WORK_PRECISION_SUMMARY
    return path if path.is_file() else None


def read_work_precision(path: Path) -> pd.DataFrame:
    """Read the ``summary.csv`` of ``python -m bench work-precision`` (docs/RESULTS.md).

    Raises ReportError when a column the report reads is missing.
    """
    wp = pd.read_csv(path)
    missing = [c for c in WORK_PRECISION_COLUMNS if c not in wp.columns]
    if missing:
        raise ReportError(
            f"{path}: not a work-precision summary (no column(s) {', '.join(missing)}; "
            f"expected the summary.csv of `python -m bench work-precision`)"
        )
    return wp


def write_report(
    results_dir: Path | str,
    out: Path | str | None = None,
    *,
    work_precision: Path | str | None = None,
    claims_file: Path | str | None = None,
    animate: bool = True,
    gif_stride: int = 4,
    pose_every: int = 16,
    solvers: Sequence[str] = (),
    scenarios: Sequence[str] = (),
    families: Sequence[str] = (),
    summary_only: bool = False,
    groups_file: Path | str | None = None,
) -> Path:
    """Write report.md, report.html and figures/ for a results folder.

    Parameters
    ----------
    results_dir : Path or str
        A results folder written by ``python -m bench run`` (docs/RESULTS.md).
    out : Path or str, optional
        The Markdown file to write (a name ending in ``.md``) or the folder to write
        ``report.md`` into; default: ``results_dir`` itself. ``report.html`` and the
        ``figures/`` folder go beside the Markdown file.
    work_precision : Path or str, optional
        The ``summary.csv`` of ``python -m bench work-precision`` to include; default:
        ``results_dir/work_precision/summary.csv`` when it exists, else none.
    claims_file : Path or str, optional
        The paper's claims to check (default ``bench/results/claims.toml``).
    animate : bool
        Write one animated GIF per case (default True).
    gif_stride : int
        Simulation steps per animation frame (default 4).
    pose_every : int
        Simulation steps between the stick figures of the motion figures (default 16).
    solvers, scenarios, families : sequence of str
        A focused report: only these solvers (names or solver groups, e.g. ``active-set``),
        scenarios and scenario families (``aggregate.scenario_family``); empty: all.
    summary_only : bool
        Only the findings and the headline tables (no figures, no per-scenario detail).
    groups_file : Path or str, optional
        The solver groups (default ``bench/report/solver_groups.toml``).

    Returns
    -------
    Path
        The Markdown file written.

    Raises
    ------
    ReportError
        When ``results_dir`` is not a results folder, the work-precision file lacks the
        columns of its schema, or a selection names nothing in the results.

    Notes
    -----
    Tables show times in us (per-step call and native times), lengths in mm and
    angles in deg; the results files hold SI units.
    """
    results_dir = Path(results_dir)
    res = read_results(results_dir)
    title = f"Benchmark report: {run_title(res)}"  # the run's, before a report's selection
    folder, md_path = out_paths(results_dir, None if out is None else Path(out))
    folder.mkdir(parents=True, exist_ok=True)
    wp_path = (
        Path(work_precision) if work_precision is not None else find_work_precision(results_dir)
    )
    wp = read_work_precision(wp_path) if wp_path is not None else None

    groups = load_groups(groups_file if groups_file is not None else GROUPS_FILE)
    groups = groups.with_families(res.solver_families)  # as recorded at run time
    selection = [
        f"{flag} {', '.join(v)}"
        for flag, v in (("--solver", solvers), ("--scenario", scenarios), ("--family", families))
        if v
    ]
    if selection:
        res = select(res, groups, solvers, scenarios, families)
    w = _Writer(
        res,
        folder,
        groups,
        gif_stride=gif_stride,
        pose_every=pose_every,
        animate=animate and not summary_only,
        claims_file=Path(claims_file) if claims_file is not None else claims_mod.CLAIMS_FILE,
        wp=wp,
        wp_source=wp_path,
    )
    flags = (
        (f" --work-precision {wp_path}" if work_precision is not None else "")
        + "".join(f" {x}" for x in selection)
        + (" --summary-only" if summary_only else "")
    )
    w.add(
        Heading(1, title),
        # first, before anything is read: timings taken under load say so
        *protocol.warnings(res),
        Para(
            (
                f"**Focused report** ({'; '.join(selection)}): rankings and ratios are among "
                "the selected solvers only. "
                if selection
                else ""
            )
            + f"Results folder `{results_dir.name}`; regenerate with `python -m bench report "
            f"{results_dir} --out {folder}{flags}`. "
            "Units: times in us per step (call: the whole adapter call, the same region for "
            "every solver; native: the library's own reported solve, else the compiled call), "
            "lengths in mm, angles in deg. "
            f"Solvers: {res.jobs['solver'].nunique()}; scenarios: {len(res.scenario_names)}; "
            f"profiles: {', '.join(res.profiles)}; jobs: {len(res.jobs)} in the ledger of the "
            f"plan's {len(res.planned_jobs)}. The environment, "
            "settings, versions and tolerance mapping are in the appendix at the end."
        ),
    )
    if summary_only and not res.steps.empty:  # the answer first, short enough for a terminal
        w.add(Heading(2, "Which solver for my arm"))
        for p in res.profiles:
            w.add(*deadlines.summary_tables(res, p, groups))
    if res.steps.empty:  # every job timed out, crashed or stored no step: nothing to rank
        _no_steps(w)
    else:
        chosen = [(n, b) for n, b, in_summary in SECTIONS if in_summary or not summary_only]
        for i, (name, build) in enumerate(chosen, 1):
            t0 = time.perf_counter()
            build(w)
            progress(f"[{i}/{len(chosen)}] {name}: {time.perf_counter() - t0:.1f} s")

    md_path.write_text(to_markdown(w.blocks))
    (folder / "report.html").write_text(to_html(w.blocks, title, folder))
    _remove_stale(w.fig_dir, w.written)
    return md_path


def progress(line: str) -> None:
    """One progress line of ``write_report`` on stderr (a report of a large run takes
    minutes: each section says when it is done and how long it took)."""
    print(f"bench report: {line}", file=sys.stderr, flush=True)


def _no_steps(w: Writer) -> None:
    """The report of a folder with no stored step: why (the unfinished jobs), what failed,
    and the environment; no ranking, matrix or figure (there is nothing to rank)."""
    res = w.res
    w.add(
        Heading(2, "Findings"),
        Bullets(
            [
                findings.as_text(findings.unfinished_jobs(res, ANCHORS["jobs"])),
                f"No step was stored: none of the {len(res.jobs)} jobs in the ledger finished "
                "with steps, so there is nothing to rank, tabulate or draw.",
            ]
        ),
    )
    failing.section(w)
    environment.section(w)


def _remove_stale(fig_dir: Path, written: set[Path]) -> None:
    """Drop figure files an earlier report left in ``fig_dir`` that this one did not write."""
    if not fig_dir.is_dir():
        return
    for p in fig_dir.iterdir():
        if p.suffix in (".png", ".svg", ".gif") and p not in written:
            p.unlink()
