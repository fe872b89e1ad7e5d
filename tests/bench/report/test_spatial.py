"""bench.report.spatial: the spatial section from arrays, and a planar report unchanged."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd
import pytest

from bench import report
from bench.cli import main as cli
from bench.errors import ReportError
from bench.report import build, figures
from bench.report.document import Block, Figure, Html, to_html, to_markdown
from bench.report.sections import spatial
from bench.results.reader import read_results
from tests.bench.report_runs import fast_solvers, small_run
from tests.bench.spatial_arrays import D_MIN, helix


def trajectory(name: str = "helix_line", **over: Any) -> spatial.SpatialTrajectory:
    a = helix()
    a.update(over)
    return spatial.SpatialTrajectory(name=name, robot="helix7", path_name="line", d_min=D_MIN, **a)


class FakeWriter:
    """The part of the report writer the section uses (``spatial.Writer``)."""

    def __init__(self, folder: Path) -> None:
        self.res: Any = None
        self.pose_every = 4
        self.folder = folder
        self.blocks: list[Block] = []

    def add(self, *blocks: Block | None) -> None:
        self.blocks.extend(b for b in blocks if b is not None)

    def figure(
        self, fig: Any, stem: str, caption: str, solvers: Sequence[str] = (), anchor: str = ""
    ) -> None:
        png, svg = figures.save(fig, self.folder / "figures", stem)
        self.add(Figure(Path("figures") / png.name, caption, [Path("figures") / svg.name]))


def test_no_spatial_trajectories_no_blocks(tmp_path):
    w = FakeWriter(tmp_path)
    w.res = read_results(small_run())  # a planar run: nothing spatial in it
    assert spatial.spatial_trajectories(w.res) == []
    spatial.section(w)
    assert w.blocks == []


def test_a_spatial_run_gives_its_trajectories_from_the_robot_model(tmp_path):
    """A real run of a shipped spatial case: the arrays come from the robot model at the
    stored joint angles, so the skeleton's last point is the stored end effector and the
    clearance is the stored one (a robot's columns only)."""
    out = tmp_path / "run"
    argv = ["run", "--scenario", "pa10_line", "--solver", "reference"]
    assert cli.main([*argv, "--out", str(out), "--quiet"]) == 0
    res = read_results(out)
    (tr,) = spatial.spatial_trajectories(res)
    fr = res.trajectory("pa10_line")
    assert fr is not None and tr.name == "pa10_line"
    ee = fr[["ee_x", "ee_y", "ee_z"]].to_numpy()
    np.testing.assert_allclose(tr.links[:, -1, :], ee, atol=1e-9)
    n_caps = tr.capsules.shape[1]
    np.testing.assert_array_equal(
        tr.clearance, fr[[f"clearance_{k}" for k in range(n_caps)]].to_numpy()
    )
    assert tr.radii.shape == (n_caps,) and tr.times.shape == (len(fr),)


def test_section_writes_figures_table_and_an_offline_view(tmp_path, monkeypatch):
    tr = trajectory()
    monkeypatch.setattr(spatial, "spatial_trajectories", lambda res: [tr])
    w = FakeWriter(tmp_path)
    spatial.section(w)
    figs = [b for b in w.blocks if isinstance(b, Figure)]
    assert [f.path.name for f in figs] == [
        "helix_line_snapshots.png",
        "helix_line_clearance3d.png",
        "helix_line_joint_velocities3d.png",
    ]
    assert all((tmp_path / f.path).stat().st_size > 2000 for f in figs)
    views = [b for b in w.blocks if isinstance(b, Html)]
    assert len(views) == 1
    md = to_markdown(w.blocks)
    assert "## Spatial arms" in md and "interactive 3-D view of helix_line" in md
    assert "<canvas" not in md  # the Markdown report names the view, does not hold it
    # the closest-approach table: each link's minimum clearance, from the arrays
    for li in range(7):
        c = tr.clearance[:, li]
        row = f"| L{li + 1} | {tr.radii[li] * 1e3:.3f} | {c.min() * 1e3:.3f} | "
        assert row in md, row
    page = to_html(w.blocks, "t", tmp_path)
    assert "http://" not in page and "https://" not in page
    assert page.count('<canvas width="760"') == 1
    assert 'id="view3d-helix-line"' in page and 'id="arm3d-helix_line"' in page
    n_frames = len(tr.times)  # 12 instants: under VIEW_MAX_FRAMES, all embedded
    m = re.search(r'max="(\d+)"', views[0].fragment)
    assert m is not None and int(m.group(1)) == n_frames - 1


def test_long_runs_are_thinned_in_the_view(tmp_path, monkeypatch):
    monkeypatch.setattr(spatial, "VIEW_MAX_FRAMES", 5)
    monkeypatch.setattr(spatial, "spatial_trajectories", lambda res: [trajectory()])
    w = FakeWriter(tmp_path)
    monkeypatch.setattr(w, "figure", lambda *a, **k: None)  # the view only
    spatial.section(w)
    (view,) = [b for b in w.blocks if isinstance(b, Html)]
    frames = int(re.search(r'max="(\d+)"', view.fragment).group(1)) + 1
    assert 1 < frames <= 5


def test_an_obstacle_free_twin_gets_no_clearance_figure(tmp_path, monkeypatch):
    a = helix()
    free = trajectory(
        "helix_free", spheres=np.zeros((0, 4)), clearance=np.full_like(a["clearance"], np.inf)
    )
    monkeypatch.setattr(spatial, "spatial_trajectories", lambda res: [free])
    w = FakeWriter(tmp_path)
    spatial.section(w)
    figs = [b.path.name for b in w.blocks if isinstance(b, Figure)]
    assert figs == ["helix_free_snapshots.png", "helix_free_joint_velocities3d.png"]
    md = to_markdown(w.blocks)
    assert "helix_free has no obstacle" in md and "closest approach" not in md
    assert sum(isinstance(b, Html) for b in w.blocks) == 1


def test_trajectory_arrays_are_validated():
    a = helix()
    with pytest.raises(ReportError, match="times has 11 entries but links has 12 instants"):
        trajectory(times=a["times"][:-1], clearance=a["clearance"][:-1], qdot=a["qdot"][:-1])
    with pytest.raises(ReportError, match="clearance has 6 columns"):
        trajectory(clearance=a["clearance"][:, :6])
    with pytest.raises(ReportError, match=r"^SpatialTrajectory 'x': radii\[0\] = -0.01 m"):
        trajectory("x", radii=np.r_[-0.01, a["radii"][1:]])
    with pytest.raises(ReportError, match=r"clearance\[2, 1\] = nan is not finite"):
        bad = a["clearance"].copy()
        bad[2, 1] = np.nan
        trajectory(clearance=bad)
    with pytest.raises(ReportError, match="d_min = nan"):
        spatial.SpatialTrajectory(name="x", robot="r", path_name="p", d_min=float("nan"), **helix())


def test_a_run_without_spatial_scenarios_reports_as_before(tmp_path, monkeypatch):
    """The section's entry in SECTIONS changes nothing when the run has no spatial case
    (both reports written to one folder, so the paths they quote agree; a focused report
    on two solvers keeps the test short: every section still runs)."""
    assert any(name == "spatial" for name, _, _ in build.SECTIONS)
    out = tmp_path / "rep"

    def written() -> tuple[str, str, list[str]]:
        report.write_report(
            small_run(), out, animate=False, scenarios=["case_i"], solvers=fast_solvers()[:2]
        )
        figs = sorted(p.name for p in (out / "figures").iterdir())
        return (out / "report.md").read_text(), (out / "report.html").read_text(), figs

    with_entry = written()
    monkeypatch.setattr(build, "SECTIONS", [s for s in build.SECTIONS if s[0] != "spatial"])
    without = written()
    assert with_entry[0] == without[0]
    assert with_entry[1] == without[1]
    assert with_entry[2] == without[2] and len(without[2]) > 0


def planar_style_frame(a: dict, dt: float) -> pd.DataFrame:
    """A frame with the planar ``Trajectory.frame()`` columns the section reads."""
    cols: dict[str, Any] = {"step": np.arange(len(a["times"])), "t": a["times"]}
    for i in range(a["qdot"].shape[1]):
        cols[f"q_{i}"] = np.cumsum(a["qdot"][:, i]) * dt
        cols[f"dq_{i}"] = a["qdot"][:, i] * dt
    for li in range(a["clearance"].shape[1]):
        cols[f"clearance_{li}"] = a["clearance"][:, li]
        cols[f"danger_{li}"] = a["clearance"][:, li] <= D_MIN
    return pd.DataFrame(cols)


def test_from_frame_reads_times_clearance_and_joint_velocities():
    a = helix()
    dt = float(a["times"][1] - a["times"][0])
    fr = planar_style_frame(a, dt)
    geo = {k: a[k] for k in ("links", "radii", "spheres", "path")}
    tr = spatial.SpatialTrajectory.from_frame(
        fr, dt, name="x", robot="r", path_name="line", d_min=D_MIN, **geo
    )
    assert np.array_equal(tr.times, a["times"])
    assert np.array_equal(tr.clearance, a["clearance"])
    assert np.allclose(tr.qdot, a["qdot"], rtol=1e-12, atol=0)
    # columns taken in index order, not text order (clearance_10 after clearance_9)
    wide = {k: a[k] for k in ("links", "spheres", "path")}
    caps = np.repeat(a["links"][:, :1, None, :], 11, axis=1).repeat(2, axis=2)
    caps[:, :, 1, 2] += 0.05
    fr11 = fr.drop(columns=[c for c in fr.columns if c.startswith("clearance_")])
    order = [10, 2, 0, 1, 3, 4, 5, 6, 7, 8, 9]
    for li in order:
        fr11[f"clearance_{li}"] = float(li)
    tr11 = spatial.SpatialTrajectory.from_frame(
        fr11,
        dt,
        name="x",
        robot="r",
        path_name="p",
        d_min=D_MIN,
        capsules=caps,
        radii=np.full(11, 0.02),
        **wide,
    )
    assert tr11.clearance[0].tolist() == [float(i) for i in range(11)]
    with pytest.raises(ReportError, match="'x': the trajectory frame has no column clearance_<l>"):
        spatial.SpatialTrajectory.from_frame(
            fr11.drop(columns=[f"clearance_{li}" for li in order]),
            dt,
            name="x",
            robot="r",
            path_name="p",
            d_min=D_MIN,
            capsules=caps,
            radii=np.full(11, 0.02),
            **wide,
        )
    with pytest.raises(ReportError, match="dt = 0.0 s, must be > 0"):
        spatial.SpatialTrajectory.from_frame(
            fr, 0.0, name="x", robot="r", path_name="p", d_min=D_MIN, **geo
        )
