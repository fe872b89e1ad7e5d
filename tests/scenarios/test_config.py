import numpy as np
import pytest

import scenarios
from scenarios.config import DATA_DIR
from scenarios.errors import ScenarioError


def test_shipped_names_load():
    assert scenarios.names() == ["case_i", "case_i_free", "case_ii", "case_ii_free"]
    for name in scenarios.names():
        sc = scenarios.load(name)
        assert sc.name == name
        assert sc.steps == 320


def test_units_converted_at_the_edge():
    sc = scenarios.load("case_i")
    assert sc.arm.lengths == pytest.approx((0.4, 0.4, 0.25))
    np.testing.assert_allclose(np.degrees(sc.q0), [80, -80, -80])
    np.testing.assert_allclose(sc.path.velocity, [-0.020557, 0.0])
    assert sc.weighting.d_min == pytest.approx(0.04)
    assert len(sc.obstacles) == 1
    assert scenarios.load("case_i_free").obstacles == ()


def test_base_inheritance_overrides_only_what_it_names():
    a, b = scenarios.load("case_i"), scenarios.load("case_ii")
    assert a.arm == b.arm
    assert (a.control.dt, a.control.delta) == (b.control.dt, b.control.delta)
    np.testing.assert_allclose(np.degrees(b.q0), [120, -110, -100])


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(f'base = "{DATA_DIR / "case_i.toml"}"\n' + text)
    return p


@pytest.mark.parametrize(
    "text, key",
    [
        ("colour = 3\n", "colour"),  # unknown key
        ("[robot]\nwheels = 4\n", "robot.wheels"),  # unknown sub-key
        ('[control]\nstep_s = "fast"\n', "control.step_s"),  # wrong type
        ("[control]\nstep_s = -0.05\n", "control.step_s"),  # impossible value
        ("[robot]\nlink_lengths_mm = [400.0, 0.0, 250.0]\n", "robot.link_lengths_mm"),
        ("[initial]\nq_deg = [80.0, -80.0]\n", "initial.q_deg"),  # wrong length
        ("[initial]\nq_deg = [80.0, -80.0, 200.0]\n", "initial.q_deg"),  # outside joint limits
        ("[path]\nvelocity_mm_s = [-200.0, 0.0]\n", "path"),  # leaves the reach
        ('[weighting]\npolicy = "magic"\n', "weighting.policy"),
        ('[control]\nfallback = "pray"\n', "control.fallback"),
        ("[[obstacles]]\ncentre_mm = [1.0, 2.0]\n", "obstacles[0].radius_mm"),  # missing key
        ("[[obstacles]]\ncentre_mm = [1.0, 2.0]\nradius_mm = -5.0\n", "obstacles[0].radius_mm"),
        ("[robot]\nmax_velocity_deg_s = [30.0, nan, 30.0]\n", "robot.max_velocity_deg_s"),  # NaN
        ("[control]\naccept_tolerance = inf\n", "control.accept_tolerance"),  # infinite
    ],
)
def test_malformed_scenario_is_refused_naming_file_key_value(tmp_path, text, key):
    p = write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        scenarios.load(p)
    msg = str(err.value)
    assert str(p) in msg
    assert err.value.key == key, msg


def test_missing_required_key(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[robot]\nlink_lengths_mm = [400.0, 400.0]\n")
    with pytest.raises(ScenarioError, match=r"robot.joint_min_deg"):
        scenarios.load(p)


def test_not_toml_and_unknown_name(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[robot\n")
    with pytest.raises(ScenarioError, match="valid TOML"):
        scenarios.load(p)
    with pytest.raises(ScenarioError, match="case_i"):
        scenarios.load("no_such_case")


def test_base_cycle_is_refused(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text('base = "b.toml"\n')
    b.write_text('base = "a.toml"\n')
    with pytest.raises(ScenarioError, match="cycle"):
        scenarios.load(a)
