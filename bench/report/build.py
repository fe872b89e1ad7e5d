"""``python -m bench report DIR [--out PATH]``: a results folder -> report.md + report.html.

The report (docs/RESULTS.md is the input's schema) holds, overall and per case/scenario:
the environment and settings (meta.json), solver tables per profile (replay: identical
problems for all; closed loop: each solver drives its own arm), the paper's figures
redrawn from the reference-driven run (motion, joint velocities, clearance and the
redundant joint), the paper's claims measured on the trajectories (claims.toml here),
time ECDFs, Dolan-More performance profiles, work-precision diagrams, and one animated
GIF per case. Figures are written to ``figures/`` beside the report as PNG and SVG;
report.html embeds them and opens offline. Every number comes from ``bench.metrics`` or
the stored trajectories.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import metrics
from ..errors import ReportError
from ..results import NETWORKS, Results, pooled, read_results
from . import claims as claims_mod
from . import figures, hosts, tables
from .animation import write_gif
from .document import Block, Bullets, Figure, Heading, Para, Table, to_html, to_markdown
from .formats import sci, us

FIGURES = "figures"
#: where ``write_report`` looks for a work-precision summary when none is given: the
#: ``summary.csv`` of ``python -m bench work-precision --out RESULTS_DIR/work_precision``
WORK_PRECISION_SUMMARY = Path("work_precision") / "summary.csv"
#: the columns of that summary the report reads (docs/RESULTS.md gives the whole schema)
WORK_PRECISION_COLUMNS = ("part", "set", "solver", "config", "level", "reached", "us_med")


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
        self, res: Results, folder: Path, gif_stride: int, pose_every: int, animate: bool
    ) -> None:
        self.res = res
        self.folder = folder
        self.fig_dir = folder / FIGURES
        self.blocks: list[Block] = []
        self.written: set[Path] = set()
        self.styles = figures.solver_styles(res.jobs["solver"].tolist())
        self.gif_stride = gif_stride
        self.pose_every = pose_every
        self.animate = animate

    def add(self, *blocks: Block | None) -> None:
        self.blocks.extend(b for b in blocks if b is not None)

    def figure(self, fig: Any, stem: str, caption: str) -> None:
        png, svg = figures.save(fig, self.fig_dir, stem)
        self.written |= {png, svg}
        rel = Path(FIGURES)
        self.add(Figure(rel / png.name, caption, [rel / svg.name]))

    # ---------------------------------------------------------------- sections

    def environment(self) -> None:
        res = self.res
        self.add(
            Heading(2, "Environment and settings"),
            tables.environment_bullets(res),
            tables.scenarios_table(res),
            tables.solvers_table(res),
            *tables.tolerance_tables(res),
            tables.packages_table(res),
            tables.unavailable_table(res),
        )
        notes = res.meta.get("timing_notes", [])
        if notes:
            self.add(Para("How times were taken:"), Bullets(list(notes)))

    def overall(self) -> None:
        res = self.res
        self.add(
            Heading(2, "Overall"),
            Para(
                "Every per-step problem of every scenario pooled: replay tables rank solvers on "
                "the same QPs "
                "(the reference-driven closed loop's sequence); closed-loop tables show what each "
                "solver's own "
                "answers did to the arm."
            ),
            *hosts.mixed_cpu_blocks(res),
        )
        for i, p in enumerate(res.profiles):
            self.add(
                tables.replay_table(res, None, p, note=i == 0),
                tables.closed_loop_table(res, None, p, note=i == 0),
            )
        self.add(tables.failed_jobs_table(res))

    def claims(self, claim_file: Path) -> None:
        res = self.res
        cl = claims_mod.load_claims(claim_file)
        self.add(
            Heading(2, "The paper's claims"),
            Para(
                "Each sentence of the paper's reported behaviour (section 4, Figs 4-7) as a "
                "check on the "
                "reference-driven run (the exact solver's closed loop). Definitions and "
                "tolerances: "
                f"`{_display_path(claim_file)}`. Links and joints are numbered from 1 as in the "
                "paper."
            ),
        )
        verdicts = claims_mod.evaluate_all(cl, lambda s: res.trajectory(s))
        rows = [
            [v.claim.id, v.claim.scenario, v.claim.text, v.measured, v.match_text] for v in verdicts
        ]
        held = sum(v.match is True for v in verdicts)
        judged = sum(v.match is not None for v in verdicts)
        self.add(
            Table(
                f"Reported behaviour vs simulation (reference-driven run): {held} of {judged} "
                "judged claims hold",
                ["id", "scenario", "claim", "measured", "match?"],
                rows,
                ["l", "l", "l", "l", "l"],
            )
        )
        # the same claims on every solver's own closed loop
        cl_jobs = res.jobs[(res.jobs["mode"] == "closed_loop")][
            ["solver", "profile"]
        ].drop_duplicates()
        rows = []
        for solver, profile in sorted(cl_jobs.itertuples(index=False)):
            vs = claims_mod.evaluate_all(
                cl, lambda s: res.trajectory(s, solver, profile, "closed_loop")
            )
            ok = [v.claim.id for v in vs if v.match is True]
            bad = [v.claim.id for v in vs if v.match is False]
            na = [v.claim.id for v in vs if v.match is None]
            rows.append(
                [
                    solver,
                    profile,
                    f"{len(ok)} of {len(ok) + len(bad)}",
                    ", ".join(bad) or "none",
                    str(len(na)),
                ]
            )
        if rows:
            self.add(
                Table(
                    "The same claims on each solver's own closed loop",
                    ["solver", "profile", "hold", "do not hold", "n/a"],
                    rows,
                    ["l", "l", "r", "l", "r"],
                )
            )

    def case(self, base: str, names: list[str]) -> None:
        res = self.res
        self.add(Heading(2, f"Case {base}"))
        panels = []
        for name in names:
            tr = res.trajectory(name)
            if tr is None:
                self.add(
                    Para(
                        f"No reference-driven trajectory stored for {name}; its figures are left "
                        "out."
                    )
                )
                continue
            sc = res.scenario(name)
            label = f"{name}: {'with' if sc.obstacles else 'without'} obstacle"
            panels.append((label, sc, tr))
        if panels:
            self.add(Heading(3, "The paper's figures, redrawn (reference-driven run)"))
            self.figure(
                figures.motion_figure(panels, every=self.pose_every),
                f"{base}_motion",
                f"{base}: the arm's motion (paper Fig 4 / 6), a stick figure every "
                f"{self.pose_every} steps coloured "
                "by time, first and last pose bold; grey disc: obstacle; dashed circle: its "
                "margin (radius + d_min); "
                "dashed black: desired path; red: end effector.",
            )
            self.figure(
                figures.velocities_figure(panels),
                f"{base}_joint_velocities",
                f"{base}: joint velocities (deg/s) over time (paper Fig 5 / 7); shaded: a link in "
                "danger (clearance <= d_min).",
            )
            for label, sc, tr in panels:
                if sc.obstacles:
                    self.figure(
                        figures.clearance_figure(sc, tr, label),
                        f"{sc.name}_clearance",
                        f"{sc.name}: clearance per link (mm) with the d_min line, the intervals "
                        "each link is in danger, "
                        "and the redundant joint the fuzzy rules chose.",
                    )
            if self.animate:
                label, sc, tr = next((p for p in panels if p[1].obstacles), panels[-1])
                gif = self.fig_dir / f"{sc.name}_animation.gif"
                write_gif(sc, tr, gif, f"{sc.name}: reference-driven run", stride=self.gif_stride)
                self.written.add(gif)
                self.add(
                    Figure(
                        Path(FIGURES) / gif.name,
                        f"{sc.name}: animation, every {self.gif_stride}th step; links in danger "
                        "drawn red.",
                    )
                )
        for name in names:
            self.scenario_tables(name)

    def scenario_tables(self, name: str) -> None:
        res = self.res
        self.add(Heading(3, f"Scenario {name}: solvers"), Para("Columns as in the overall tables."))
        for p in res.profiles:
            self.add(
                tables.replay_table(res, name, p, note=False),
                tables.closed_loop_table(res, name, p, note=False),
            )
            st = res.steps[
                (res.steps["scenario"] == name)
                & (res.steps["mode"] == "replay")
                & (res.steps["profile"] == p)
            ]
            if not st.empty:
                self.figure(
                    figures.ecdf_figure(
                        metrics.per_step(st), self.styles, f"{name}, replay, profile {p}"
                    ),
                    f"{name}_ecdf_{p}",
                    f"{name}, profile {p}: fraction of steps passed within a per-step solve time "
                    "(ECDF, log time axis); "
                    "a curve ends at the solver's pass rate.",
                )

    def distributions(self, wp: pd.DataFrame | None, wp_source: Path | None) -> None:
        res = self.res
        self.add(Heading(2, "Solve-time distributions, performance profiles, work-precision"))
        replay = res.steps[res.steps["mode"] == "replay"]
        for p in res.profiles:
            st = replay[replay["profile"] == p]
            if st.empty:
                continue
            self.figure(
                figures.ecdf_figure(
                    metrics.per_step(pooled(st)), self.styles, f"all scenarios, replay, profile {p}"
                ),
                f"overall_ecdf_{p}",
                f"All scenarios, profile {p}: fraction of per-step problems passed within a solve "
                "time (ECDF, log axis).",
            )
            ratios = metrics.performance_ratios(st)
            self.figure(
                figures.performance_profile_figure(
                    ratios, self.styles, f"Dolan-More performance profile, replay, profile {p}"
                ),
                f"performance_profile_{p}",
                f"Profile {p}: Dolan-More performance profile over all "
                f"{ratios[['scenario', 'step']].drop_duplicates().shape[0]} "
                "per-step problems; ratio = solver's per-step time / best passing solver's; a "
                "failure counts as "
                "a ratio above every other (never reached).",
            )
        summ = metrics.summarise_steps(pooled(replay)) if not replay.empty else pd.DataFrame()
        if not summ.empty:
            pts = summ[["solver", "profile", "p50_time", "median_err_u", "max_err_u"]]
            self.figure(
                figures.work_precision_figure(
                    pts,
                    self.styles,
                    "Work-precision, replay, all scenarios",
                    networks=NETWORKS,
                    extra=work_precision_curves(wp),
                ),
                "work_precision",
                "Median error vs reference (max|u - u_ref| per step) against median per-step "
                "solve time, one point "
                "per solver and profile (a solver's profiles joined); stars: the Lagrangian / "
                "projection networks.",
            )
            rows = [
                [
                    str(r.solver),
                    str(r.profile),
                    us(r.p50_time),
                    sci(r.median_err_u),
                    sci(r.max_err_u),
                ]
                for r in pts.sort_values(["solver", "profile"]).itertuples()
            ]
            self.add(
                Table(
                    "Work-precision points (replay, all scenarios)",
                    ["solver", "profile", "p50 (us)", "err median", "err max"],
                    rows,
                    ["l", "l", "r", "r", "r"],
                )
            )
        if wp is not None and wp_source is not None:
            self.add(
                Heading(3, "Network work-precision sweep"),
                Para(f"From `{wp_source.name}` (written by `python -m bench work-precision`)."),
                generic_table(f"{wp_source.name}: {len(wp)} rows", wp),
            )


def _display_path(p: Path) -> str:
    """``p`` relative to the repository (the folder above ``bench``) when inside it."""
    try:
        return str(Path(p).resolve().relative_to(Path(__file__).resolve().parents[2]))
    except ValueError:
        return str(p)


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


def work_precision_curves(wp: pd.DataFrame | None) -> pd.DataFrame | None:
    """The sweep of a work-precision summary as (label, time_s, error) points: the median
    time to reach each accuracy level, one curve per (solver, config), over the rows where
    most problems reached it; None for no summary."""
    if wp is None or wp.empty:
        return None
    ok = wp[(wp["reached"] >= 0.5) & wp["us_med"].notna() & (wp["part"] == "sweep")]
    if (ok["set"] == "paper_n3").any():
        ok = ok[ok["set"] == "paper_n3"]  # one problem set, so each curve is one sweep
    return pd.DataFrame(
        {
            "label": ok["solver"].astype(str) + " " + ok["config"].astype(str),
            "time_s": ok["us_med"].astype(float) * 1e-6,
            "error": ok["level"].astype(float),
        }
    )


def generic_table(title: str, df: pd.DataFrame) -> Table:
    """Every row and column of ``df`` as text (floats to 3 significant digits), sorted by
    its first three columns."""

    def cell(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return f"{float(v):.3g}"
        return str(v)

    df = df.sort_values(list(df.columns[: min(3, len(df.columns))]), kind="stable")
    return Table(
        title,
        [str(c) for c in df.columns],
        [[cell(v) for v in r] for r in df.itertuples(index=False)],
    )


def write_report(
    results_dir: Path | str,
    out: Path | str | None = None,
    *,
    work_precision: Path | str | None = None,
    claims_file: Path | str | None = None,
    animate: bool = True,
    gif_stride: int = 4,
    pose_every: int = 16,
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
        The paper's claims to check (default ``bench/report/claims.toml``).
    animate : bool
        Write one animated GIF per case (default True).
    gif_stride : int
        Simulation steps per animation frame (default 4).
    pose_every : int
        Simulation steps between the stick figures of the motion figures (default 16).

    Returns
    -------
    Path
        The Markdown file written.

    Raises
    ------
    ReportError
        When ``results_dir`` is not a results folder, or the work-precision file lacks the
        columns of its schema.

    Notes
    -----
    Tables show times in us (per-step solve times, the adapters' own), lengths in mm and
    angles in deg; the results files hold SI units.
    """
    results_dir = Path(results_dir)
    res = read_results(results_dir)
    folder, md_path = out_paths(results_dir, None if out is None else Path(out))
    folder.mkdir(parents=True, exist_ok=True)
    wp_path = (
        Path(work_precision) if work_precision is not None else find_work_precision(results_dir)
    )
    wp = read_work_precision(wp_path) if wp_path is not None else None

    w = _Writer(res, folder, gif_stride=gif_stride, pose_every=pose_every, animate=animate)
    suite = res.meta.get("plan", {}).get("suite", "?")
    w.add(
        Heading(1, f"Benchmark report: suite {suite}"),
        Para(
            f"Results folder `{results_dir.name}`; regenerate with `python -m bench report "
            f"{results_dir} --out {folder}`. "
            "Units: times in us (per-step solve time, the adapters' own), lengths in mm, angles "
            "in deg. "
            f"Solvers: {res.jobs['solver'].nunique()}; scenarios: {', '.join(res.scenario_names)}; "
            f"profiles: {', '.join(res.profiles)}; jobs: {len(res.jobs)}."
        ),
    )
    w.environment()
    w.overall()
    w.claims(Path(claims_file) if claims_file is not None else claims_mod.CLAIMS_FILE)
    for base, names in res.case_groups():
        w.case(base, names)
    w.distributions(wp, wp_path)

    md_path.write_text(to_markdown(w.blocks))
    (folder / "report.html").write_text(
        to_html(w.blocks, f"Benchmark report: suite {suite}", folder)
    )
    _remove_stale(w.fig_dir, w.written)
    return md_path


def _remove_stale(fig_dir: Path, written: set[Path]) -> None:
    """Drop figure files an earlier report left in ``fig_dir`` that this one did not write."""
    if not fig_dir.is_dir():
        return
    for p in fig_dir.iterdir():
        if p.suffix in (".png", ".svg", ".gif") and p not in written:
            p.unlink()
