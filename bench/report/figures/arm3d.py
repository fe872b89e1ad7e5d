"""Figures of a spatial (3-D) arm from plain arrays: snapshots, clearance, joint velocities,
and an interactive view for report.html.

Inputs are SI arrays (m, s, rad/s), whatever robot model produced them:

- ``links``: (T, L+1, 3) m, the base, the joint / frame origins and the end effector at
  each of T instants; link ``l`` is the capsule from ``links[:, l]`` to ``links[:, l+1]``;
- ``radii``: (L,) m, the capsule radius of each link (> 0);
- ``capsules`` (optional): (T, L, 2, 3) m, each capsule's end points where the capsules
  are not the segments between consecutive ``links`` points (a URDF's collision capsules,
  which may sit inside one link); ``links`` (T, S, 3), any S >= 2, is then the arm's
  skeleton (drawn as a line) and ``radii`` and ``clearance`` have one entry per capsule;
- ``spheres``: (K, 4) m, obstacle centre x, y, z and radius (> 0); K may be 0;
- ``path``: (P, 3) m, the desired end-effector path;
- ``times``: (T,) s; ``clearance``: (T, L) m, each link's distance to the nearest obstacle
  surface; ``qdot``: (T, n) rad/s.

Axes are in mm and deg/s. ``snapshots`` draws the arm every ``every`` instants in three
views (3/4, top, side): the 3/4 view in matplotlib's 3-D axes, the top (x-y) and side
(x-z) views as exact orthographic projections, where a capsule's outline is a stadium and
a sphere's a circle, so clearances read true to scale. ``interactive_view`` returns a
self-contained HTML fragment (a canvas, a slider and plain inline JavaScript; no library,
nothing fetched) that the user rotates by dragging, zooms with the wheel and scrubs or
plays in time; under its orthographic projection a capsule is exactly a stroked segment
with round caps and a sphere a disc.

Each ``*_figure`` function returns a matplotlib Figure; ``snapshots``, ``clearance_plot``
and ``joint_velocity_plot`` write theirs as PNG and SVG (``style.save``) and return the
paths. Bad shapes or values raise ``bench.errors.ReportError`` naming the function, the
argument and the value.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np
from matplotlib import cm, colors
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon
from matplotlib.ticker import MaxNLocator

from ...errors import ReportError
from .arm import MM, danger_intervals
from .style import plt, save

#: the three views of ``snapshots``: (title, elevation deg, azimuth deg); the first is drawn
#: in 3-D axes, the others are orthographic projections onto (x, y) and (x, z)
VIEWS = (("3/4 view", 25.0, -60.0), ("top (x-y)", 90.0, -90.0), ("side (x-z)", 0.0, -90.0))
#: points per half circle of a capsule's outline / around a sphere's surface
_ARC = 16


def link_colour(i: int) -> Any:
    """The colour of link (or joint) ``i`` (0-based) in every 3-D figure (tab10, cycling)."""
    return plt.get_cmap("tab10")(i % 10)


# ------------------------------------------------------------------ validation


def _array(
    where: str, name: str, a: Any, ndim: int, last: int | None, inf_ok: bool = False
) -> np.ndarray:
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as e:
        raise ReportError(f"{where}: {name} is not an array of numbers ({e})") from None
    dims = ["N"] * (ndim - 1) + [str(last) if last else "N"]
    want = "(" + ", ".join(dims) + ("," if ndim == 1 else "") + ")"
    if arr.ndim != ndim:
        raise ReportError(f"{where}: {name} must have shape {want}, got shape {arr.shape}")
    if last is not None and arr.shape[-1] != last:
        raise ReportError(
            f"{where}: {name} must have shape {want}, got shape {arr.shape} "
            f"(last dimension {arr.shape[-1]}, expected {last})"
        )
    ok = np.isfinite(arr) | (inf_ok & (arr == np.inf))
    if not np.all(ok):
        bad = tuple(int(i) for i in np.argwhere(~ok)[0])
        raise ReportError(f"{where}: {name}{list(bad)} = {arr[bad]} is not finite")
    return arr


def _positive(where: str, name: str, a: np.ndarray) -> None:
    """Refuse a radius <= 0: ``name`` formats the element's name from its index ``i``."""
    if a.size and a.min() <= 0.0:
        i = int(np.argmin(a))
        raise ReportError(f"{where}: {name.format(i=i)} = {a[i]:g} m, a radius must be > 0")


class Geometry(NamedTuple):
    """Checked arrays of one run (m): ``links`` (T, S, 3) the skeleton, ``caps`` (T, L, 2, 3)
    the capsules' end points, ``radii`` (L,), ``spheres`` (K, 4), ``path`` (P, 3)."""

    links: np.ndarray
    caps: np.ndarray
    radii: np.ndarray
    spheres: np.ndarray
    path: np.ndarray


def check_geometry(
    where: str, links: Any, radii: Any, spheres: Any, path: Any, capsules: Any = None
) -> Geometry:
    """The arrays as floats of the documented shapes; without ``capsules``, capsule ``l``
    is the segment ``links[:, l]`` - ``links[:, l+1]``.

    Raises
    ------
    ReportError
        A wrong number of dimensions or last dimension, fewer than one instant or one link,
        ``len(radii) != L``, capsules for another number of instants, a non-finite value, or
        a radius <= 0; the message starts with ``where`` (the calling function) and names
        the argument and the value.
    """
    lk = _array(where, "links", links, 3, 3)
    if lk.shape[0] < 1 or lk.shape[1] < 2:
        raise ReportError(
            f"{where}: links must hold at least one instant and two points (one link), "
            f"got shape {lk.shape}"
        )
    r = _array(where, "radii", radii, 1, None)
    if capsules is None:
        caps = np.stack([lk[:, :-1], lk[:, 1:]], axis=2)
        if r.shape[0] != lk.shape[1] - 1:
            raise ReportError(
                f"{where}: radii has {r.shape[0]} entries but links has {lk.shape[1] - 1} "
                f"links (shape {lk.shape}: L+1 = {lk.shape[1]} points)"
            )
    else:
        caps = _array(where, "capsules", capsules, 4, 3)
        if caps.shape[:3] != (lk.shape[0], r.shape[0], 2):
            raise ReportError(
                f"{where}: capsules must have shape (T, L, 2, 3) = ({lk.shape[0]}, "
                f"{r.shape[0]}, 2, 3) (T from links, L from radii), got shape {caps.shape}"
            )
    if r.size == 0:
        raise ReportError(f"{where}: radii is empty; at least one capsule is needed")
    _positive(where, "radii[{i}]", r)
    sp_in = np.asarray(spheres, dtype=float)
    sp = _array(where, "spheres", sp_in.reshape(0, 4) if sp_in.size == 0 else sp_in, 2, 4)
    _positive(where, "spheres[{i}, 3] (radius)", sp[:, 3])
    p = _array(where, "path", path, 2, 3)
    return Geometry(lk, caps, r, sp, p)


def check_names(where: str, names: Sequence[str] | None, n: int) -> list[str]:
    """``names`` of the ``n`` capsules (default ``L1``, ``L2``, ...); one per capsule."""
    if names is None or len(names) == 0:
        return [f"L{i + 1}" for i in range(n)]
    if len(names) != n:
        raise ReportError(f"{where}: names has {len(names)} entries but there are {n} capsules")
    return [str(x) for x in names]


def check_series(where: str, times: Any, name: str, values: Any) -> tuple[np.ndarray, np.ndarray]:
    """``times`` (T,) and ``values`` (T, N) as float arrays; T must agree, times increase.
    A ``clearance`` may hold +inf (no obstacle, as in ``Trajectory.frame()``), never nan."""
    t = _array(where, "times", times, 1, None)
    v = _array(where, name, values, 2, None, inf_ok=name == "clearance")
    if v.shape[0] != t.shape[0]:
        raise ReportError(
            f"{where}: {name} has {v.shape[0]} rows (shape {v.shape}) but times has "
            f"{t.shape[0]} entries; one row per instant"
        )
    if t.size > 1 and np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ReportError(f"{where}: times must increase, but times[{i + 1}] = {t[i + 1]:g} s")
    return t, v


def _check_times(where: str, times: Any, n: int) -> np.ndarray:
    """``times`` (n,) s, increasing: one per instant of ``links`` (n instants)."""
    t = _array(where, "times", times, 1, None)
    if len(t) != n:
        raise ReportError(
            f"{where}: times has {len(t)} entries but links has {n} instants; one time per instant"
        )
    check_series(where, t, "links", np.zeros((n, 1)))
    return t


def _check_d_min(where: str, d_min: float | None) -> float | None:
    if d_min is None:
        return None
    d = float(d_min)
    if not np.isfinite(d) or d < 0.0:
        raise ReportError(f"{where}: d_min = {d_min} m, must be finite and >= 0")
    return d


# ------------------------------------------------------------------ snapshots


def pose_indices(n: int, every: int) -> list[int]:
    """Instants drawn by ``snapshots``: 0, every, 2 every, ... and the last."""
    if every < 1:
        raise ReportError(f"arm3d: every must be >= 1, got {every}")
    idx = list(range(0, n, every))
    if idx[-1] != n - 1:
        idx.append(n - 1)
    return idx


def stadium(p0: np.ndarray, p1: np.ndarray, r: float) -> np.ndarray:
    """(2 * (_ARC + 1), 2) outline of the 2-D capsule of radius ``r`` around segment p0-p1
    (the orthographic projection of a 3-D capsule onto a coordinate plane)."""
    d = p1 - p0
    ang = np.arctan2(d[1], d[0]) if np.hypot(*d) > 0 else 0.0
    a0 = ang + np.linspace(np.pi / 2, 3 * np.pi / 2, _ARC + 1)  # the cap around p0
    a1 = ang + np.linspace(-np.pi / 2, np.pi / 2, _ARC + 1)  # the cap around p1
    cap0 = p0 + r * np.column_stack([np.cos(a0), np.sin(a0)])
    cap1 = p1 + r * np.column_stack([np.cos(a1), np.sin(a1)])
    return np.vstack([cap0, cap1])


def _limits(g: Geometry, d_min: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) mm per axis covering every capsule, sphere (with its margin) and the path."""
    rmax = float(g.radii.max())
    ends = g.caps.reshape(-1, 3)
    pts = [g.links.reshape(-1, 3), ends - rmax, ends + rmax]
    if len(g.path):
        pts.append(g.path)
    if len(g.spheres):
        m = g.spheres[:, 3:4] + (d_min or 0.0)
        pts += [g.spheres[:, :3] - m, g.spheres[:, :3] + m]
    allp = np.vstack(pts) * MM
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.04 * float((hi - lo).max())
    return lo - pad, hi + pad


def _sphere_surface(c: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, _ARC + 1), np.linspace(0, np.pi, _ARC // 2 + 1))
    return (
        c[0] + r * np.cos(u) * np.sin(v),
        c[1] + r * np.sin(u) * np.sin(v),
        c[2] + r * np.cos(v),
    )


def _draw_3d(
    ax: Any, pos: np.ndarray, sp: np.ndarray, p: np.ndarray, idx: list[int], tc: Any
) -> None:
    for s in sp * MM:
        ax.plot_surface(*_sphere_surface(s[:3], s[3]), color="0.55", alpha=0.35, lw=0)
    if len(p):
        ax.plot(*(p * MM).T, ls="--", color="k", lw=1.1)
    ax.plot(*pos[:, -1].T, color="tab:red", lw=0.9)
    for k in idx:
        bold = k in (idx[0], idx[-1])
        ax.plot(*pos[k].T, "-", color=tc(k), lw=2.2 if bold else 0.8, alpha=1.0 if bold else 0.7)
        ax.plot(*pos[k, 1:-1].T, "o", ms=1.8, color=tc(k))
    ax.plot(*pos[0, 0:1].T, marker="^", ms=8, color="k", ls="none")


def _draw_plane(
    ax: Any,
    axes: tuple[int, int],
    g: Geometry,
    idx: list[int],
    tc: Any,
    d_min: float | None,
    label: bool,
) -> None:
    """An orthographic view onto the plane of coordinates ``axes`` (0 = x, 1 = y, 2 = z);
    the first and last drawn poses as capsule outlines, the others as stick figures."""
    i, j = axes
    pos, caps, r, sp, p = g.links * MM, g.caps * MM, g.radii * MM, g.spheres, g.path
    for n, s in enumerate(sp * MM):
        c = (s[i], s[j])
        ax.add_patch(
            CirclePatch(
                c,
                s[3],
                color="0.45",
                alpha=0.7,
                zorder=1,
                label="sphere obstacle" if label and n == 0 else None,
            )
        )
        if d_min:
            ax.add_patch(
                CirclePatch(
                    c,
                    s[3] + d_min * MM,
                    fill=False,
                    ls="--",
                    ec="0.3",
                    lw=0.9,
                    zorder=1,
                    label=f"margin (radius + d_min, d_min = {d_min * MM:g} mm)"
                    if label and n == 0
                    else None,
                )
            )
    if len(p):
        ax.plot(
            p[:, i] * MM,
            p[:, j] * MM,
            ls="--",
            color="k",
            lw=1.1,
            zorder=4,
            label="desired path" if label else None,
        )
    ax.plot(
        pos[:, -1, i],
        pos[:, -1, j],
        color="tab:red",
        lw=0.9,
        zorder=4,
        label="end effector" if label else None,
    )
    for k in idx:
        if k in (idx[0], idx[-1]):
            for li in range(len(r)):
                out = stadium(caps[k, li, 0, [i, j]], caps[k, li, 1, [i, j]], r[li])
                ax.add_patch(
                    Polygon(out, closed=True, fc=tc(k), ec=tc(k), alpha=0.35, lw=0.8, zorder=3)
                )
        ax.plot(pos[k, :, i], pos[k, :, j], "-", color=tc(k), lw=0.8, alpha=0.8, zorder=3)
    ax.plot(
        pos[0, 0, i],
        pos[0, 0, j],
        marker="^",
        ms=8,
        color="k",
        ls="none",
        zorder=5,
        label="base" if label else None,
    )
    ax.set_aspect("equal")
    names = "xyz"
    ax.set_xlabel(f"{names[i]} (mm)")
    ax.set_ylabel(f"{names[j]} (mm)")


def snapshots_figure(
    links: Any,
    radii: Any,
    spheres: Any,
    path: Any,
    path_name: str,
    *,
    times: Any = None,
    every: int = 16,
    d_min: float | None = None,
    title: str = "",
    capsules: Any = None,
) -> Figure:
    """The arm every ``every`` instants with the spheres and the path, in the three ``VIEWS``.

    Parameters
    ----------
    links, radii, spheres, path : array_like
        (T, L+1, 3), (L,), (K, 4), (P, 3), m (the module's docstring).
    path_name : str
        Names the path in the legend (e.g. ``line``, ``circle``).
    times : array_like, optional
        (T,) s, colours the poses by time; default: by instant index.
    every : int
        Instants between two drawn poses (the first and last are always drawn, bold, and
        as capsule outlines in the projected views).
    d_min : float, optional
        The danger distance (m): dashed margin circles (radius + d_min) in the projected views.
    title : str
        Figure title.
    capsules : array_like, optional
        (T, L, 2, 3) m, the capsules' end points (the module's docstring).
    """
    where = "arm3d.snapshots"
    g = check_geometry(where, links, radii, spheres, path, capsules)
    d = _check_d_min(where, d_min)
    T = len(g.links)
    t = _check_times(where, times, T) if times is not None else None
    idx = pose_indices(T, every)
    scale = t if t is not None else np.arange(T, dtype=float)
    norm, cmap = colors.Normalize(float(scale[0]), float(scale[-1]) or 1.0), plt.get_cmap("viridis")

    def tc(k: int) -> Any:
        return cmap(norm(scale[k]))

    lo, hi = _limits(g, d)
    # a wider gap between columns leaves room for the 3-D axes' z label
    fig = plt.figure(figsize=(15.0, 5.0), layout=ConstrainedLayoutEngine(wspace=0.06))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    _draw_3d(ax3, g.links * MM, g.spheres, g.path, idx, tc)
    ax3.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax3.set_box_aspect(tuple(hi - lo))
    # ticks in proportion to each side of the box: on its own, matplotlib ticks a short
    # side (the UR5's y) as finely as a long one and its labels run into each other
    span = hi - lo
    for axis, side in zip((ax3.xaxis, ax3.yaxis, ax3.zaxis), span):
        axis.set_major_locator(MaxNLocator(nbins=max(1, int(6 * side / span.max()))))
    ax3.view_init(elev=VIEWS[0][1], azim=VIEWS[0][2])
    ax3.set_xlabel("x (mm)")
    ax3.set_ylabel("y (mm)")
    ax3.set_zlabel("z (mm)")
    ax3.set_title(VIEWS[0][0])
    flat = []
    for n, (view, axes) in enumerate(zip(VIEWS[1:], ((0, 1), (0, 2)))):
        ax = fig.add_subplot(1, 3, n + 2)
        _draw_plane(ax, axes, g, idx, tc, d, label=n == 0)
        ax.set_xlim(lo[axes[0]], hi[axes[0]])
        ax.set_ylim(lo[axes[1]], hi[axes[1]])
        ax.set_title(view[0])
        flat.append(ax)
    handles, labels = flat[0].get_legend_handles_labels()
    labels = [f"desired path ({path_name})" if lab == "desired path" else lab for lab in labels]
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), frameon=False)
    what = "time (s)" if t is not None else "instant"
    fig.colorbar(
        cm.ScalarMappable(norm=norm, cmap=cmap),
        ax=flat,
        label=f"{what}; a pose every {every} instants",
        shrink=0.8,
    )
    if title:
        fig.suptitle(title)
    return fig


def snapshots(
    links: Any,
    radii: Any,
    spheres: Any,
    path: Any,
    path_name: str,
    out: Path,
    **kw: Any,
) -> list[Path]:
    """``snapshots_figure(...)`` written to ``out`` + ``.png`` / ``.svg`` (``out``: a path
    without suffix, e.g. ``figures/panda_line_snapshots``); returns the two paths.
    Keywords: those of ``snapshots_figure``."""
    return _save(snapshots_figure(links, radii, spheres, path, path_name, **kw), out)


def _save(fig: Figure, out: Path) -> list[Path]:
    out = Path(out)
    return list(save(fig, out.parent, out.name))


# ------------------------------------------------------------------ time series


def _shade(ax: Any, t: np.ndarray, danger: np.ndarray | None, label: bool) -> None:
    """Shade the instants where any link is in danger (each instant lasts until the next)."""
    if danger is None or not danger.any():
        return
    dt = float(t[-1] - t[-2]) if len(t) > 1 else 1.0
    for n, (a, b) in enumerate(danger_intervals(t, np.asarray(danger.any(axis=1)), dt)):
        ax.axvspan(
            a,
            b,
            color="tab:red",
            alpha=0.08,
            lw=0,
            label="a link in danger" if label and n == 0 else None,
        )


def clearance_figure(
    times: Any, clearance: Any, d_min: float, title: str = "", names: Sequence[str] | None = None
) -> Figure:
    """Clearance per link (mm) over time with the danger margin ``d_min`` (m) and contact.

    Parameters
    ----------
    times : array_like
        (T,) s.
    clearance : array_like
        (T, L) m, each link's distance to the nearest sphere's surface (< 0: penetration).
    d_min : float
        The danger distance (m), drawn dashed; instants with a link within it are shaded.
    title : str
        Axes title.
    names : sequence of str, optional
        One legend entry per column (default ``L1``, ``L2``, ...).
    """
    where = "arm3d.clearance_plot"
    t, c = check_series(where, times, "clearance", clearance)
    d = _check_d_min(where, d_min)
    assert d is not None
    labels = check_names(where, names, c.shape[1])
    fig, ax = plt.subplots(figsize=(8.5, 3.8), layout="constrained")
    for li in range(c.shape[1]):
        ax.plot(t, c[:, li] * MM, color=link_colour(li), lw=1.3, label=labels[li])
    ax.axhline(d * MM, color="k", ls="--", lw=1.0, label=f"d_min = {d * MM:g} mm")
    ax.axhline(0.0, color="tab:red", lw=0.8, label="contact (0 mm)")
    _shade(ax, t, c <= d, label=True)
    fin = c[np.isfinite(c)]
    ax.set_ylim(bottom=min(-5.0, float(fin.min()) * MM - 5.0) if fin.size else -5.0)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("clearance (mm)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title:
        ax.set_title(title)
    return fig


def clearance_plot(
    times: Any,
    clearance: Any,
    d_min: float,
    out: Path,
    title: str = "",
    names: Sequence[str] | None = None,
) -> list[Path]:
    """``clearance_figure`` written to ``out`` + ``.png`` / ``.svg``; returns the paths."""
    return _save(clearance_figure(times, clearance, d_min, title, names), out)


def joint_velocity_figure(
    times: Any,
    qdot: Any,
    title: str = "",
    clearance: Any = None,
    d_min: float | None = None,
) -> Figure:
    """Joint velocities (deg/s) over time, one line per joint.

    Parameters
    ----------
    times : array_like
        (T,) s.
    qdot : array_like
        (T, n) rad/s.
    title : str
        Axes title.
    clearance, d_min : array_like (T, L) m and float m, optional
        Given both, the instants with a link within ``d_min`` of a sphere are shaded.
    """
    where = "arm3d.joint_velocity_plot"
    t, v = check_series(where, times, "qdot", qdot)
    danger = None
    if clearance is not None and d_min is not None:
        _, c = check_series(where, times, "clearance", clearance)
        danger = c <= _check_d_min(where, d_min)
    fig, ax = plt.subplots(figsize=(8.5, 3.6), layout="constrained")
    for i in range(v.shape[1]):
        ax.plot(t, np.degrees(v[:, i]), color=link_colour(i), lw=1.2, label=f"joint {i + 1}")
    _shade(ax, t, danger, label=True)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlim(float(t[0]), float(t[-1]))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint velocity (deg/s)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title:
        ax.set_title(title)
    return fig


def joint_velocity_plot(times: Any, qdot: Any, out: Path, title: str = "", **kw: Any) -> list[Path]:
    """``joint_velocity_figure`` written to ``out`` + ``.png`` / ``.svg``; returns the paths.
    Keywords: ``clearance``, ``d_min`` (shading)."""
    return _save(joint_velocity_figure(times, qdot, title, **kw), out)


# ------------------------------------------------------------------ interactive view

#: the view's script (plain JavaScript, no library, no network): defines
#: ``window.arm3dView(root)`` once per page and runs it on the fragment it ends. An
#: orthographic camera turned by yaw (about z) and pitch: screen x = x', screen up =
#: z cos(pitch) + y' sin(pitch), depth = y' cos(pitch) - z sin(pitch), y' and x' the
#: coordinates after the yaw; capsules and spheres are painted far to near.
VIEW_JS = r"""
if(!window.arm3dView){window.arm3dView=function(root){
var D=JSON.parse(root.querySelector('script.arm3d-data').textContent);
var cv=root.querySelector('canvas'),g=cv.getContext('2d');
var sl=root.querySelector('input.arm3d-t'),bt=root.querySelector('button.arm3d-play');
var lab=root.querySelector('.arm3d-label'),F=D.frames.length,L=D.radii.length;
var lo=[1e12,1e12,1e12],hi=[-1e12,-1e12,-1e12],rmax=Math.max.apply(null,D.radii);
function grow(p,m){for(var i=0;i<3;i++){lo[i]=Math.min(lo[i],p[i]-m);
 hi[i]=Math.max(hi[i],p[i]+m);}}
D.frames.forEach(function(f){f.forEach(function(p){grow(p,rmax);});});
D.spheres.forEach(function(s){grow(s,s[3]);});D.path.forEach(function(p){grow(p,0);});
var c=[0,1,2].map(function(i){return (lo[i]+hi[i])/2;});
var R=0.5*Math.hypot(hi[0]-lo[0],hi[1]-lo[1],hi[2]-lo[2])||1;
var home={yaw:-0.6,pitch:0.45,zoom:1},v={yaw:home.yaw,pitch:home.pitch,zoom:1},k=0,timer=null;
function proj(p){var x=p[0]-c[0],y=p[1]-c[1],z=p[2]-c[2];
 var cy=Math.cos(v.yaw),sy=Math.sin(v.yaw),cp=Math.cos(v.pitch),sp=Math.sin(v.pitch);
 var x1=cy*x-sy*y,y1=sy*x+cy*y,s=v.zoom*0.48*Math.min(cv.width,cv.height)/R;
 return [cv.width/2+x1*s,cv.height/2-(z*cp+y1*sp)*s,y1*cp-z*sp,s];}
function poly(pts,col,w,dash){if(!pts.length)return;g.setLineDash(dash||[]);g.strokeStyle=col;
 g.lineWidth=w;g.beginPath();pts.forEach(function(p,i){var q=proj(p);
 if(i)g.lineTo(q[0],q[1]);else g.moveTo(q[0],q[1]);});g.stroke();g.setLineDash([]);}
function grid(){var st=Math.pow(10,Math.floor(Math.log10(R/2))),n=Math.ceil(R/st);
 var gx=Math.round(c[0]/st)*st,gy=Math.round(c[1]/st)*st,z=lo[2];
 for(var i=-n;i<=n;i++){poly([[gx+i*st,gy-n*st,z],[gx+i*st,gy+n*st,z]],'#e4e4e4',1);
  poly([[gx-n*st,gy+i*st,z],[gx+n*st,gy+i*st,z]],'#e4e4e4',1);}
 var b=D.frames[0][0],a=0.25*R;poly([b,[b[0]+a,b[1],b[2]]],'#d62728',2);
 poly([b,[b[0],b[1]+a,b[2]]],'#2ca02c',2);poly([b,[b[0],b[1],b[2]+a]],'#1f77b4',2);
 g.fillStyle='#555';g.font='11px sans-serif';['x','y','z'].forEach(function(t,i){
  var e=b.slice();e[i]+=a*1.12;var q=proj(e);g.fillText(t,q[0]-3,q[1]+4);});}
function draw(){g.setTransform(1,0,0,1,0,0);g.fillStyle='#fff';g.fillRect(0,0,cv.width,cv.height);
 grid();var f=D.frames[k],dn=D.danger?D.danger[k]:null,it=[];
 poly(D.frames[0],'#bbb',1);
 D.spheres.forEach(function(s){var q=proj(s);it.push({d:q[2],f:function(){var r=s[3]*q[3];
  var gr=g.createRadialGradient(q[0]-r/3,q[1]-r/3,r/8,q[0],q[1],r);
  gr.addColorStop(0,'#d8d8d8');gr.addColorStop(1,'#7a7a7a');g.globalAlpha=0.85;
  g.fillStyle=gr;g.beginPath();g.arc(q[0],q[1],r,0,2*Math.PI);g.fill();g.globalAlpha=1;
  if(D.dmin){g.setLineDash([4,4]);g.strokeStyle='#555';g.lineWidth=1;g.beginPath();
   g.arc(q[0],q[1],(s[3]+D.dmin)*q[3],0,2*Math.PI);g.stroke();g.setLineDash([]);}}});});
 for(var l=0;l<L;l++){(function(l){var e=D.caps?D.caps[k][l]:[f[l],f[l+1]];
  var a=proj(e[0]),b=proj(e[1]);
  it.push({d:(a[2]+b[2])/2,f:function(){var w=2*D.radii[l]*a[3];g.lineCap='round';
   g.beginPath();g.moveTo(a[0],a[1]);g.lineTo(b[0],b[1]);g.strokeStyle='#222';
   g.lineWidth=w+2;g.stroke();g.strokeStyle=dn&&dn[l]?'#d62728':'#4a7bb7';g.lineWidth=w;
   g.stroke();}});})(l);}
 it.sort(function(a,b){return b.d-a.d;});it.forEach(function(x){x.f();});
 if(D.caps)poly(f,'rgba(0,0,0,0.5)',1);
 f.slice(1).forEach(function(p){var q=proj(p);g.fillStyle='#111';g.beginPath();
  g.arc(q[0],q[1],2,0,2*Math.PI);g.fill();});
 poly(D.path,'#000',1.2,[6,4]);
 poly(D.frames.slice(0,k+1).map(function(fr){return fr[fr.length-1];}),'#d62728',1.2);
 var bad=[];if(dn)dn.forEach(function(x,i){if(x)bad.push(D.names[i]);});
 lab.textContent='t = '+D.t[k].toFixed(3)+' s (frame '+(k+1)+' of '+F+')'+
  (dn?'; links in danger (red): '+(bad.join(', ')||'none'):'');}
var drag=null;cv.addEventListener('pointerdown',function(e){drag=[e.clientX,e.clientY];
 cv.setPointerCapture(e.pointerId);});
cv.addEventListener('pointerup',function(){drag=null;});
cv.addEventListener('pointermove',function(e){if(!drag)return;v.yaw+=(e.clientX-drag[0])*0.01;
 v.pitch=Math.max(-1.57,Math.min(1.57,v.pitch+(e.clientY-drag[1])*0.01));
 drag=[e.clientX,e.clientY];draw();});
cv.addEventListener('wheel',function(e){e.preventDefault();v.zoom*=e.deltaY<0?1.15:1/1.15;
 draw();},{passive:false});
cv.addEventListener('dblclick',function(){v.yaw=home.yaw;v.pitch=home.pitch;v.zoom=1;draw();});
sl.addEventListener('input',function(){k=+sl.value;draw();});
function stop(){clearInterval(timer);timer=null;bt.textContent='play';}
bt.addEventListener('click',function(){if(timer){stop();return;}if(k>=F-1)k=0;
 bt.textContent='pause';timer=setInterval(function(){k=Math.min(k+1,F-1);sl.value=k;draw();
 if(k>=F-1)stop();},D.ms);});
draw();};}
window.arm3dView(document.currentScript.parentNode);
"""


def view_data(
    links: Any,
    radii: Any,
    spheres: Any,
    path: Any,
    *,
    times: Any = None,
    clearance: Any = None,
    d_min: float | None = None,
    every: int = 1,
    capsules: Any = None,
    names: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The data ``interactive_view`` embeds (JSON): mm rounded to 0.1 mm, s to 1 us.

    Keys: ``frames`` (F, S, 3) the skeleton at ``pose_indices(T, every)``, ``caps``
    (F, L, 2, 3) the capsules' end points when ``capsules`` is given (else None: the
    segments of ``frames``), ``t`` (F,) s, ``radii`` (L,), ``names`` (L,), ``spheres``
    (K, 4), ``path`` (P, 3), ``dmin`` (mm or None), ``danger`` (F, L) 0/1 (clearance <=
    d_min) or None, ``ms`` the play interval (ms per frame: real time, within 30-200 ms).
    """
    where = "arm3d.interactive_view"
    g = check_geometry(where, links, radii, spheres, path, capsules)
    lk, r = g.links, g.radii
    d = _check_d_min(where, d_min)
    t = (
        _check_times(where, times, len(lk))
        if times is not None
        else np.arange(len(lk), dtype=float)
    )
    idx = pose_indices(len(lk), every)
    danger = None
    if clearance is not None and d is not None:
        _, c = check_series(where, t, "clearance", clearance)
        if c.shape[1] != len(r):
            raise ReportError(
                f"{where}: clearance has {c.shape[1]} columns (shape {c.shape}) but there "
                f"are {len(r)} capsules; one column per capsule"
            )
        danger = (c[idx] <= d).astype(int).tolist()
    step = float(np.median(np.diff(t[idx]))) if len(idx) > 1 else 0.1

    def mm(a: np.ndarray) -> Any:
        return np.round(a * MM, 1).tolist()

    return {
        "frames": mm(lk[idx]),
        "caps": None if capsules is None else mm(g.caps[idx]),
        "t": np.round(t[idx], 6).tolist(),
        "radii": mm(r),
        "names": check_names(where, names, len(r)),
        "spheres": mm(g.spheres),
        "path": mm(g.path),
        "dmin": None if d is None else round(d * MM, 3),
        "danger": danger,
        "ms": int(np.clip(round(step * 1000.0), 30, 200)),
    }


def interactive_view(
    links: Any,
    radii: Any,
    spheres: Any,
    path: Any,
    *,
    times: Any = None,
    clearance: Any = None,
    d_min: float | None = None,
    every: int = 1,
    name: str = "arm",
    title: str = "",
    capsules: Any = None,
    names: Sequence[str] | None = None,
) -> str:
    """A self-contained HTML fragment: the arm's motion in 3-D, to rotate (drag), zoom
    (wheel), reset (double-click) and scrub (slider) or play in time.

    Parameters
    ----------
    links, radii, spheres, path : array_like
        (T, L+1, 3), (L,), (K, 4), (P, 3), m (the module's docstring).
    times : array_like, optional
        (T,) s (default: the instant index).
    clearance : array_like, optional
        (T, L) m; with ``d_min``, links within ``d_min`` of a sphere are drawn red.
    d_min : float, optional
        The danger distance (m): a dashed margin circle around each sphere.
    every : int
        Embed every ``every``-th instant (and the last): the fragment holds about
        ``(L+1) * 3 * T / every`` numbers of up to 7 characters.
    name : str
        Makes the element's id (``arm3d-<name>``).
    title : str
        A line above the view.
    capsules : array_like, optional
        (T, L, 2, 3) m, the capsules' end points (the module's docstring).
    names : sequence of str, optional
        The capsules' names in the danger list (default ``L1``, ``L2``, ...).

    Returns
    -------
    str
        ``<div class="arm3d">`` holding a canvas, a play button, a time slider, the data
        (``<script type="application/json">``) and ``VIEW_JS``; nothing is fetched.
    """
    data = view_data(
        links,
        radii,
        spheres,
        path,
        times=times,
        clearance=clearance,
        d_min=d_min,
        every=every,
        capsules=capsules,
        names=names,
    )
    blob = json.dumps(data, separators=(",", ":")).replace("<", "\\u003c")
    slug = re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "arm"
    head = f'<div class="arm3d-title"><b>{html.escape(title)}</b></div>' if title else ""
    last = len(data["frames"]) - 1
    return (
        f'<div class="arm3d" id="arm3d-{slug}">{head}'
        '<canvas width="760" height="480" style="width:100%;max-width:760px;'
        'border:1px solid #eee;cursor:grab;touch-action:none"></canvas>'
        '<div style="font-size:.85em"><button type="button" class="arm3d-play">play</button> '
        f'<input type="range" class="arm3d-t" min="0" max="{last}" value="0" step="1" '
        'style="width:50%;vertical-align:middle"> <span class="arm3d-label"></span><br>'
        "drag: rotate, wheel: zoom, double-click: reset view; slider or play: time</div>"
        f'<script type="application/json" class="arm3d-data">{blob}</script>'
        f"<script>{VIEW_JS}</script></div>"
    )
