"""The report's section on spatial (3-D) arms: per scenario, snapshots of the arm with its
sphere obstacles and path in three views, clearance per link, joint velocities, a table
of each link's closest approach, and an interactive 3-D view in report.html.

The section works from plain arrays (``SpatialTrajectory``), whatever robot model made
them; ``spatial_trajectories`` is the one place that turns a results folder into them.
With no spatial scenario in the results the section adds nothing, so a planar report is
unchanged.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from bench.results.reader import Results

from ...errors import ReportError
from ..animation import frame_stride
from ..document import Heading, Html, Para, Table
from ..figures import arm3d
from ..formats import mm
from ..writer import Writer

#: most poses one interactive view embeds (about 170 bytes each for a 7-link arm); beyond
#: it the view takes every k-th instant (``animation.frame_stride``)
VIEW_MAX_FRAMES = 400


@dataclass(frozen=True)
class SpatialTrajectory:
    """One spatial scenario's reference-driven run as arrays (SI units).

    Attributes
    ----------
    name : str
        The scenario's name (figure file stems and anchors derive from it).
    robot : str
        The robot, for captions (e.g. ``panda``, ``dh:pa10``).
    path_name : str
        The desired path's kind or name (e.g. ``line``, ``circle``).
    links : ndarray
        (T, L+1, 3) m: base, joint / frame origins and end effector at each instant
        (with ``capsules``: (T, S, 3), the skeleton, any S >= 2).
    radii : ndarray
        (L,) m: capsule radius per link (per capsule).
    spheres : ndarray
        (K, 4) m: obstacle centre xyz and radius.
    path : ndarray
        (P, 3) m: the desired end-effector path.
    times : ndarray
        (T,) s.
    clearance : ndarray
        (T, L) m: each link's distance to the nearest sphere's surface (min over spheres);
        +inf without spheres (an obstacle-free twin).
    qdot : ndarray
        (T, n) rad/s: joint velocities.
    d_min : float
        The weighting's danger distance, m.
    capsules : ndarray, optional
        (T, L, 2, 3) m: the capsules' end points, where they are not the segments of
        ``links`` (``figures.arm3d``'s docstring).
    names : tuple of str
        The capsules' names (default ``L1``, ``L2``, ...).
    """

    name: str
    robot: str
    path_name: str
    links: np.ndarray
    radii: np.ndarray
    spheres: np.ndarray
    path: np.ndarray
    times: np.ndarray
    clearance: np.ndarray
    qdot: np.ndarray
    d_min: float
    capsules: np.ndarray | None = None
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        where = f"SpatialTrajectory {self.name!r}"
        lk, caps, r, sp, p = arm3d.check_geometry(
            where, self.links, self.radii, self.spheres, self.path, self.capsules
        )
        t, c = arm3d.check_series(where, self.times, "clearance", self.clearance)
        _, v = arm3d.check_series(where, self.times, "qdot", self.qdot)
        if len(t) != len(lk):
            raise ReportError(
                f"{where}: times has {len(t)} entries but links has {len(lk)} instants "
                f"(shape {lk.shape})"
            )
        if c.shape[1] != len(r):
            raise ReportError(
                f"{where}: clearance has {c.shape[1]} columns (shape {c.shape}) but there "
                f"are {len(r)} capsules"
            )
        if not (np.isfinite(self.d_min) and self.d_min >= 0.0):
            raise ReportError(f"{where}: d_min = {self.d_min} m, must be finite and >= 0")
        for key, val in (("links", lk), ("radii", r), ("spheres", sp), ("path", p)):
            object.__setattr__(self, key, val)
        for key, val in (("times", t), ("clearance", c), ("qdot", v)):
            object.__setattr__(self, key, val)
        if self.capsules is not None:
            object.__setattr__(self, "capsules", caps)
        object.__setattr__(self, "names", tuple(arm3d.check_names(where, self.names, len(r))))

    @classmethod
    def from_frame(
        cls,
        frame: pd.DataFrame,
        dt: float,
        *,
        name: str,
        robot: str,
        path_name: str,
        links: np.ndarray,
        radii: np.ndarray,
        spheres: np.ndarray,
        path: np.ndarray,
        d_min: float,
        capsules: np.ndarray | None = None,
        names: Sequence[str] = (),
    ) -> "SpatialTrajectory":
        """From a trajectory frame (``Trajectory.frame()`` columns: ``t``, ``dq_<i>``,
        ``clearance_<l>``) and the geometry a robot model gives at the frame's ``q_<i>``.

        ``dt`` (s) is the control step: ``qdot = dq / dt`` as in the planar figures.
        """
        where = f"SpatialTrajectory {name!r}"
        cols = [str(c) for c in frame.columns]
        dq = [c for c in cols if re.fullmatch(r"dq_\d+", c)]
        cl = [c for c in cols if re.fullmatch(r"clearance_\d+", c)]
        for key, have in (("t", "t" in cols), ("dq_<i>", bool(dq)), ("clearance_<l>", bool(cl))):
            if not have:
                raise ReportError(f"{where}: the trajectory frame has no column {key}")
        if not (np.isfinite(dt) and dt > 0):
            raise ReportError(f"{where}: dt = {dt} s, must be > 0")
        dq.sort(key=lambda c: int(c.split("_")[1]))
        cl.sort(key=lambda c: int(c.split("_")[1]))
        return cls(
            name=name,
            robot=robot,
            path_name=path_name,
            links=links,
            radii=radii,
            spheres=spheres,
            path=path,
            times=frame["t"].to_numpy(dtype=float),
            clearance=frame[cl].to_numpy(dtype=float),
            qdot=frame[dq].to_numpy(dtype=float) / dt,
            d_min=d_min,
            capsules=capsules,
            names=tuple(names),
        )


def spatial_trajectories(
    res: Results, names: Sequence[str] | None = None
) -> list[SpatialTrajectory]:
    """The spatial scenarios of ``res`` among ``names`` (default: all of the run's; the
    report passes those within its figure budget, ``scenario_figures``), shipped or the
    user's own (from the folder's copy of its file), each as its reference-driven run's
    arrays.

    The geometry is recomputed from the stored joint angles (``q_<i>`` columns) by the
    scenario's robot model (``scenarios.spatial.figure_data.arm_geometry``: capsule end
    points, frame origins); a scenario without a stored reference-driven trajectory is
    left out (the cases section says so for planar ones; here the tables stand alone).
    """
    import scenarios
    from scenarios.spatial.figure_data import arm_geometry

    out = []
    for name in res.scenario_names if names is None else names:
        fr = res.trajectory(name)
        if fr is None or fr.empty:
            continue
        if not isinstance(res.scenario(name), scenarios.SpatialScenario):
            continue  # a planar arm: the cases section draws it
        # trajectories.parquet holds every scenario's columns: a robot with fewer
        # capsules than another has its extra clearance columns empty
        fr = fr.dropna(axis=1, how="all")
        sc = res.scenario(name)
        q_cols = sorted(
            (c for c in map(str, fr.columns) if re.fullmatch(r"q_\d+", c)),
            key=lambda c: int(c.split("_")[1]),
        )
        geo = arm_geometry(sc, fr[q_cols].to_numpy(dtype=float))
        out.append(
            SpatialTrajectory.from_frame(
                fr,
                sc.control.dt,
                name=name,
                robot=sc.arm.name,
                path_name=str(getattr(sc.path, "kind", type(sc.path).__name__)),
                links=geo.skeleton,
                capsules=geo.segments,
                radii=geo.radii,
                names=geo.capsule_names,
                spheres=geo.spheres,
                path=np.stack([sc.path.at(float(t)) for t in fr["t"]]),
                d_min=sc.weighting.d_min,
            )
        )
    return out


def closest_approach(tr: SpatialTrajectory) -> Table:
    """Per capsule: radius, minimum clearance and when, instants within d_min."""
    rows = []
    for li in range(tr.clearance.shape[1]):
        c = tr.clearance[:, li]
        k = int(np.argmin(c))
        rows.append(
            [
                tr.names[li],
                mm(float(tr.radii[li])),
                mm(float(c[k])),
                f"{tr.times[k]:.3f}",
                str(int((c <= tr.d_min).sum())),
            ]
        )
    return Table(
        f"{tr.name}: closest approach per capsule (d_min = {tr.d_min * 1e3:g} mm; "
        f"{len(tr.times)} instants)",
        ["capsule", "radius (mm)", "min clearance (mm)", "at t (s)", "instants within d_min"],
        rows,
    )


def section(w: Writer) -> None:
    """Add the spatial section for every ``spatial_trajectories`` of the scenarios within
    the report's figure budget (the writer's ``drawn``, ``scenario_figures.split``; a
    writer without one: every scenario); none: nothing."""
    drawn = getattr(w, "drawn", None)
    trajs = spatial_trajectories(w.res) if drawn is None else spatial_trajectories(w.res, drawn)
    if not trajs:
        return
    w.add(
        Heading(2, "Spatial arms"),
        Para(
            "Each spatial scenario's reference-driven run in 3-D: the arm (capsule per link) "
            "with its sphere obstacles and the desired path in a 3/4, a top and a side view "
            "(the projected views to scale: capsule outlines and sphere circles), the "
            "clearance per link, the joint velocities, and in report.html an interactive view "
            "to rotate (drag), zoom (wheel) and scrub in time."
        ),
    )
    for tr in trajs:
        w.add(Heading(3, f"Spatial scenario {tr.name} ({tr.robot}, path {tr.path_name})"))
        every = max(1, w.pose_every)
        w.figure(
            arm3d.snapshots_figure(
                tr.links,
                tr.radii,
                tr.spheres,
                tr.path,
                tr.path_name,
                times=tr.times,
                every=every,
                d_min=tr.d_min,
                title=f"{tr.name} ({tr.robot})",
                capsules=tr.capsules,
            ),
            f"{tr.name}_snapshots",
            f"{tr.name}: the arm every {every} steps coloured by time (first and last pose "
            "bold, and as capsule outlines in the top and side views); grey: sphere "
            "obstacles, dashed circles: their margin (radius + d_min); dashed black: desired "
            "path; red: end effector; mm.",
        )
        if not len(tr.spheres):
            w.add(
                Para(
                    f"{tr.name} has no obstacle: its clearance figure and closest-approach "
                    "table are left out."
                )
            )
        else:
            w.figure(
                arm3d.clearance_figure(
                    tr.times, tr.clearance, tr.d_min, f"{tr.name}: clearance", tr.names
                ),
                f"{tr.name}_clearance3d",
                f"{tr.name}: each link's clearance to the nearest sphere (mm) with the danger "
                f"margin d_min = {tr.d_min * 1e3:g} mm; shaded: a link within it.",
            )
            w.add(closest_approach(tr))
        w.figure(
            arm3d.joint_velocity_figure(
                tr.times, tr.qdot, f"{tr.name}: joint velocities", tr.clearance, tr.d_min
            ),
            f"{tr.name}_joint_velocities3d",
            f"{tr.name}: joint velocities (deg/s); shaded: a link within d_min of a sphere.",
        )
        stride = frame_stride(len(tr.times) - 1, 1, VIEW_MAX_FRAMES)
        w.add(
            Html(
                arm3d.interactive_view(
                    tr.links,
                    tr.radii,
                    tr.spheres,
                    tr.path,
                    times=tr.times,
                    clearance=tr.clearance,
                    d_min=tr.d_min,
                    every=stride,
                    name=tr.name,
                    title=f"{tr.name}: interactive 3-D view",
                    capsules=tr.capsules,
                    names=tr.names,
                ),
                f"{tr.name}: the reference-driven run in 3-D, every {stride} step(s); links "
                "within d_min of a sphere drawn red; dashed circles: sphere margins.",
                f"An interactive 3-D view of {tr.name} (rotate, zoom, scrub in time) is in "
                "report.html.",
                anchor=f"view3d-{tr.name}".replace("_", "-"),
            )
        )
