"""The literature's published cases (scenarios/data/literature/) and the drift-free
criterion (``[formulation] drift_free_gain``): they load by name, their kinematics match
forward kinematics written out here by hand, the criterion off leaves every QP as it was,
and on it reduces the joint drift of the PA10's closed circle."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import scenarios
import solvers
from bench.report.sections.literature import joint_drift
from scenarios.config import LITERATURE_DIR
from scenarios.formulation import MAX_DRIFT_FREE_GAIN, drift_free
from scenarios.spatial import step_model
from solvers import StepQP

LITERATURE = [
    "lit_pa10_circle_mvn",
    "lit_pa10_circle_rmp",
    "lit_pa10_window",
    "lit_pa10_window_free",
    "lit_planar6_rmp",
    "lit_puma560_rmp",
]


def dh_forward(rows_mm_deg: list[list[float]], q: np.ndarray) -> np.ndarray:
    """Flange position (m) by the standard DH product Rz(q + offset) Tz(d) Tx(a) Rx(alpha),
    written out matrix by matrix; rows are [a_mm, alpha_deg, d_mm, offset_deg]."""
    T = np.eye(4)
    for (a, alpha, d, off), qi in zip(rows_mm_deg, q):
        th, al = qi + math.radians(off), math.radians(alpha)
        ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
        T = T @ np.array(
            [
                [ct, -st * ca, st * sa, a * 1e-3 * ct],
                [st, ct * ca, -ct * sa, a * 1e-3 * st],
                [0.0, sa, ca, d * 1e-3],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
    return T[:3, 3]


# the standard PUMA560 table (Corke's mdl_puma560) with the file's tool length d6 = 56.25 mm
PUMA560 = [
    [0.0, 90.0, 0.0, 0.0],
    [431.8, 0.0, 0.0, 0.0],
    [20.3, -90.0, 150.05, 0.0],
    [0.0, 90.0, 431.8, 0.0],
    [0.0, -90.0, 0.0, 0.0],
    [0.0, 0.0, 56.25, 0.0],
]
# the PA10-7C table of the literature (a = 0; d = 317, 0, 450, 0, 480, 0, 70 mm)
PA10 = [
    [0.0, -90.0, 317.0, 0.0],
    [0.0, 90.0, 0.0, 0.0],
    [0.0, -90.0, 450.0, 0.0],
    [0.0, 90.0, 0.0, 0.0],
    [0.0, -90.0, 480.0, 0.0],
    [0.0, 90.0, 0.0, 0.0],
    [0.0, 0.0, 70.0, 0.0],
]


def test_the_cases_are_shipped_by_name_and_kept_apart():
    assert scenarios.literature_names() == LITERATURE
    assert set(LITERATURE) <= set(scenarios.names())
    kept = set(scenarios.planar_names()) | set(scenarios.spatial_names())
    assert not kept & set(LITERATURE)  # the paper's and the spatial lists stay as they were
    for name in LITERATURE:
        sc = scenarios.load(name)
        assert sc.name == name and sc.steps > 0
        assert (LITERATURE_DIR / f"{name}.toml").is_file()
        assert scenarios.from_text(sc.text).text == sc.text  # the text stands alone
        text = (LITERATURE_DIR / f"{name}.toml").read_text()
        assert "Source" in text and "(choice)" in text  # cites its paper, marks the rest


def test_puma560_matches_the_textbook_table_by_hand():
    sc = scenarios.load("lit_puma560_rmp")
    assert sc.arm.n == 6 and sc.task_rows == 3  # redundant by 3
    # q = 0: x = a2 + a3, y = -d3, z = d4 + d6 (the table's L-shaped zero pose)
    np.testing.assert_allclose(sc.arm.forward(np.zeros(6)), [0.4521, -0.15005, 0.48805], atol=1e-12)
    q = np.radians([10.0, 20.0, -30.0, 40.0, 50.0, 60.0])
    np.testing.assert_allclose(sc.arm.forward(q), dh_forward(PUMA560, q), atol=1e-12)


@pytest.mark.parametrize("name", ["lit_pa10_circle_rmp", "lit_pa10_window"])
def test_pa10_matches_its_table_by_hand(name):
    sc = scenarios.load(name)
    q = np.radians([15.0, -40.0, 25.0, 80.0, -35.0, 50.0, 20.0])
    np.testing.assert_allclose(sc.arm.forward(q), dh_forward(PA10, q), atol=1e-12)


def test_six_link_planar_arm_matches_the_sum_of_its_links():
    sc = scenarios.load("lit_planar6_rmp")
    assert sc.arm.n == 6
    q = np.radians([30.0, -20.0, 45.0, -60.0, 10.0, 25.0])
    absolute = np.cumsum(q)  # relative angles
    want = 0.25 * np.array([np.cos(absolute).sum(), np.sin(absolute).sum()])
    np.testing.assert_allclose(sc.arm.forward(q), want, atol=1e-12)


def test_the_window_is_spheres_and_the_arm_starts_clear():
    sc = scenarios.load("lit_pa10_window")
    assert sc.formulation.kind == "velocity_damper"
    radii = sorted({o.radius for o in sc.obstacles})
    assert radii == [0.005, 0.04]  # the point, then the window's bars
    bars = [o for o in sc.obstacles if o.radius == 0.04]
    assert {round(o.centre[0], 6) for o in bars} == {0.8}  # one plane, x = 800 mm


def test_drift_free_off_is_the_same_qp_object_and_values():
    qp = StepQP(
        G=np.ones(3), uhat=np.zeros(3), A=np.ones((1, 3)), b=[1.0], lb=-np.ones(3), ub=np.ones(3)
    )
    assert drift_free(qp, np.ones(3), np.zeros(3), 0.0, 0.05, 0.01) is qp
    # on: uhat moves by -c dt (q - q0) / delta, G and rows stay
    on = drift_free(qp, np.array([0.1, 0.0, -0.2]), np.zeros(3), 4.0, 0.05, 0.01)
    np.testing.assert_allclose(on.uhat, [-2.0, 0.0, 4.0])
    np.testing.assert_array_equal(on.G, qp.G)
    np.testing.assert_array_equal(on.A, qp.A)


def test_a_zero_gain_builds_every_step_qp_bit_for_bit():
    sc = scenarios.load("pa10_circle")  # a shipped spatial case, obstacles in danger
    assert sc.formulation.drift_free_gain == 0.0
    zero = dataclasses.replace(sc, formulation=dataclasses.replace(sc.formulation))
    on = dataclasses.replace(
        sc, formulation=dataclasses.replace(sc.formulation, drift_free_gain=4.0)
    )
    R0 = sc.arm.kinematics(sc.q0).ee_rotation
    q = sc.q0 + 0.01
    a = step_model(sc, q, np.zeros(7), 0.0, R0).qp
    b = step_model(zero, q, np.zeros(7), 0.0, R0).qp
    c = step_model(on, q, np.zeros(7), 0.0, R0).qp
    assert a.packed.tobytes() == b.packed.tobytes()
    assert a.packed.tobytes() != c.packed.tobytes()  # the comparison can fail


def closed_loop_drift(name: str) -> float:
    tr = scenarios.simulate(scenarios.load(name), solvers.make("reference"))
    assert tr.summary()["fallbacks"] == 0
    return joint_drift(tr.frame())


def test_drift_free_reduces_the_pa10_circles_joint_drift():
    on, off = scenarios.load("lit_pa10_circle_rmp"), scenarios.load("lit_pa10_circle_mvn")
    assert on.formulation.drift_free_gain > 0 and off.formulation.drift_free_gain == 0
    assert closed_loop_drift("lit_pa10_circle_rmp") < closed_loop_drift("lit_pa10_circle_mvn")


@pytest.mark.parametrize("bad", [-1.0, MAX_DRIFT_FREE_GAIN * 2, "nan"])
def test_a_bad_gain_names_file_key_and_value(tmp_path, bad):
    src = (LITERATURE_DIR / "lit_planar6_rmp.toml").read_text()
    text = src.replace("drift_free_gain = 4.0", f"drift_free_gain = {bad}")
    assert text != src
    path = tmp_path / "bad_gain.toml"
    path.write_text(text)
    with pytest.raises(
        scenarios.ScenarioError, match=r"bad_gain\.toml.*formulation\.drift_free_gain.*(-1|40|nan)"
    ):
        scenarios.load(path)
