"""Solver comparisons: per-step time ECDFs, Dolan-More performance profiles, work-precision.

Inputs come from ``bench.results.metrics`` (``per_step``, ``performance_ratios``,
``summarise_steps``); times in s there, drawn in us on log axes.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ...errors import SelectionError
from .style import plt

US = 1e6
#: errors below this are drawn on this line of a log axis (an exact solver's 0 error)
ERROR_FLOOR = 1e-16


def _legend_right(fig: Figure, ax: Any, n: int) -> None:
    ax.legend(
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        fontsize=7,
        ncols=1 if n <= 22 else 2,
        frameon=False,
    )


#: the SVG group id prefix of a solver's artists; the HTML report toggles them by it
GID_PREFIX = "solver:"


def _gid(name: str) -> str:
    return GID_PREFIX + name


def _rate(x: float) -> str:
    """A fraction as a percentage that never rounds a shortfall up to 100%."""
    return "100%" if x >= 1.0 else f"{np.floor(x * 1000) / 10:.1f}%"


#: the x-axis words of the work-precision figure's times (``summarise_steps`` columns)
WP_TIME_LABEL = {
    "p50_call_time": "per-step call time (us, what a user pays: front end included",
    "p50_time": "per-step native time (us, the library's own reported solve",
}
#: the x-axis words of each per-step time (``bench.results.metrics.TIME_COLUMNS``)
TIME_LABEL = {
    "call_time": "per-step call time t (us, what a user pays: front end included",
    "native_time": (
        "per-step native time t (us, the library's own reported solve, else the compiled call"
    ),
}


def draw_ecdf(
    ax: Any, per_step: pd.DataFrame, names: Sequence[str], styles: dict, time: str = "call_time"
) -> None:
    """ECDF lines of ``names`` on ``ax`` (see ``ecdf_figure``), on the ``time`` column."""
    for name in names:
        d = per_step[per_step["solver"] == name]
        st = styles[name]
        ok = np.sort(d.loc[d["passed"], time].to_numpy()) * US
        if ok.size == 0:
            ax.plot([], [], label=f"{name} (none passed)", color=st["color"], ls=st["linestyle"])
            continue
        y = np.arange(1, ok.size + 1) / len(d)
        (line,) = ax.step(
            np.clip(ok, 1e-3, None),
            y,
            where="post",
            color=st["color"],
            ls=st["linestyle"],
            lw=1.3,
            label=f"{name} ({_rate(ok.size / len(d))})",
        )
        line.set_gid(_gid(name))
    ax.set_xscale("log")
    ax.set_ylim(0, 1.02)


def ecdf_figure(
    per_step: pd.DataFrame,
    styles: dict[str, dict],
    title: str,
    names: Sequence[str] | None = None,
    time: str = "call_time",
) -> Figure:
    """Fraction of steps a solver *passed* within time t, vs t (us, log): one line per solver.

    ``per_step``: ``bench.results.metrics.per_step`` rows (solver, call_time and native_time s,
    passed); ``time``: which of the two is t (the call time a user pays, by default). A
    curve ends at the solver's pass rate; failed steps never count as solved. ``names``:
    the solvers to draw (default all, sorted).
    """
    fig, ax = plt.subplots(figsize=(9.5, 5.0), layout="constrained")
    names = list(names) if names is not None else sorted(per_step["solver"].unique())
    draw_ecdf(ax, per_step, names, styles, time)
    ax.set_xlabel(f"{TIME_LABEL[time]}; median over repeats; log scale)")
    ax.set_ylabel("fraction of steps passed within t")
    ax.set_title(title)
    _legend_right(fig, ax, len(names))
    return fig


def _taus(ratios: pd.DataFrame) -> np.ndarray:
    finite = ratios["ratio"][np.isfinite(ratios["ratio"])]
    tau_max = max(2.0, float(finite.max()) * 1.5) if len(finite) else 2.0
    return np.geomspace(1.0, tau_max, 400)


def draw_profile(
    ax: Any, ratios: pd.DataFrame, names: Sequence[str], styles: dict, taus: np.ndarray
) -> None:
    """Performance-profile lines of ``names`` on ``ax`` (see ``performance_profile_figure``)."""
    for name in names:
        r = np.sort(ratios.loc[ratios["solver"] == name, "ratio"].to_numpy())
        frac = np.searchsorted(r, taus, side="right") / len(r)
        st = styles[name]
        (line,) = ax.plot(
            taus,
            frac,
            color=st["color"],
            ls=st["linestyle"],
            lw=1.3,
            label=f"{name} (best on {_rate(float(np.mean(r <= 1.0)))})",
        )
        line.set_gid(_gid(name))
    ax.set_xscale("log")
    ax.set_xlim(1.0, taus[-1])
    ax.set_ylim(0, 1.02)


def performance_profile_figure(
    ratios: pd.DataFrame,
    styles: dict[str, dict],
    title: str,
    names: Sequence[str] | None = None,
) -> Figure:
    """Dolan-More profile: fraction of problems with ratio <= tau vs tau (log), per solver.

    ``ratios``: ``bench.results.metrics.performance_ratios`` rows (solver, ratio; inf = not passed),
    computed over every solver (so "best" means best of all); ``names``: the solvers to
    draw (default all).
    """
    fig, ax = plt.subplots(figsize=(9.5, 5.0), layout="constrained")
    names = list(names) if names is not None else sorted(ratios["solver"].unique())
    draw_profile(ax, ratios, names, styles, _taus(ratios))
    ax.set_xlabel(
        "tau: per-step call time / best passing solver's call time on that step (log scale)"
    )
    ax.set_ylabel("fraction of problems with ratio <= tau")
    ax.set_title(title)
    _legend_right(fig, ax, len(names))
    return fig


def group_panels_figure(
    kind: str,
    data: pd.DataFrame,
    groups: dict[str, list[str]],
    styles: dict[str, dict],
    title: str,
) -> Figure:
    """One panel per solver group, every solver of the group drawn in it, shared axes.

    ``kind``: ``"ecdf"`` (``data`` = ``bench.results.metrics.per_step`` rows) or ``"profile"``
    (``data`` = ``bench.results.metrics.performance_ratios`` rows over every solver).
    """
    if kind not in ("ecdf", "profile"):
        raise SelectionError.not_one_of("group_panels_figure", "kind", kind, ["ecdf", "profile"])
    k = len(groups)
    cols = 2 if k > 1 else 1
    rows = -(-k // cols)
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(6.2 * cols, 3.4 * rows),
        squeeze=False,
        sharex=True,
        sharey=True,
        layout="constrained",
    )
    taus = _taus(data) if kind == "profile" else None
    for ax, (g, names) in zip(axes.flat, groups.items()):
        if kind == "ecdf":
            draw_ecdf(ax, data, names, styles)
        else:
            assert taus is not None
            draw_profile(ax, data, names, styles, taus)
        ax.set_title(f"{g} ({len(names)})", fontsize=9)
        ax.legend(loc="best", fontsize=7, frameon=True, framealpha=0.85)
    for ax in list(axes.flat)[k:]:
        ax.set_visible(False)
    fig.supxlabel(
        "per-step call time t (us, front end included; log)"
        if kind == "ecdf"
        else "tau: per-step call time / best passing solver's on that step (log)"
    )
    fig.supylabel(
        "fraction of steps passed within t"
        if kind == "ecdf"
        else "fraction of problems with ratio <= tau"
    )
    fig.suptitle(title)
    return fig


def _sweep_panel(ax, extra: pd.DataFrame) -> None:
    """The networks' sweep: median time to reach each accuracy level, one curve per setting."""
    labels = sorted(extra["label"].unique())
    cmap = plt.get_cmap("tab20")
    for i, label in enumerate(labels):
        d = extra[extra["label"] == label].sort_values("error", ascending=False)
        ax.plot(
            d["time_s"] * US,
            d["error"],
            marker="o",
            ms=4,
            lw=1.0,
            color=cmap(i % 20),
            label=str(label),
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.invert_yaxis()
    ax.set_xlabel(
        "median solve time to reach the level (us, Solution.solve_time of the sweep's own "
        "problems; log scale)"
    )
    ax.set_ylabel("accuracy level reached\n(by at least half of the problems)")
    ax.set_title(
        "Networks' integration-step sweep (python -m bench work-precision; random poses of the "
        "paper's arm)"
    )
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7, ncol=1, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)


def work_precision_figure(
    points: pd.DataFrame,
    styles: dict[str, dict],
    title: str,
    networks: Sequence[str] = (),
    extra: pd.DataFrame | None = None,
    names: Sequence[str] | None = None,
    time: str = "p50_call_time",
) -> Figure:
    """Median error vs reference against the median per-step call time (``time``:
    ``p50_call_time``, or ``p50_time`` for the native time), one point per (solver,
    profile), a thin bar up to the max error, the profiles of one solver joined by a line;
    networks labelled.

    ``points``: columns solver, profile, ``time`` (s), median_err_u, max_err_u.
    ``extra``: optional curves from ``bench.experiments.work_precision`` (columns label,
    time_s, error):
    the networks' integration-step sweep on its own problems, drawn in a second panel
    below (a different measurement: time to reach each accuracy level).
    ``names``: the solvers to draw (default every solver of ``points``).
    """
    if extra is not None and not extra.empty:
        fig, (ax, ax2) = plt.subplots(
            2, 1, figsize=(9.5, 10), layout="constrained", height_ratios=[1.2, 1]
        )
        _sweep_panel(ax2, extra)
    else:
        fig, ax = plt.subplots(figsize=(9.5, 5.5), layout="constrained")
    if names is not None:
        points = points[points["solver"].isin(list(names))]
    names = sorted(points["solver"].unique())
    for name in names:
        d = points[points["solver"] == name].sort_values(time)
        st = styles[name]
        if not np.isfinite(d["median_err_u"].to_numpy(dtype=float)).any():
            ax.plot(
                [],
                [],
                ls="none",
                marker="*" if name in networks else st["marker"],
                color=st["color"],
                label=f"{name} (no solution)",
            )
            continue
        x = d[time].to_numpy() * US
        y = np.clip(d["median_err_u"].to_numpy(dtype=float), ERROR_FLOOR, None)
        net = name in networks
        y_max = np.clip(d["max_err_u"].to_numpy(dtype=float), ERROR_FLOOR, None)
        ax.vlines(x, y, y_max, color=st["color"], lw=0.8, alpha=0.6)
        ax.plot(
            x,
            y,
            color=st["color"],
            ls="-" if len(d) > 1 else "none",
            marker="*" if net else st["marker"],
            ms=11 if net else 6,
            mec="k" if net else st["color"],
            lw=1.0,
            label=name,
            gid=_gid(name),
        )
        if net:
            for xi, yi, prof in zip(x, y, d["profile"]):
                ax.annotate(
                    f"{name} ({prof})",
                    (xi, yi),
                    textcoords="offset points",
                    xytext=(5, 4),
                    fontsize=7,
                )
    ax.axhline(ERROR_FLOOR, color="0.6", lw=0.6, ls=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    errs = points["max_err_u"].to_numpy(dtype=float)
    top = float(np.nanmax(np.clip(errs, ERROR_FLOOR, None))) if np.isfinite(errs).any() else 1.0
    ax.set_ylim(ERROR_FLOOR / 10, max(top * 10, ERROR_FLOOR * 1e3))
    ax.set_xlabel(f"median {WP_TIME_LABEL[time]}; log scale)")
    ax.set_ylabel(
        f"max|u - u_ref| per step: median (marker) to max (bar)\n(log; <= {ERROR_FLOOR:g} drawn "
        f"at {ERROR_FLOOR:g})"
    )
    ax.set_title(title)
    _legend_right(fig, ax, len(names))
    return fig
