"""Solver groups: every registered library solver has a method class; the headline pick;
bad group files name the key and value."""

from __future__ import annotations

import pytest

import solvers
from bench.errors import DataFileError
from bench.report import groups
from bench.report.figures import solver_styles


def test_every_library_solver_has_a_method_class():
    g = groups.load_groups()
    for name in solvers.names(family="library"):
        assert g.group_of(name) not in (groups.OTHER, groups.EXACT, groups.NETWORK), name
    for name in solvers.names(family="network"):
        assert g.group_of(name) == groups.NETWORK
    assert g.group_of("reference") == groups.EXACT
    assert g.split("cvxpy-osqp") == ("CVXPY", "osqp") and g.split("osqp") == ("direct", "osqp")


def test_headline_keeps_the_best_of_each_group_and_every_network():
    g = groups.load_groups()
    score = {
        "casadi-qrqp": 1.0,
        "casadi-daqp": 2.0,
        "qpsolvers-quadprog": 3.0,
        "osqp": 5.0,
        "cvxpy-osqp": float("nan"),
        "scs-missing": 1.0,  # unknown backend: "other library"
        "lagrangian": 1e6,
        "projection-network": 4.0,
        "reference": 60.0,
    }
    pick = g.headline(score)
    assert pick[:1] == ["reference"]
    assert {"casadi-qrqp", "casadi-daqp"} <= set(pick) and "qpsolvers-quadprog" not in pick
    assert {"osqp", "cvxpy-osqp", "lagrangian", "projection-network", "scs-missing"} <= set(pick)
    # k = 1: only the best of a group, NaN last
    one = groups.SolverGroups(g.order, g.colours, g.backend, g.front_end, 1, g.source)
    assert "cvxpy-osqp" not in one.headline(score) and "osqp" in one.headline(score)


def test_styles_are_one_per_solver_and_shaded_by_group():
    g = groups.load_groups()
    names = solvers.names()
    by = g.by_group(names)
    st = solver_styles(names, by, g.colours)
    assert set(st) == set(names)
    looks = {(tuple(s["color"]), s["linestyle"], s["marker"]) for s in st.values()}
    assert len(looks) == len(names)


@pytest.mark.parametrize(
    "text, match",
    [
        (
            '[[group]]\nname = "a"\ncolours = "Blues"\n[backend]\nosqp = "b"\n'
            "[figures]\nbest_per_group = 2\n",
            r"backend\.osqp = 'b'",
        ),
        (
            '[[group]]\nname = "a"\ncolours = "Blues"\n[figures]\nbest_per_group = 0\n',
            r"figures\.best_per_group = 0",
        ),
        ('[[group]]\nname = "a"\n[figures]\nbest_per_group = 1\n', r"group\[0\]\.colours"),
        ("nonsense =", "unreadable"),
    ],
)
def test_bad_group_files_name_the_key(tmp_path, text, match):
    p = tmp_path / "g.toml"
    p.write_text(text)
    with pytest.raises(DataFileError, match=match):
        groups.load_groups(p)
