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
from ``bench.metrics`` or the stored trajectories.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

import scenarios as scenarios_pkg

from .. import metrics
from ..errors import ReportError
from ..results import NETWORKS, Results, pooled, read_results
from . import (
    aggregate,
    deadlines,
    failures,
    figures,
    findings,
    hosts,
    profile_defaults,
    protocol,
    scenario_figures,
    tables,
)
from . import batch as report_batch
from . import claims as claims_mod
from . import criteria as criteria_mod
from . import families as report_families
from . import formulations as formulations_mod
from . import literature as literature_mod
from . import motion as motion_mod
from . import safety as safety_mod
from . import spatial as spatial_mod
from .animation import frame_stride, write_gif
from .document import (
    Block,
    Bullets,
    Details,
    Figure,
    Heading,
    Para,
    Table,
    to_html,
    to_markdown,
)
from .formats import sci, us
from .groups import GROUPS_FILE, SolverGroups, load_groups
from .selection import run_title, select

FIGURES = "figures"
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
    "safety": safety_mod.ANCHOR,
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
        st = self.res.steps[
            (self.res.steps["mode"] == "replay") & (self.res.steps["profile"] == profile)
        ]
        summ = metrics.summarise_steps(pooled(st))
        score = dict(zip(summ["solver"], summ["sgm_call_ratio"].astype(float)))
        self._headline[profile] = self.groups.headline(score)
        return self._headline[profile]

    # ---------------------------------------------------------------- sections

    def summary(self) -> None:
        res = self.res
        self.findings = findings.compute(res, self.groups, self.verdicts, ANCHORS)
        fo: dict[str, dict[str, int]] = {
            p: findings.false_optima(res, p, "").values["false_optima"] for p in res.profiles
        }
        self.add(
            Heading(2, "Findings"),
            *hosts.mixed_cpu_blocks(res),  # a ranking across CPU models says so first
            Bullets([findings.as_text(f) for f in self.findings]),
            Para(
                "Solver groups (method class of each library solver's backend, "
                f"`{_display_path(self.groups.source)}`): "
                + "; ".join(f"**{g}** {len(v)}" for g, v in self.by_group.items())
                + "."
            ),
        )
        for p in res.profiles:
            self.add(
                aggregate.overview(
                    res,
                    p,
                    self.groups,
                    ANCHORS["solvers"] if p == res.profiles[0] else f"solvers-{p}",
                    fo[p],
                )
            )

    def matrices(self) -> None:
        res = self.res
        summ = res.summary
        if summ.empty or not (summ["mode"] == "replay").any():
            return  # replay figures only: a closed-loop run would get tables of dashes
        self.add(
            Heading(2, "By scenario family and size"),
            Para(
                "Replay steps pooled per column (a family: the scenarios of one case or of one "
                "generated family; a size: the scenarios with n joints)."
            ),
        )
        for p in res.profiles:
            self.add(
                *aggregate.matrices(res, p, self.groups, ["success_rate", "p50_call_time"], "m")
            )
            self.add(
                Details(
                    f"p95 call time, p50 / p95 / max native time by family and size, profile {p}",
                    list(
                        aggregate.matrices(
                            res,
                            p,
                            self.groups,
                            ["p95_call_time", "p50_time", "p95_time", "max_time"],
                            "m",
                        )
                    ),
                )
            )

    def failing(self) -> None:
        res = self.res
        self.add(Heading(2, "Where something failed"))
        t = failures.scenarios_table(res, self.folder, ANCHORS["failures"])
        unfinished = tables.failed_jobs_table(res)
        if t is None:
            if unfinished is None:
                self.add(
                    Para("No job collided, fell back, claimed a false optimum or failed to finish.")
                )
            else:  # only jobs of the plan that never ran
                self.add(Para("No job that ran collided, fell back or claimed a false optimum."))
                self.add(dataclasses.replace(unfinished, anchor=ANCHORS["jobs"]))
            return
        per_job = failures.failures_table(res, self.folder)
        self.add(
            t,
            Details(
                f"Every job with a fault, with its reproducer ({len(per_job.rows)} jobs)",
                [per_job],
            )
            if per_job is not None
            else None,
            unfinished,
        )

    def motion(self) -> None:
        """Each run's largest velocity change and acceleration against the arm's limits,
        and the redundant joint's switches (``report/motion.py``)."""
        t = motion_mod.table(self.res)
        if t is not None:
            self.add(Heading(2, "Motion quality"), Details(t.title, [t]))

    def headline_figures(self) -> None:
        res = self.res
        self.add(
            Heading(2, "Figures"),
            Para(
                "Headline figures draw the best "
                f"{self.groups.best_per_group} solvers of each library group (by call-time SGM "
                "ratio) "
                "plus the exact solver and every network; the per-group figures below draw "
                "every solver, one panel per group. One colour and marker per solver "
                "throughout (shades of its group's colour)."
            ),
        )
        replay = res.steps[res.steps["mode"] == "replay"]
        for p in res.profiles:
            st = replay[replay["profile"] == p]
            if st.empty:
                continue
            names = self.headline_names(p)
            ps = metrics.per_step(pooled(st))
            ratios = metrics.performance_ratios(pooled(st))
            n_prob = ratios[["scenario", "step"]].drop_duplicates().shape[0]
            present = set(ps["solver"])
            head = [n for n in names if n in present]
            groups = {
                g: [n for n in v if n in present]
                for g, v in self.by_group.items()
                if any(n in present for n in v)
            }
            self.figure(
                figures.ecdf_figure(
                    ps, self.styles, f"All scenarios, replay, profile {p}: headline", head
                ),
                f"overall_ecdf_{p}",
                f"All scenarios, profile {p}: fraction of per-step problems passed within a "
                f"call time (what a user pays per step, the library's front end included; "
                f"ECDF, log axis), {len(head)} of {len(present)} solvers (the best "
                "of each group, the networks); a curve ends at the solver's pass rate.",
                head,
            )
            self.figure(
                figures.ecdf_figure(
                    ps,
                    self.styles,
                    f"All scenarios, replay, profile {p}: native time only",
                    head,
                    time="native_time",
                ),
                f"overall_ecdf_backend_{p}",
                f"All scenarios, profile {p}: the same ECDF on the native time (the library's own "
                "reported solve, else the compiled call) "
                "(the library's front end left out: not what a user pays, shown for "
                "comparison with benchmarks that time the backend alone).",
                head,
            )
            self.figure(
                figures.performance_profile_figure(
                    ratios, self.styles, f"Dolan-More performance profile, profile {p}", head
                ),
                f"performance_profile_{p}",
                f"Profile {p}: Dolan-More performance profile over all {n_prob} per-step "
                "problems; ratio = solver's per-step call time / best passing solver's (of all "
                f"{len(present)}); a failure counts as a ratio above every other.",
                head,
            )
            self.figure(
                figures.group_panels_figure(
                    "ecdf", ps, groups, self.styles, f"ECDF per solver group, profile {p}"
                ),
                f"groups_ecdf_{p}",
                f"Profile {p}: the ECDF of every solver, one panel per group.",
                sorted(present),
            )
            self.figure(
                figures.group_panels_figure(
                    "profile",
                    ratios,
                    groups,
                    self.styles,
                    f"Performance profile per solver group, profile {p}",
                ),
                f"groups_profile_{p}",
                f"Profile {p}: the performance profile of every solver (ratios against the best "
                "of all), one panel per group.",
                sorted(present),
            )
        self.work_precision()

    # ---------------------------------------------------------------- sections

    def environment(self) -> None:
        res = self.res
        self.add(
            Heading(2, "Appendix: environment and settings"),
            tables.environment_bullets(res),
            tables.scenarios_table(res),
            tables.solvers_table(res),
            *tables.tolerance_tables(res),
            profile_defaults.looser_table(res),
            tables.packages_table(res),
            tables.unavailable_table(res),
        )
        notes = res.meta.get("timing_notes", [])
        if notes:
            self.add(Para("How times were taken:"), Bullets(list(notes)))

    def overall(self) -> None:
        res = self.res
        self.add(
            Heading(2, "Full solver tables, all scenarios"),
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

    def cases(self) -> None:
        """The scenarios within the figure budget (``scenario_figures``: shipped first, then
        by name) with their figures (a spatial arm's are in the spatial section), then the
        tables of every other scenario with a collision, a fallback or an unfinished job;
        the rest are in the aggregated tables (and, with false optima only, in the
        failures table)."""
        res = self.res
        drawn = set(self.drawn)
        spatial = {n for n in drawn if isinstance(res.scenario(n), scenarios_pkg.SpatialScenario)}
        for base, names in res.case_groups():
            planar = [n for n in names if n in drawn and n not in spatial]
            if planar:
                self.case(base, planar, paper=all(res.is_shipped(n) for n in planar))
            elif any(n in drawn for n in names):  # a spatial arm: its 3-D figures are in
                shipped = all(res.is_shipped(n) for n in names if n in drawn)  # the spatial
                self.add(Heading(2, f"{'Case' if shipped else 'Scenario'} {base}"))  # section
                for name in names:
                    if name in drawn:
                        self.scenario_tables(name)
        if self.left:
            self.add(
                Para(
                    scenario_figures.left_out_text(
                        res, self.budget, self.left, _display_path(self.budget.source)
                    )
                )
            )
        serious = [n for n in failures.serious(res) if n not in drawn]
        for n in serious[: failures.MAX_SECTIONS]:
            self.add(Heading(2, f"Scenario {n}: a collision or an unfinished job"))
            self.scenario_tables(n, figure=False)
        others = len(res.scenario_names) - len(serious[: failures.MAX_SECTIONS]) - len(drawn)
        if others > 0:
            self.add(
                Para(
                    f"{others} other scenarios are in the family and size tables and, where "
                    "something failed, in [the failures table](#failing-jobs)"
                    + (
                        f" ({len(serious) - failures.MAX_SECTIONS} with a collision or an "
                        "unfinished job beyond the first "
                        f"{failures.MAX_SECTIONS} shown; `--scenario` for one)"
                        if len(serious) > failures.MAX_SECTIONS
                        else ""
                    )
                    + "."
                )
            )

    def families(self) -> None:
        """Generated scenarios per family and size (``report/families.py``)."""
        report_families.write(self)

    def formulations(self) -> None:
        """The formulation kinds side by side (``report/formulations.py``)."""
        self.add(*formulations_mod.section(self.res))

    def claims(self) -> None:
        res = self.res
        claim_file, cl = self.claims_file, self.claim_list
        run = set(res.scenario_names)

        def holds(name: str) -> bool:
            return name in run and res.is_shipped(name)

        verdicts, absent = claims_mod.split_by_run(self.verdicts, holds)
        foreign = [n for n in claims_mod.claim_scenarios(cl) if n in run and not holds(n)]
        self.add(Heading(2, claims_mod.SECTION))
        if not verdicts:
            # no claim's scenario in the run: one line, not a table of n/a
            self.add(Para(claims_mod.none_held_text(cl, foreign)))
            return
        self.add(
            Para(
                "Each sentence of the paper's reported behaviour (section 4, Figs 4-7) as a "
                "check on the "
                "reference-driven run (the exact solver's closed loop). Definitions and "
                "tolerances: "
                f"`{_display_path(claim_file)}`. Links and joints are numbered from 1 as in the "
                "paper."
            ),
        )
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
                anchor=ANCHORS["claims"],
            )
        )
        if absent:
            self.add(Para(claims_mod.not_in_run_text(absent, foreign)))
        mine = [v.claim for v in verdicts]
        # the same claims on every solver's own closed loop
        cl_jobs = res.jobs[(res.jobs["mode"] == "closed_loop")][
            ["solver", "profile"]
        ].drop_duplicates()
        rows = []
        for solver, profile in sorted(cl_jobs.itertuples(index=False)):
            vs = self.judge(mine, lambda s: res.trajectory(s, solver, profile, "closed_loop"))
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

    def fit(self) -> None:
        """The claims under the fitted readings and their robustness (``report/fit.py``)."""
        from . import fit as fit_mod

        self.add(*fit_mod.section(self.res, self.claim_list, self.verdicts, self.res.path))

    def case(self, base: str, names: list[str], paper: bool = True) -> None:
        """A planar case's figures and tables; ``paper``: the shipped scenarios (the
        paper's figures redrawn, and the animation), else a scenario of the user's."""
        res = self.res
        self.add(Heading(2, f"Case {base}" if paper else f"Scenario {base}"))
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
            # a run with a longer arm too stores its extra joints' columns, empty here
            tr = tr.dropna(axis=1, how="all")
            sc = res.scenario(name)
            label = f"{name}: {'with' if sc.obstacles else 'without'} obstacle"
            panels.append((label, sc, tr))
        if panels:
            self.add(
                Heading(
                    3,
                    "The paper's figures, redrawn (reference-driven run)"
                    if paper
                    else "Motion, joint velocities and clearance (reference-driven run)",
                )
            )
            fig = " (paper Fig 4 / 6)" if paper else ""
            vfig = " (paper Fig 5 / 7)" if paper else ""
            self.figure(
                figures.motion_figure(panels, every=self.pose_every),
                f"{base}_motion",
                f"{base}: the arm's motion{fig}, a stick figure every "
                f"{self.pose_every} steps coloured "
                "by time, first and last pose bold; grey disc: obstacle; dashed circle: its "
                "margin (radius + d_min); "
                "dashed black: desired path; red: end effector.",
            )
            self.figure(
                figures.velocities_figure(panels),
                f"{base}_joint_velocities",
                f"{base}: joint velocities (deg/s) over time{vfig}; shaded: a link in "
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
            if self.animate and paper:  # the shipped cases only: a GIF takes seconds
                label, sc, tr = next((p for p in panels if p[1].obstacles), panels[-1])
                gif = self.fig_dir / f"{sc.name}_animation.gif"
                write_gif(sc, tr, gif, f"{sc.name}: reference-driven run", stride=self.gif_stride)
                self.written.add(gif)
                every = frame_stride(len(tr), self.gif_stride)
                self.add(
                    Figure(
                        Path(FIGURES) / gif.name,
                        f"{sc.name}: animation, every {every}th step; links in danger drawn red.",
                    )
                )
        for name in names:
            self.scenario_tables(name)

    def scenario_tables(self, name: str, figure: bool = True) -> None:
        res = self.res
        for p in res.profiles:
            st = res.steps[
                (res.steps["scenario"] == name)
                & (res.steps["mode"] == "replay")
                & (res.steps["profile"] == p)
            ]
            if figure and not st.empty:
                head = [n for n in self.headline_names(p) if n in set(st["solver"])]
                self.figure(
                    figures.ecdf_figure(
                        metrics.per_step(st), self.styles, f"{name}, replay, profile {p}", head
                    ),
                    f"{name}_ecdf_{p}",
                    f"{name}, profile {p}: fraction of steps passed within a per-step call time "
                    "(what a user pays, front end included; ECDF, log axis), the headline "
                    "solvers; a curve ends at the solver's pass rate.",
                    head,
                )
            self.add(
                Details(
                    f"Scenario {name}, profile {p}: every solver's replay and closed-loop table",
                    [
                        b
                        for b in (
                            tables.replay_table(res, name, p, note=False),
                            tables.closed_loop_table(res, name, p, note=False),
                        )
                        if b is not None
                    ],
                )
            )

    def work_precision(self) -> None:
        res = self.res
        replay = res.steps[res.steps["mode"] == "replay"]
        summ = metrics.summarise_steps(pooled(replay)) if not replay.empty else pd.DataFrame()
        if summ.empty:
            return
        pts = summ[["solver", "profile", "p50_call_time", "median_err_u", "max_err_u"]]
        head = sorted({n for p in res.profiles for n in self.headline_names(p)})
        self.figure(
            figures.work_precision_figure(
                pts,
                self.styles,
                "Work-precision, replay, all scenarios",
                networks=NETWORKS,
                extra=work_precision_curves(self.wp),
                names=head,
            ),
            "work_precision",
            "Median error vs reference (max|u - u_ref| per step) against the median per-step "
            "call time (what a user pays, as in the rankings), one point per solver and "
            f"profile, {len(head)} headline solvers "
            "(every solver in the table below); stars: the networks.",
            head,
        )
        rows = [
            [
                str(r.solver),
                str(r.profile),
                us(r.p50_call_time),
                sci(r.median_err_u),
                sci(r.max_err_u),
            ]
            for r in pts.sort_values(["solver", "profile"]).itertuples()
        ]
        self.add(
            Details(
                "Work-precision points of every solver",
                [
                    Table(
                        "Work-precision points (replay, all scenarios)",
                        ["solver", "profile", "call p50 (us)", "err median", "err max"],
                        rows,
                        ["l", "l", "r", "r", "r"],
                    )
                ],
            )
        )

    def sweep(self) -> None:
        wp, wp_source = self.wp, self.wp_source
        if wp is not None and wp_source is not None:
            self.add(
                Heading(2, "Appendix: network work-precision sweep"),
                Para(f"From `{wp_source.name}` (written by `python -m bench work-precision`)."),
                Details(
                    f"Every row of {wp_source.name}",
                    [generic_table(f"{wp_source.name}: {len(wp)} rows", wp)],
                ),
            )


#: the report's sections in order: (name, builder, in a ``--summary-only`` report)
Section = tuple[str, Callable[[_Writer], None], bool]
SECTIONS: list[Section] = [
    ("summary", _Writer.summary, True),
    # which formulation and solver keep the arm safe: closed loop under several kinds
    ("safety", safety_mod.write, True),
    # the share of solves within 10 us / 100 us / 1 ms, after the solvers at a glance
    ("deadlines", deadlines.section, True),
    ("figures", _Writer.headline_figures, False),
    ("matrices", _Writer.matrices, True),
    # generated scenarios by family and size (issue 13), formulations side by side (issue 12)
    ("families", _Writer.families, False),
    ("formulations", _Writer.formulations, False),
    # batched solving against per-call solvers looping (issue 16)
    ("batch", report_batch.write, False),
    ("failures", _Writer.failing, True),
    ("motion", _Writer.motion, False),  # velocity spikes, redundant-joint switching
    # the reference-based success rate beside qpbenchmark's criterion (issue 11)
    ("criteria", criteria_mod.build, False),
    ("claims", _Writer.claims, False),
    ("fit", _Writer.fit, False),  # issue 18: the claims under the fitted readings
    # the literature's published cases and networks: nothing unless the run has one
    ("literature", literature_mod.section, False),
    ("cases", _Writer.cases, False),
    # spatial arms in 3-D (issue 14): nothing unless the run has spatial scenarios
    ("spatial", spatial_mod.section, False),
    ("full tables", _Writer.overall, False),
    ("environment", _Writer.environment, False),
    ("sweep", _Writer.sweep, False),
]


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
        The paper's claims to check (default ``bench/report/claims.toml``).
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


def _no_steps(w: _Writer) -> None:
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
    w.failing()
    w.environment()


def _remove_stale(fig_dir: Path, written: set[Path]) -> None:
    """Drop figure files an earlier report left in ``fig_dir`` that this one did not write."""
    if not fig_dir.is_dir():
        return
    for p in fig_dir.iterdir():
        if p.suffix in (".png", ".svg", ".gif") and p not in written:
            p.unlink()
