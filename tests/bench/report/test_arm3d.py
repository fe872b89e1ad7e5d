"""bench.report.figures.arm3d: the 3-D figures are written, bad arrays are refused with the
argument and value named, the interactive view is offline, parses and embeds its data."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from bench.errors import ReportError
from bench.report.figures import arm3d
from tests.bench.spatial_arrays import D_MIN, helix


def distinct_colours(png) -> int:
    with Image.open(png) as im:
        return len(im.convert("RGB").getcolors(maxcolors=1 << 20) or [])


def test_figures_are_written_and_not_blank(tmp_path):
    a = helix()
    files = arm3d.snapshots(
        a["links"],
        a["radii"],
        a["spheres"],
        a["path"],
        "helix",
        tmp_path / "snap",
        times=a["times"],
        every=4,
        d_min=D_MIN,
    )
    files += arm3d.clearance_plot(a["times"], a["clearance"], D_MIN, tmp_path / "clear")
    files += arm3d.joint_velocity_plot(
        a["times"], a["qdot"], tmp_path / "qdot", clearance=a["clearance"], d_min=D_MIN
    )
    assert [f.name for f in files] == [
        "snap.png",
        "snap.svg",
        "clear.png",
        "clear.svg",
        "qdot.png",
        "qdot.svg",
    ]
    for f in files:
        assert f.stat().st_size > 2000, f
    # drawn, not blank: many colours (time colour map, greys of the spheres, one per line)
    for f in files[::2]:
        assert distinct_colours(f) > 50, f
    # the svg holds one legend entry per link / joint
    clear_svg = (tmp_path / "clear.svg").read_text()
    assert all(f">L{i}<" in clear_svg for i in range(1, 8))
    qdot_svg = (tmp_path / "qdot.svg").read_text()
    assert all(f">joint {i}<" in qdot_svg for i in range(1, 8))


def test_clearance_figure_shades_exactly_the_instants_within_d_min():
    a = helix()
    fig = arm3d.clearance_figure(a["times"], a["clearance"], D_MIN)
    inside = (a["clearance"] <= D_MIN).any(axis=1)
    assert inside.any() and not inside.all()  # the synthetic run enters the margin
    spans = [p for p in fig.axes[0].patches if p.get_label() == "a link in danger"]
    assert len(spans) == 1
    t = a["times"]
    assert spans[0].get_x() == pytest.approx(t[np.argmax(inside)])
    assert inside[-1] and spans[0].get_x() + spans[0].get_width() == pytest.approx(
        t[-1] + (t[-1] - t[-2])
    )


def test_stadium_is_the_projected_capsule_outline():
    p0, p1, r = np.array([0.0, 0.0]), np.array([3.0, 4.0]), 0.5
    out = arm3d.stadium(p0, p1, r)
    # every outline point is exactly r from the segment
    d = p1 - p0
    s = np.clip(((out - p0) @ d) / (d @ d), 0.0, 1.0)
    dist = np.linalg.norm(out - (p0 + s[:, None] * d), axis=1)
    assert np.allclose(dist, r)


def _args(**over):
    a = helix()
    base = dict(links=a["links"], radii=a["radii"], spheres=a["spheres"], path=a["path"])
    base.update(over)
    return base


@pytest.mark.parametrize(
    "over, needle",
    [
        ({"links": np.zeros((12, 8, 2))}, "links must have shape (N, N, 3), got shape (12, 8, 2)"),
        ({"links": np.zeros((12, 8))}, "links must have shape (N, N, 3), got shape (12, 8)"),
        ({"radii": np.full(6, 0.03)}, "radii has 6 entries but links has 7 links"),
        ({"radii": np.array([0.03, 0.03, 0.03, 0.0, 0.03, 0.03, 0.03])}, "radii[3] = 0 m"),
        ({"spheres": np.array([[0.2, 0, 0.5, -0.01]])}, "spheres[0, 3] (radius) = -0.01 m"),
        ({"spheres": np.zeros((2, 3))}, "spheres must have shape (N, 4)"),
        ({"path": np.zeros((5, 2))}, "path must have shape (N, 3)"),
        ({"path": np.array([[0.0, np.nan, 0.0]])}, "path[0, 1] = nan is not finite"),
        ({"radii": "thin"}, "radii is not an array of numbers"),
        ({"radii": np.zeros((7, 1))}, "radii must have shape (N,), got shape (7, 1)"),
    ],
)
def test_bad_geometry_is_refused_naming_argument_and_value(over, needle):
    with pytest.raises(ReportError) as e:
        arm3d.snapshots_figure(path_name="p", **_args(**over))
    assert str(e.value).startswith("arm3d.snapshots: ") and needle in str(e.value)
    with pytest.raises(ReportError, match="^arm3d.interactive_view: "):
        arm3d.interactive_view(**_args(**over))


def test_time_series_with_mismatched_lengths_are_refused():
    a = helix()
    t = a["times"]
    with pytest.raises(ReportError, match="clearance has 11 rows .* but times has 12 entries"):
        arm3d.clearance_figure(t, a["clearance"][:-1], D_MIN)
    with pytest.raises(ReportError, match="^arm3d.joint_velocity_plot: qdot has 13 rows"):
        arm3d.joint_velocity_figure(t, np.vstack([a["qdot"], a["qdot"][:1]]))
    with pytest.raises(ReportError, match=r"times must increase, but times\[3\] = "):
        arm3d.clearance_figure(np.r_[t[:3], t[2], t[4:]], a["clearance"], D_MIN)
    with pytest.raises(ReportError, match="times has 11 entries but links has 12 instants"):
        arm3d.snapshots_figure(path_name="p", times=t[:-1], **_args())
    with pytest.raises(ReportError, match="d_min = -0.01 m"):
        arm3d.clearance_figure(t, a["clearance"], -0.01)
    with pytest.raises(ReportError, match="clearance has 6 columns"):
        arm3d.interactive_view(**_args(), clearance=a["clearance"][:, :6], d_min=D_MIN)


class _Tags(HTMLParser):
    """Checks that every element opened is closed in order; collects each script's text."""

    VOID = {"input", "br", "img", "meta"}

    def __init__(self) -> None:
        super().__init__()
        self.stack: list[tuple[str, dict]] = []
        self.seen: list[tuple[str, dict]] = []
        self.scripts: list[tuple[dict, str]] = []

    def handle_starttag(self, tag, attrs):
        self.seen.append((tag, dict(attrs)))
        if tag not in self.VOID:
            self.stack.append((tag, dict(attrs)))

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1][0] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()

    def handle_data(self, data):
        if self.stack and self.stack[-1][0] == "script":
            self.scripts.append((self.stack[-1][1], data))


def parse(fragment: str) -> _Tags:
    p = _Tags()
    p.feed(fragment)
    p.close()
    assert p.stack == [], f"unclosed: {p.stack}"
    return p


def test_interactive_view_is_offline_parses_and_embeds_frames_and_links():
    a = helix(steps=12)
    frag = arm3d.interactive_view(
        **_args(),
        times=a["times"],
        clearance=a["clearance"],
        d_min=D_MIN,
        every=5,
        name="helix_1",
        title="helix <arm>",
    )
    # nothing fetched or linked: no URL, no fetch / XHR / import / src / href
    assert not re.search(r"https?:|//[a-z]", frag)
    for word in ("fetch(", "XMLHttpRequest", "import(", "src=", "href=", "@import", "url("):
        assert word not in frag, word
    p = parse(frag)
    tags = [t for t, _ in p.seen]
    assert tags.count("canvas") == 1 and tags.count("script") == 2
    assert ("div", {"class": "arm3d", "id": "arm3d-helix_1"}) in p.seen
    assert "helix &lt;arm&gt;" in frag
    data_text = next(text for attrs, text in p.scripts if attrs.get("type") == "application/json")
    data = json.loads(data_text)
    idx = [0, 5, 10, 11]  # every 5th instant and the last
    assert len(data["frames"]) == len(idx) and data["t"] == pytest.approx(a["times"][idx])
    assert all(len(f) == 8 and all(len(pt) == 3 for pt in f) for f in data["frames"])
    assert len(data["radii"]) == 7 and len(data["spheres"]) == 2
    assert np.allclose(data["frames"], a["links"][idx] * 1e3, rtol=0, atol=0.051)
    assert data["danger"] == (a["clearance"][idx] <= D_MIN).astype(int).tolist()
    assert data["dmin"] == pytest.approx(D_MIN * 1e3)
    slider = next(attrs for t, attrs in p.seen if t == "input")
    assert slider["max"] == str(len(idx) - 1)


@pytest.mark.skipif(shutil.which("node") is None, reason="node (JavaScript syntax check) absent")
def test_interactive_view_script_is_valid_javascript(tmp_path):
    js = tmp_path / "view.js"
    js.write_text(arm3d.VIEW_JS)
    proc = subprocess.run(["node", "--check", str(js)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


@settings(max_examples=25, deadline=None)
@given(
    t=st.integers(1, 6),
    n_links=st.integers(1, 4),
    k=st.integers(0, 3),
    every=st.integers(1, 4),
    seed=st.integers(0, 2**16),
)
def test_view_data_holds_the_input_in_mm_for_any_shape(t, n_links, k, every, seed):
    rng = np.random.default_rng(seed)
    links = rng.uniform(-1.0, 1.0, (t, n_links + 1, 3))
    radii = rng.uniform(0.01, 0.1, n_links)
    spheres = np.column_stack([rng.uniform(-1, 1, (k, 3)), rng.uniform(0.01, 0.2, k)])
    path = rng.uniform(-1.0, 1.0, (t + 1, 3))
    d = arm3d.view_data(links, radii, spheres, path, every=every)
    idx = arm3d.pose_indices(t, every)
    assert idx[0] == 0 and idx[-1] == t - 1 and np.all(np.diff(idx) >= 1)
    assert np.allclose(d["frames"], links[idx] * 1e3, rtol=0, atol=0.051)
    assert np.allclose(np.reshape(d["spheres"], (-1, 4)), spheres * 1e3, rtol=0, atol=0.051)
    assert np.allclose(d["radii"], radii * 1e3, rtol=0, atol=0.051)
    assert d["danger"] is None and d["dmin"] is None


def run_view(tmp_path, frag: str) -> dict:
    """The view's script run by node on a stand-in DOM (tests/bench/report/arm3d_harness.js)."""
    page = tmp_path / "view.html"
    page.write_text(frag)
    harness = Path(__file__).with_name("arm3d_harness.js")
    proc = subprocess.run(
        ["node", str(harness), str(page)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.mark.skipif(shutil.which("node") is None, reason="node (JavaScript run) absent")
def test_interactive_view_script_runs_draws_and_scrubs(tmp_path):
    a = helix(steps=12)
    frag = arm3d.interactive_view(
        **_args(), times=a["times"], clearance=a["clearance"], d_min=D_MIN, every=5
    )
    out = run_view(tmp_path, frag)
    assert out["load"].startswith("t = 0.000 s (frame 1 of 4); links in danger (red): none")
    last = a["clearance"][-1] <= D_MIN
    assert last.any()
    names = ", ".join(f"L{i + 1}" for i in np.flatnonzero(last))
    assert (
        out["last"] == f"t = {a['times'][-1]:.3f} s (frame 4 of 4); links in danger (red): {names}"
    )
    # each draw paints a shaded disc per sphere: 4 draws (load, drag, wheel, slider)
    assert out["calls"]["createRadialGradient"] == 2 * 4
    # the drag turned the camera: the same discs (spheres, margins, joints), elsewhere
    load, drag = np.array(out["arcsLoad"]), np.array(out["arcsDrag"])
    assert load.shape == drag.shape and load.shape[0] >= 2 * 2 + 7
    # (painted far to near, so the order may change with the view)
    assert np.allclose(np.sort(load[:, 2]), np.sort(drag[:, 2]))
    assert not np.allclose(np.sort(load[:, 0]), np.sort(drag[:, 0]))
    # obstacle-free (a twin): draws without spheres or danger
    free = run_view(
        tmp_path, arm3d.interactive_view(a["links"], a["radii"], np.zeros((0, 4)), a["path"])
    )
    assert free["last"] == "t = 11.000 s (frame 12 of 12)"
    assert free["calls"].get("createRadialGradient", 0) == 0


def urdf_like(a: dict, per_link: int = 2) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Capsules that are not the skeleton's segments: ``per_link`` short capsules inside
    each link, offset 1 cm sideways (as a URDF's collision capsules may be)."""
    p0, p1 = a["links"][:, :-1], a["links"][:, 1:]
    parts = []
    for k in range(per_link):
        s0, s1 = k / per_link, (k + 0.8) / per_link
        parts.append(np.stack([p0 + s0 * (p1 - p0), p0 + s1 * (p1 - p0)], axis=2) + [0.01, 0, 0])
    caps = np.concatenate(parts, axis=1)  # (T, per_link * 7, 2, 3)
    radii = np.full(caps.shape[1], 0.03)
    return caps, radii, [f"link{i}_{k}" for k in range(per_link) for i in range(7)]


def test_capsules_apart_from_the_skeleton_are_drawn_and_embedded(tmp_path):
    a = helix(steps=6)
    caps, radii, names = urdf_like(a)
    fig = arm3d.snapshots_figure(
        a["links"], radii, a["spheres"], a["path"], "p", capsules=caps, every=5
    )
    outlines = [p for ax in fig.axes[1:] for p in ax.patches if p.__class__.__name__ == "Polygon"]
    assert len(outlines) == 2 * 2 * 14  # two projected views x first and last pose x capsules
    d = arm3d.view_data(a["links"], radii, a["spheres"], a["path"], capsules=caps, names=names)
    assert np.allclose(d["caps"], caps * 1e3, rtol=0, atol=0.051) and d["names"] == names
    assert len(d["frames"][0]) == 8  # the skeleton as given
    with pytest.raises(ReportError, match=r"capsules must have shape \(T, L, 2, 3\) = \(6, 14"):
        arm3d.view_data(a["links"], radii, a["spheres"], a["path"], capsules=caps[:, :5])
    with pytest.raises(ReportError, match="names has 2 entries but there are 14 capsules"):
        arm3d.view_data(a["links"], radii, a["spheres"], a["path"], capsules=caps, names=["a", "b"])


@pytest.mark.skipif(shutil.which("node") is None, reason="node (JavaScript run) absent")
def test_interactive_view_script_draws_given_capsules_and_names_them(tmp_path):
    a = helix(steps=6)
    caps, radii, names = urdf_like(a)
    clear = np.full((6, 14), 1.0)
    clear[-1, 3] = 0.0  # link3_0 in danger at the end
    out = run_view(
        tmp_path,
        arm3d.interactive_view(
            a["links"],
            radii,
            a["spheres"],
            a["path"],
            capsules=caps,
            names=names,
            clearance=clear,
            d_min=D_MIN,
        ),
    )
    assert out["last"].endswith("links in danger (red): link3_0")
    # per draw: each capsule stroked twice (outline, fill) -> 28 strokes, plus grid lines
    assert out["calls"]["stroke"] >= 4 * 28


def test_the_3d_views_tick_labels_do_not_crowd_a_short_axis():
    """A box much shorter along y than along x and z (the UR5's) got matplotlib's default
    ticks on each axis alone: 50 mm steps along y drawn as close as overlapping labels.
    Each axis's tick step is at least 1/12 of the box's longest side."""
    a = helix()
    flat = np.array([3.0, 0.4, 1.0])
    links, spheres, path = a["links"] * flat, a["spheres"].copy(), a["path"] * flat
    spheres[:, :3] *= flat
    fig = arm3d.snapshots_figure(links, a["radii"], spheres, path, "p", every=4)
    ax3 = fig.axes[0]
    lims = [ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim()]
    longest = max(hi - lo for lo, hi in lims)
    for name, (lo, hi), ticks in zip(
        "xyz", lims, (ax3.get_xticks(), ax3.get_yticks(), ax3.get_zticks())
    ):
        shown = np.sort([v for v in ticks if lo <= v <= hi])
        assert len(shown) >= 2, (name, ticks)
        assert np.diff(shown).min() >= longest / 12, (name, shown, longest)
