"""Path kinds (scenarios/paths.py) and their [path] tables in scenario files."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scenarios
from scenarios.config import DATA_DIR
from scenarios.errors import ScenarioError
from scenarios.paths import ArcPath, LinePath, PolylinePath


def write(tmp_path, path_table: str):
    p = tmp_path / "s.toml"
    p.write_text(f'base = "{DATA_DIR / "case_i.toml"}"\n[path]\n{path_table}')
    return p


def test_line_is_unchanged_by_the_generalisation():
    sc = scenarios.load("case_i")
    assert isinstance(sc.path, LinePath)
    np.testing.assert_array_equal(sc.path.tangent(3.0), sc.path.velocity)
    np.testing.assert_array_equal(sc.path.at(20.0), sc.path.at(sc.path.duration))


def test_arc_from_the_end_effector_keeps_its_radius(tmp_path):
    ee = scenarios.load("case_i").arm.forward(scenarios.load("case_i").q0) * 1e3
    centre = [float(ee[0]) - 100.0, float(ee[1])]
    text = (
        f'kind = "arc"\ncentre_mm = {centre}\nangular_speed_deg_s = 10.0\nduration_s = 4.0\n'
        'start = "end_effector"\n'
    )
    sc = scenarios.load(write(tmp_path, text))
    assert isinstance(sc.path, ArcPath)
    np.testing.assert_allclose(sc.path.at(0.0), ee * 1e-3, atol=1e-12)
    ts = np.linspace(0, 4, 9)
    r = [np.linalg.norm(sc.path.at(t) - sc.path.centre) for t in ts]
    np.testing.assert_allclose(r, 0.1, rtol=1e-12)
    # the tangent is the derivative of p(t)
    h = 1e-6
    np.testing.assert_allclose(
        (sc.path.at(1.0 + h) - sc.path.at(1.0 - h)) / (2 * h), sc.path.tangent(1.0), rtol=1e-6
    )


@given(
    st.lists(
        st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)), min_size=2, max_size=6, unique=True
    ),
    st.floats(0.01, 0.1),
)
@settings(max_examples=40, deadline=None)
def test_polyline_moves_at_its_speed_through_every_way_point(points, speed):
    pts = np.array(points)
    lengths = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if (lengths < 1e-6).any():
        return
    path = PolylinePath(pts, speed, float(lengths.sum() / speed))
    arrive = np.concatenate([[0.0], np.cumsum(lengths)]) / speed
    for t, p in zip(arrive, pts):
        np.testing.assert_allclose(path.at(float(t)), p, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(path.tangent(arrive[0] + 1e-9)), speed)
    np.testing.assert_allclose(path.at(path.duration + 5.0), pts[-1], atol=1e-9)


def test_polyline_from_the_end_effector(tmp_path):
    sc0 = scenarios.load("case_i")
    ee = sc0.arm.forward(sc0.q0) * 1e3
    x, y = float(ee[0]), float(ee[1])
    wp = [[x - 100.0, y], [x - 100.0, y - 50.0]]
    text = (
        f'kind = "polyline"\nwaypoints_mm = {wp}\nspeed_mm_s = 20.0\nduration_s = 7.5\n'
        'start = "end_effector"\n'
    )
    sc = scenarios.load(write(tmp_path, text))
    np.testing.assert_allclose(sc.path.at(0.0), ee * 1e-3, atol=1e-12)
    np.testing.assert_allclose(sc.path.at(5.0), np.array(wp[0]) * 1e-3, atol=1e-12)
    assert math.isclose(sc.path.length, 0.15)


@pytest.mark.parametrize(
    "table, key",
    [
        ('kind = "spiral"\nduration_s = 1.0\n', "path.kind"),
        (
            'kind = "arc"\ncentre_mm = [0.0, 500.0]\nradius_mm = -5.0\nstart_angle_deg = 0.0\n'
            "angular_speed_deg_s = 5.0\nduration_s = 2.0\n",
            "path.radius_mm",
        ),
        (
            'kind = "arc"\ncentre_mm = [0.0, 500.0]\nradius_mm = 50.0\nstart_angle_deg = 0.0\n'
            "angular_speed_deg_s = 0.0\nduration_s = 2.0\n",
            "path.angular_speed_deg_s",
        ),
        (
            'kind = "polyline"\nwaypoints_mm = [[0.0, 500.0], [0.0, 500.0]]\nspeed_mm_s = 10.0\n'
            "duration_s = 2.0\n",
            "path.waypoints_mm",
        ),
        (
            'kind = "polyline"\nwaypoints_mm = [[0.0, 500.0], [1.0]]\nspeed_mm_s = 10.0\n'
            "duration_s = 2.0\n",
            "path.waypoints_mm",
        ),
        (
            'kind = "polyline"\nwaypoints_mm = [[0.0, 500.0], [0.0, 400.0]]\nspeed_mm_s = 0.0\n'
            "duration_s = 2.0\n",
            "path.speed_mm_s",
        ),
        (
            'kind = "polyline"\nwaypoints_mm = [[0.0, 500.0], [0.0, 400.0]]\nspeed_mm_s = 10.0\n'
            "duration_s = 2.0\nvelocity_mm_s = [1.0, 0.0]\n",
            "path.velocity_mm_s",
        ),
        (  # a path outside the arm's reach (1050 mm)
            'kind = "arc"\ncentre_mm = [0.0, 0.0]\nradius_mm = 1200.0\nstart_angle_deg = 0.0\n'
            "angular_speed_deg_s = 5.0\nduration_s = 2.0\n",
            "path",
        ),
    ],
)
def test_bad_path_tables_are_refused_naming_file_and_key(tmp_path, table, key):
    f = write(tmp_path, table)
    with pytest.raises(ScenarioError) as exc:
        scenarios.load(f)
    assert exc.value.key == key
    assert str(f) in str(exc.value)
