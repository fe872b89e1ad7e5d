"""The headline figures: time ECDF, Dolan-More profile and work-precision drawn for the
best few solvers of each group plus every network (``groups``), and the same figures with
one panel per group drawing all of its solvers."""

from __future__ import annotations

import pandas as pd

from bench.results import metrics
from bench.results.reader import pooled

from .. import figures
from ..document import Details, Heading, Para, Table
from ..formats import sci, us
from ..writer import Writer


def section(w: Writer) -> None:
    """The headline and per-group figures per profile, then the work-precision figure."""
    res = w.res
    w.add(
        Heading(2, "Figures"),
        Para(
            "Headline figures draw the best "
            f"{w.groups.best_per_group} solvers of each library group (by call-time SGM "
            "ratio) "
            "plus the exact solver and every network; the per-group figures below draw "
            "every solver, one panel per group. One colour and marker per solver "
            "throughout (shades of its group's colour)."
        ),
    )
    replay = res.replay()
    for p in res.profiles:
        st = replay[replay["profile"] == p]
        if st.empty:
            continue
        names = w.headline_names(p)
        ps = metrics.per_step(pooled(st))
        ratios = metrics.performance_ratios(pooled(st))
        n_prob = ratios[["scenario", "step"]].drop_duplicates().shape[0]
        present = set(ps["solver"])
        head = [n for n in names if n in present]
        groups = {
            g: [n for n in v if n in present]
            for g, v in w.by_group.items()
            if any(n in present for n in v)
        }
        w.figure(
            figures.ecdf_figure(
                ps, w.styles, f"All scenarios, replay, profile {p}: headline", head
            ),
            f"overall_ecdf_{p}",
            f"All scenarios, profile {p}: fraction of per-step problems passed within a "
            f"call time (what a user pays per step, the library's front end included; "
            f"ECDF, log axis), {len(head)} of {len(present)} solvers (the best "
            "of each group, the networks); a curve ends at the solver's pass rate.",
            head,
        )
        w.figure(
            figures.ecdf_figure(
                ps,
                w.styles,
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
        w.figure(
            figures.performance_profile_figure(
                ratios, w.styles, f"Dolan-More performance profile, profile {p}", head
            ),
            f"performance_profile_{p}",
            f"Profile {p}: Dolan-More performance profile over all {n_prob} per-step "
            "problems; ratio = solver's per-step call time / best passing solver's (of all "
            f"{len(present)}); a failure counts as a ratio above every other.",
            head,
        )
        w.figure(
            figures.group_panels_figure(
                "ecdf", ps, groups, w.styles, f"ECDF per solver group, profile {p}"
            ),
            f"groups_ecdf_{p}",
            f"Profile {p}: the ECDF of every solver, one panel per group.",
            sorted(present),
        )
        w.figure(
            figures.group_panels_figure(
                "profile",
                ratios,
                groups,
                w.styles,
                f"Performance profile per solver group, profile {p}",
            ),
            f"groups_profile_{p}",
            f"Profile {p}: the performance profile of every solver (ratios against the best "
            "of all), one panel per group.",
            sorted(present),
        )
    work_precision(w)


def work_precision(w: Writer) -> None:
    """Median error against median call time, one point per solver and profile."""
    res = w.res
    replay = res.replay()
    summ = metrics.summarise_steps(pooled(replay)) if not replay.empty else pd.DataFrame()
    if summ.empty:
        return
    pts = summ[["solver", "profile", "p50_call_time", "median_err_u", "max_err_u"]]
    head = sorted({n for p in res.profiles for n in w.headline_names(p)})
    w.figure(
        figures.work_precision_figure(
            pts,
            w.styles,
            "Work-precision, replay, all scenarios",
            networks=res.networks,
            extra=work_precision_curves(w.wp),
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
    w.add(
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
