"""The cases: the paper's figures redrawn for each scenario within the figure budget, the
animation of the shipped cases, and the per-scenario tables."""

from __future__ import annotations

from pathlib import Path

import scenarios as scenarios_pkg
from bench.results import metrics

from .. import failures, figures, scenario_figures, tables
from ..animation import frame_stride, write_gif
from ..document import Details, Figure, Heading, Para
from ..writer import FIGURES, Writer, display_path


def section(w: Writer) -> None:
    """The scenarios within the figure budget (``scenario_figures``: shipped first, then
    by name) with their figures (a spatial arm's are in the spatial section), then the
    tables of every other scenario with a collision, a fallback or an unfinished job;
    the rest are in the aggregated tables (and, with false optima only, in the
    failures table)."""
    res = w.res
    drawn = set(w.drawn)
    spatial = {n for n in drawn if isinstance(res.scenario(n), scenarios_pkg.SpatialScenario)}
    for base, names in res.case_groups():
        planar = [n for n in names if n in drawn and n not in spatial]
        if planar:
            case(w, base, planar, paper=all(res.is_shipped(n) for n in planar))
        elif any(n in drawn for n in names):  # a spatial arm: its 3-D figures are in
            shipped = all(res.is_shipped(n) for n in names if n in drawn)  # the spatial
            w.add(Heading(2, f"{'Case' if shipped else 'Scenario'} {base}"))  # section
            for name in names:
                if name in drawn:
                    scenario_tables(w, name)
    if w.left:
        w.add(
            Para(
                scenario_figures.left_out_text(res, w.budget, w.left, display_path(w.budget.source))
            )
        )
    serious = [n for n in failures.serious(res) if n not in drawn]
    for n in serious[: failures.MAX_SECTIONS]:
        w.add(Heading(2, f"Scenario {n}: a collision or an unfinished job"))
        scenario_tables(w, n, figure=False)
    others = len(res.scenario_names) - len(serious[: failures.MAX_SECTIONS]) - len(drawn)
    if others > 0:
        w.add(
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


def case(w: Writer, base: str, names: list[str], paper: bool = True) -> None:
    """A planar case's figures and tables; ``paper``: the shipped scenarios (the
    paper's figures redrawn, and the animation), else a scenario of the user's."""
    res = w.res
    w.add(Heading(2, f"Case {base}" if paper else f"Scenario {base}"))
    panels = []
    for name in names:
        tr = res.trajectory(name)
        if tr is None:
            w.add(
                Para(f"No reference-driven trajectory stored for {name}; its figures are left out.")
            )
            continue
        # a run with a longer arm too stores its extra joints' columns, empty here
        tr = tr.dropna(axis=1, how="all")
        sc = res.scenario(name)
        label = f"{name}: {'with' if sc.obstacles else 'without'} obstacle"
        panels.append((label, sc, tr))
    if panels:
        w.add(
            Heading(
                3,
                "The paper's figures, redrawn (reference-driven run)"
                if paper
                else "Motion, joint velocities and clearance (reference-driven run)",
            )
        )
        fig = " (paper Fig 4 / 6)" if paper else ""
        vfig = " (paper Fig 5 / 7)" if paper else ""
        w.figure(
            figures.motion_figure(panels, every=w.pose_every),
            f"{base}_motion",
            f"{base}: the arm's motion{fig}, a stick figure every "
            f"{w.pose_every} steps coloured "
            "by time, first and last pose bold; grey disc: obstacle; dashed circle: its "
            "margin (radius + d_min); "
            "dashed black: desired path; red: end effector.",
        )
        w.figure(
            figures.velocities_figure(panels),
            f"{base}_joint_velocities",
            f"{base}: joint velocities (deg/s) over time{vfig}; shaded: a link in "
            "danger (clearance <= d_min).",
        )
        for label, sc, tr in panels:
            if sc.obstacles:
                w.figure(
                    figures.clearance_figure(sc, tr, label),
                    f"{sc.name}_clearance",
                    f"{sc.name}: clearance per link (mm) with the d_min line, the intervals "
                    "each link is in danger, "
                    "and the redundant joint the fuzzy rules chose.",
                )
        if w.animate and paper:  # the shipped cases only: a GIF takes seconds
            label, sc, tr = next((p for p in panels if p[1].obstacles), panels[-1])
            gif = w.fig_dir / f"{sc.name}_animation.gif"
            write_gif(sc, tr, gif, f"{sc.name}: reference-driven run", stride=w.gif_stride)
            w.written.add(gif)
            every = frame_stride(len(tr), w.gif_stride)
            w.add(
                Figure(
                    Path(FIGURES) / gif.name,
                    f"{sc.name}: animation, every {every}th step; links in danger drawn red.",
                )
            )
    for name in names:
        scenario_tables(w, name)


def scenario_tables(w: Writer, name: str, figure: bool = True) -> None:
    res = w.res
    for p in res.profiles:
        st = res.replay(p)
        st = st[st["scenario"] == name]
        if figure and not st.empty:
            head = [n for n in w.headline_names(p) if n in set(st["solver"])]
            w.figure(
                figures.ecdf_figure(
                    metrics.per_step(st), w.styles, f"{name}, replay, profile {p}", head
                ),
                f"{name}_ecdf_{p}",
                f"{name}, profile {p}: fraction of steps passed within a per-step call time "
                "(what a user pays, front end included; ECDF, log axis), the headline "
                "solvers; a curve ends at the solver's pass rate.",
                head,
            )
        w.add(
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
