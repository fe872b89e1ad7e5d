"""The paper's figures of one case (Figs 4-7) and the avoidance diagnostics.

``motion_figure``: the arm as successive stick figures with the obstacle, its margin circle
(radius + d_min), the desired and the actual end-effector path, mm axes, equal aspect.
``velocities_figure``: joint velocities over time (deg/s). ``clearance_figure``: clearance
per link (mm) with the d_min line, the intervals each link is in danger, and the redundant
joint the fuzzy rules chose. Inputs: ``scenarios.Scenario`` objects and trajectory frames
(``Trajectory.frame()`` columns, SI units).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import pandas as pd
from matplotlib import cm, colors
from matplotlib.figure import Figure
from matplotlib.patches import Circle as CirclePatch

from .style import plt

MM = 1e3
#: colours of joints / links 1..n (the same in every figure)
JOINT_COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
Panel = tuple[str, Any, pd.DataFrame]  # (label, scenario, trajectory frame)


def n_joints(traj: pd.DataFrame) -> int:
    return sum(1 for c in traj.columns if c.startswith("q_") and c[2:].isdigit())


def n_links(traj: pd.DataFrame) -> int:
    return sum(1 for c in traj.columns if c.startswith("clearance_"))


def joint_positions(sc: Any, traj: pd.DataFrame) -> np.ndarray:
    """(steps + 1, n + 1, 2) m: base, joints and end effector at every step and after the last."""
    q = traj[[f"q_{i}" for i in range(n_joints(traj))]].to_numpy()
    dq = traj[[f"dq_{i}" for i in range(n_joints(traj))]].to_numpy()
    qs = np.vstack([q, q[-1] + dq[-1]])
    return np.stack([sc.arm.joint_positions(qk) for qk in qs])


def danger_intervals(t: np.ndarray, flags: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """Maximal runs of True in ``flags`` as [start, end) time intervals, s (each step lasts dt)."""
    out, start = [], None
    for k, f in enumerate(flags):
        if f and start is None:
            start = t[k]
        if not f and start is not None:
            out.append((start, t[k]))
            start = None
    if start is not None:
        out.append((start, t[-1] + dt))
    return out


def draw_obstacles(ax: Any, sc: Any, label: bool = True) -> None:
    """Filled obstacle circles and dashed margin circles (radius + d_min), mm."""
    d_min = sc.weighting.d_min
    for i, ob in enumerate(sc.obstacles):
        c = (ob.centre[0] * MM, ob.centre[1] * MM)
        ax.add_patch(
            CirclePatch(
                c,
                ob.radius * MM,
                color="0.45",
                alpha=0.8,
                zorder=1,
                label="obstacle" if label and i == 0 else None,
            )
        )
        ax.add_patch(
            CirclePatch(
                c,
                (ob.radius + d_min) * MM,
                fill=False,
                ls="--",
                ec="0.3",
                lw=1.0,
                zorder=1,
                label=f"margin (radius + d_min = {(ob.radius + d_min) * MM:g} mm)"
                if label and i == 0
                else None,
            )
        )


def workspace_limits(panels: Sequence[Panel]) -> tuple[tuple[float, float], tuple[float, float]]:
    """Common x and y limits (mm) covering every arm pose and obstacle margin of ``panels``."""
    pts = [joint_positions(sc, tr).reshape(-1, 2) * MM for _, sc, tr in panels]
    for _, sc, _ in panels:
        for ob in sc.obstacles:
            r = (ob.radius + sc.weighting.d_min) * MM
            c = np.array(ob.centre) * MM
            pts.append(np.array([c - r, c + r]))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.05 * (hi - lo).max()
    return (lo[0] - pad, hi[0] + pad), (lo[1] - pad, hi[1] + pad)


def draw_motion(
    ax: Any, sc: Any, traj: pd.DataFrame, every: int, norm: colors.Normalize, cmap: Any
) -> None:
    """Stick figures every ``every`` steps (and the last pose), coloured by time."""
    pos = joint_positions(sc, traj) * MM
    t = np.append(traj["t"].to_numpy(), traj["t"].iloc[-1] + sc.control.dt)
    draw_obstacles(ax, sc)
    ax.plot(
        traj["des_x"] * MM,
        traj["des_y"] * MM,
        ls="--",
        color="k",
        lw=1.2,
        zorder=4,
        label="desired path",
    )
    ax.plot(pos[:, -1, 0], pos[:, -1, 1], color="tab:red", lw=1.0, zorder=4, label="end effector")
    idx = list(range(0, len(pos), every))
    if idx[-1] != len(pos) - 1:
        idx.append(len(pos) - 1)
    for k in idx:
        bold = k in (0, len(pos) - 1)
        ax.plot(
            pos[k, :, 0],
            pos[k, :, 1],
            "-",
            color=cmap(norm(t[k])),
            lw=1.8 if bold else 0.8,
            alpha=1.0 if bold else 0.75,
            zorder=3 if bold else 2,
        )
        ax.plot(pos[k, 1:-1, 0], pos[k, 1:-1, 1], "o", ms=2.0, color=cmap(norm(t[k])), zorder=3)
    ax.plot([0], [0], marker="^", ms=9, color="k", zorder=5, ls="none", label="base")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")


def motion_figure(panels: Sequence[Panel], every: int = 16) -> Figure:
    """One subplot per (label, scenario, trajectory): the arm's motion (paper Figs 4 and 6),
    a pose every ``every`` steps."""
    t_end = max(float(tr["t"].iloc[-1]) + sc.control.dt for _, sc, tr in panels)
    norm, cmap = colors.Normalize(0.0, t_end), plt.get_cmap("viridis")
    xlim, ylim = workspace_limits(panels)
    aspect = (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
    w = 4.8 * len(panels) + 1.0
    fig, axes = plt.subplots(
        1, len(panels), figsize=(w, 4.8 * aspect + 0.9), squeeze=False, layout="constrained"
    )
    for ax, (label, sc, tr) in zip(axes[0], panels):
        draw_motion(ax, sc, tr, every, norm, cmap)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_title(label)
    handles, labels = _shared_legend_entries(axes[0])
    fig.legend(
        handles, labels, loc="outside lower center", ncols=min(5, len(labels)), frameon=False
    )
    fig.colorbar(
        cm.ScalarMappable(norm=norm, cmap=cmap),
        ax=list(axes[0]),
        label=f"time (s); a pose every {every} steps",
        shrink=0.8,
    )
    return fig


def _shared_legend_entries(axes: Sequence[Any]) -> tuple[list, list]:
    """Legend handles and labels of all ``axes``, each label once (for one figure legend)."""
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    return handles, labels


def _shade_danger(ax: Any, traj: pd.DataFrame, dt: float, label: bool) -> None:
    any_danger = np.zeros(len(traj), dtype=bool)
    for li in range(n_links(traj)):
        any_danger |= traj[f"danger_{li}"].to_numpy(dtype=bool)
    for i, (a, b) in enumerate(danger_intervals(traj["t"].to_numpy(), any_danger, dt)):
        ax.axvspan(
            a,
            b,
            color="tab:red",
            alpha=0.08,
            lw=0,
            label="a link in danger" if label and i == 0 else None,
        )


def velocities_figure(panels: Sequence[Panel]) -> Figure:
    """Joint velocities (deg/s) over time, one subplot per panel, same y range (Figs 5 and 7)."""
    fig, axes = plt.subplots(
        1,
        len(panels),
        figsize=(5.2 * len(panels), 3.6),
        squeeze=False,
        sharey=True,
        layout="constrained",
    )
    for ax, (label, sc, tr) in zip(axes[0], panels):
        t = tr["t"].to_numpy()
        for i in range(n_joints(tr)):
            v = np.degrees(tr[f"dq_{i}"].to_numpy() / sc.control.dt)
            ax.plot(
                t, v, color=JOINT_COLOURS[i % len(JOINT_COLOURS)], lw=1.3, label=f"joint {i + 1}"
            )
        _shade_danger(ax, tr, sc.control.dt, label=True)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("time (s)")
        ax.set_title(label)
        ax.set_xlim(0, t[-1] + sc.control.dt)
    axes[0][0].set_ylabel("joint velocity (deg/s)")
    handles, labels = _shared_legend_entries(axes[0])
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)
    return fig


def clearance_figure(sc: Any, traj: pd.DataFrame, label: str) -> Figure:
    """Clearance per link (mm) with d_min, the links in danger, and the redundant joint over
    time."""
    t = traj["t"].to_numpy()
    dt = sc.control.dt
    links = n_links(traj)
    fig, (ax1, ax2, ax3) = plt.subplots(
        3,
        1,
        figsize=(8.5, 6.4),
        sharex=True,
        layout="constrained",
        gridspec_kw={"height_ratios": [3, 1.1, 1.1]},
    )
    d_min = sc.weighting.d_min * MM
    for li in range(links):
        c = traj[f"clearance_{li}"].to_numpy() * MM
        ax1.plot(t, c, color=JOINT_COLOURS[li % len(JOINT_COLOURS)], lw=1.3, label=f"L{li + 1}")
    ax1.axhline(d_min, color="k", ls="--", lw=1.0, label=f"d_min = {d_min:g} mm")
    ax1.axhline(0.0, color="tab:red", lw=0.8, label="contact (0 mm)")
    _shade_danger(ax1, traj, dt, label=True)
    ax1.set_ylabel("clearance (mm)")
    ax1.set_ylim(
        bottom=min(
            -5.0,
            float(np.nanmin(traj[[f"clearance_{li}" for li in range(links)]].to_numpy())) * MM - 5,
        )
    )
    ax1.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax1.set_title(label)
    for li in range(links):
        flags = traj[f"danger_{li}"].to_numpy(dtype=bool)
        spans = [(a, b - a) for a, b in danger_intervals(t, flags, dt)]
        ax2.broken_barh(spans, (li + 0.6, 0.8), color=JOINT_COLOURS[li % len(JOINT_COLOURS)])
    ax2.set_yticks(range(1, links + 1), [f"L{li + 1}" for li in range(links)])
    ax2.set_ylim(0.4, links + 0.6)
    ax2.set_ylabel("in danger")
    rj = traj["redundant_joint"].to_numpy(dtype=float)
    ax3.step(t, np.where(rj < 0, 0, rj + 1), where="post", color="k", lw=1.2)
    ax3.set_yticks(
        range(0, n_joints(traj) + 1), ["none"] + [f"joint {i + 1}" for i in range(n_joints(traj))]
    )
    ax3.set_ylim(-0.4, n_joints(traj) + 0.4)
    ax3.set_ylabel("redundant\njoint")
    ax3.set_xlabel("time (s)")
    ax3.set_xlim(0, t[-1] + dt)
    return fig
