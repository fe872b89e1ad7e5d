import numpy as np
import pytest

import scenarios
from scenarios.config import DATA_DIR
from scenarios.errors import ScenarioError


def test_shipped_names_load():
    assert scenarios.planar_names() == [
        "case_i",
        "case_i_fit",
        "case_i_fit_free",
        "case_i_free",
        "case_ii",
        "case_ii_fit",
        "case_ii_fit_free",
        "case_ii_free",
    ]
    for name in scenarios.planar_names():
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


# ---------------------------------------------------------------- issue 10, classes 4, 6, 7


@pytest.mark.parametrize(
    "text, key",
    [
        ("[control]\nstep_s = 1e308\n", "control.step_s"),  # finite, but absurd
        ("[control]\nstep_s = " + "9" * 400 + "\n", "control.step_s"),  # 400-digit integer
        ("[path]\nduration_s = 1e300\n", "path.duration_s"),
        ("[robot]\nmax_velocity_deg_s = [30.0, 1e300, 30.0]\n", "robot.max_velocity_deg_s"),
        ("[control]\nstep_s = 30.0\n", "control.step_s"),  # larger than the duration
        ("[control]\nstep_s = 1e-7\n", "control.step_s"),  # beyond MAX_STEPS
        ("[control]\nstep_s = 5e-324\n", "control.step_s"),  # subnormal: 16 s / step = inf
        ("[weighting]\nG_min = 1e-308\n", "weighting.G_min"),  # G = 1 / G_min: 2 G = inf
        ("[control]\nequality_unit_mm = 1e-300\n", "control.equality_unit_mm"),
        ("[control]\nequality_unit_mm = 1e6\n", "control.equality_unit_mm"),
        ("[[obstacles]]\ncentre_mm = [10.0, 0.0]\nradius_mm = 50.0\n", "obstacles[0]"),  # base
        ("[[obstacles]]\ncentre_mm = [69.5, 394.0]\nradius_mm = 30.0\n", "obstacles[0]"),  # pose
        (
            "[robot]\nlink_lengths_mm = [" + ", ".join(["10.0"] * 21) + "]\n",
            "robot.link_lengths_mm",
        ),
        ("".join("[[obstacles]]\ncentre_mm = [900.0, 900.0]\nradius_mm = 1.0\n" * 65), "obstacles"),
        ('name = "<b>x</b>"\n', "name"),  # raw HTML in a name
        ('name = "a/b"\n', "name"),  # a slash breaks job ids
        ('name = "_hidden"\n', "name"),
        ('name = "a..b"\n', "name"),
        ('name = "my case"\n', "name"),  # a space breaks Markdown image links
    ],
)
def test_out_of_range_values_are_refused_naming_file_key_value(tmp_path, text, key):
    p = write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        scenarios.load(p)
    assert str(p) in str(err.value) and err.value.key == key, str(err.value)
    assert len(str(err.value)) < 400  # one readable line, a huge value cut short


def test_the_start_pose_obstacle_case_really_touches_the_arm():
    """Guards the reproducer above: the pose obstacle must overlap case_i's start pose."""
    from scenarios.geometry import Circle, link_clearances

    sc = scenarios.load("case_i")
    joints = sc.arm.joint_positions(sc.q0)
    assert link_clearances(joints, (Circle((0.0695, 0.394), 0.03),)).min() < 0


def test_an_inheriting_file_is_named_after_itself(tmp_path):
    p = tmp_path / "my_variant.toml"
    p.write_text('base = "case_i"\n[control]\nstep_s = 0.05\n')
    assert scenarios.load(p).name == "my_variant"
    p.write_text('base = "case_i"\nname = "chosen"\n')
    assert scenarios.load(p).name == "chosen"


def test_relative_base_and_rules_resolve_against_the_file_not_the_cwd(tmp_path, monkeypatch):
    here, there = tmp_path / "cwd", tmp_path / "files"
    here.mkdir()
    there.mkdir()
    (here / "parent.toml").write_text("colour = 1\n")  # a decoy in the current folder
    (there / "parent.toml").write_text((DATA_DIR / "case_i.toml").read_text())
    (there / "child.toml").write_text('base = "parent.toml"\n')
    monkeypatch.chdir(here)
    assert scenarios.load(there / "child.toml").name == "child"
    (here / "case_i").write_text("decoy")  # a bare name is a shipped name, not a cwd file
    (there / "c2.toml").write_text('base = "case_i"\n')
    assert scenarios.load(there / "c2.toml").arm == scenarios.load("case_i").arm


def test_base_and_rules_must_be_scenario_and_rule_files_and_are_never_echoed(tmp_path):
    secret = tmp_path / "secret.toml"
    secret.write_text('password = "hunter2"\n')
    (tmp_path / "notoml").write_text("x")
    for text in ('base = "secret.toml"\n', 'base = "notoml"\n'):
        p = tmp_path / "s.toml"
        p.write_text(text)
        with pytest.raises(ScenarioError) as err:
            scenarios.load(p)
        assert "hunter2" not in str(err.value) and "password" not in str(err.value)
        assert err.value.key in ("base", "(name)")
    for rules in ("secret.toml", "notoml"):
        p = write(tmp_path, f'[weighting]\nrules = "{rules}"\n')
        with pytest.raises(ScenarioError) as err:
            scenarios.load(p)
        assert "hunter2" not in str(err.value) and err.value.key == "weighting.rules"


def test_a_deep_base_chain_is_refused_not_a_recursion_error(tmp_path):
    (tmp_path / "f0.toml").write_text((DATA_DIR / "case_i.toml").read_text())
    for k in range(1, 40):
        (tmp_path / f"f{k}.toml").write_text(f'base = "f{k - 1}.toml"\n')
    with pytest.raises(ScenarioError, match="chain of at most"):
        scenarios.load(tmp_path / "f39.toml")


@pytest.mark.parametrize("name", ["case_i", "case_ii"])
def test_default_kinematics_table_keeps_the_case_bit_for_bit(tmp_path, name):
    import solvers
    from scenarios.config import merged_data, to_text

    data = merged_data(name)
    data["kinematics"] = {"angles": "relative", "base_mm": [0.0, 0.0]}
    p = tmp_path / f"{name}_k.toml"
    ra, rb = solvers.make("reference"), solvers.make("reference")
    # the first 5 steps (0.25 s) of the case, with and without the explicit default table
    short = {**data, "path": {**data["path"], "duration_s": 0.25}}
    p.write_text(to_text(short))
    base = {**merged_data(name), "path": {**data["path"], "duration_s": 0.25}}
    p2 = tmp_path / f"{name}_short.toml"
    p2.write_text(to_text(base))
    tk = scenarios.simulate(scenarios.load(p), ra)
    t0 = scenarios.simulate(scenarios.load(p2), rb)
    assert len(tk.steps) == 5
    for sk, s0 in zip(tk.steps, t0.steps):
        assert np.array_equal(sk.qp.A, s0.qp.A) and np.array_equal(sk.qp.b, s0.qp.b)
        assert np.array_equal(sk.qp.G, s0.qp.G) and np.array_equal(sk.u, s0.u)


def test_kinematics_table_is_validated(tmp_path):
    p = tmp_path / "k.toml"
    p.write_text('base = "case_i"\n[kinematics]\nangles = "sideways"\n')
    with pytest.raises(ScenarioError, match=r"kinematics.angles.*sideways"):
        scenarios.load(p)
    p.write_text('base = "case_i"\n[kinematics]\nbase_mm = [1.0]\n')
    with pytest.raises(ScenarioError, match=r"kinematics.base_mm"):
        scenarios.load(p)
    # a base moved 2 m away puts the path out of reach: refused, naming the path
    p.write_text(
        'base = "case_i"\n[kinematics]\nbase_mm = [2000.0, 0.0]\n[path]\nkind = "polyline"\n'
        "waypoints_mm = [[210.0, 0.0], [-100.0, 0.0]]\nspeed_mm_s = 20.0\nduration_s = 15.0\n"
    )
    with pytest.raises(ScenarioError, match=r"path"):
        scenarios.load(p)


# ---------------------------------------------------------------- files of any kind


@pytest.fixture
def deadline():
    """Fail (not hang) a test whose file read blocks: SIGALRM after 10 s."""
    import signal

    def expire(signum, frame):
        raise TimeoutError("the load blocked for 10 s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _refused(path, *texts):
    with pytest.raises(ScenarioError) as err:
        scenarios.load(path)
    msg = str(err.value)
    assert "\n" not in msg and all(t in msg for t in texts), msg
    return err.value


def _special_files(tmp_path):
    """(name, path) of a FIFO, links to /dev/zero and /dev/urandom, a symlink loop."""
    import os

    os.mkfifo(tmp_path / "fifo.toml")
    (tmp_path / "zero.toml").symlink_to("/dev/zero")
    (tmp_path / "random.toml").symlink_to("/dev/urandom")
    (tmp_path / "loop.toml").symlink_to(tmp_path / "loop.toml")
    return [
        ("fifo.toml", "a FIFO"),
        ("zero.toml", "a character device"),
        ("random.toml", "a character device"),
        ("loop.toml", "a path without a symlink loop"),
    ]


def test_base_naming_a_fifo_a_device_or_a_symlink_loop_is_refused(tmp_path, deadline):
    for name, kind in _special_files(tmp_path):
        p = tmp_path / "s.toml"
        p.write_text(f'base = "{name}"\n')
        _refused(p, name, kind)
        _refused(tmp_path / name, name, kind)  # the file itself, loaded directly


def test_rules_naming_a_fifo_or_a_device_are_refused(tmp_path, deadline):
    for name, kind in _special_files(tmp_path):
        err = _refused(write(tmp_path, f'[weighting]\nrules = "{name}"\n'), name, kind)
        assert err.key == "(file)"


def test_an_oversized_or_non_utf8_base_is_refused_naming_it(tmp_path):
    from scenarios.toml_files import MAX_FILE_BYTES

    big = tmp_path / "big.toml"
    big.write_text((DATA_DIR / "case_i.toml").read_text() + "#" * MAX_FILE_BYTES + "\n")
    p = tmp_path / "s.toml"
    p.write_text('base = "big.toml"\n')
    _refused(p, "big.toml", "bytes", f"at most {MAX_FILE_BYTES}")
    latin = tmp_path / "latin.toml"
    latin.write_bytes((DATA_DIR / "case_i.toml").read_bytes() + b'description = "caf\xe9"\n')
    p.write_text('base = "latin.toml"\n')
    _refused(p, "latin.toml", "byte 0xe9", "UTF-8")


def test_deeply_nested_toml_is_refused_naming_the_file(tmp_path):
    p = write(tmp_path, "x = " + "[" * 20_000 + "]" * 20_000 + "\n")
    assert _refused(p, str(p), "nested").key == "(file)"
    with pytest.raises(ScenarioError, match="nested"):
        scenarios.from_text("x = " + "[" * 20_000 + "]" * 20_000 + "\n", "t.toml")


def test_the_step_maximum_is_the_documented_one_and_holds(tmp_path):
    from scenarios.config import MAX_STEPS

    doc = (DATA_DIR.parents[1] / "docs" / "ARCHITECTURE.md").read_text()
    assert f"Documented maxima\n(`scenarios/config.py`): {MAX_STEPS:,} steps" in doc
    duration = 16.0  # case_i's
    assert scenarios.load(write(tmp_path, f"[control]\nstep_s = {duration / MAX_STEPS!r}\n"))
    over = write(tmp_path, f"[control]\nstep_s = {duration / (MAX_STEPS + 1)!r}\n")
    _refused(over, "control.step_s", f"at most {MAX_STEPS} steps")


def test_the_step_maximum_runs_within_the_default_job_limit():
    """MAX_STEPS closed-loop steps of the reference on case_i, at the CPU time a step takes
    here (CPU, not wall: less sensitive to a loaded machine), fit the default --timeout."""
    import time

    import solvers
    from bench.cli.main import DEFAULT_TIMEOUT
    from scenarios.config import MAX_STEPS

    sc = scenarios.load("case_i")
    scenarios.simulate(sc, solvers.make("reference"))  # imports and first calls, untimed
    t0 = time.process_time()
    traj = scenarios.simulate(sc, solvers.make("reference"))
    per_step = (time.process_time() - t0) / len(traj.steps)
    limit = DEFAULT_TIMEOUT  # --timeout's default, for a suite without its own
    assert MAX_STEPS * per_step <= limit, f"{MAX_STEPS} steps x {per_step * 1e3:.2f} ms"
