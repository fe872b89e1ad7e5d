"""bench.plan.suites: suite data and resolution of a selection into jobs."""

from __future__ import annotations

import dataclasses

import pytest

import solvers
from bench.errors import SelectionError, UsageError
from bench.plan import suites
from bench.plan.suites import Job, resolve
from solvers.profiles import settings_for

PAPER_SCENARIOS = ["case_i", "case_i_free", "case_ii", "case_ii_free"]


def test_paper_suite_is_every_available_solver_on_four_scenarios_both_modes_profile_mid():
    jobs = resolve("paper", valid_scenarios=PAPER_SCENARIOS)
    avail = solvers.available()
    assert len(jobs) == 4 * len(avail) * 2
    assert {j.scenario for j in jobs} == set(PAPER_SCENARIOS)
    assert {j.solver for j in jobs} == set(avail)
    assert {j.profile for j in jobs} == {"mid"}
    assert {j.mode for j in jobs} == {"replay", "closed_loop"}
    assert len({j.job_id for j in jobs}) == len(jobs)
    assert jobs == sorted(jobs)


def test_overrides_and_comma_lists_and_all_profiles():
    jobs = resolve(
        "paper",
        scenarios=["case_i"],
        solver_names=["reference,reference"],
        profiles=["all"],
        modes=["replay"],
        valid_scenarios=PAPER_SCENARIOS,
    )
    assert [j.profile for j in jobs] == sorted(solvers.profiles())
    assert {j.job_id.split("/")[1] for j in jobs} == {"reference"}


def test_quick_suite_skips_its_unavailable_solvers_only():
    jobs = resolve("quick", valid_scenarios=PAPER_SCENARIOS)
    names = {j.solver for j in jobs}
    assert names and names <= set(solvers.available())
    assert names == set(suites.SUITES["quick"].solvers) & set(solvers.available())


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        ({"suite": "nope"}, r"unknown suite 'nope'; valid: paper, quick"),
        ({"scenarios": ["case_x"]}, r"unknown scenario 'case_x'; valid: case_i, case_i_free"),
        ({"solver_names": ["nosuch"]}, r"unknown solver 'nosuch'; valid: .*reference"),
        ({"profiles": ["ultra"]}, r"unknown profile 'ultra'; valid: default, high, low, mid"),
        ({"modes": ["open_loop"]}, r"unknown mode 'open_loop'; valid: replay, closed_loop"),
    ],
)
def test_unknown_names_list_the_valid_ones(kwargs, pattern):
    with pytest.raises(SelectionError, match=pattern):
        resolve(**{"valid_scenarios": PAPER_SCENARIOS, **kwargs})


def test_unavailable_solver_says_why():
    solvers.register_unavailable("ghost-solver", "library ghost not installed")
    try:
        with pytest.raises(
            SelectionError,
            match="'ghost-solver' is not available here: library ghost not installed",
        ):
            resolve("paper", solver_names=["ghost-solver"], valid_scenarios=PAPER_SCENARIOS)
    finally:
        solvers.unregister("ghost-solver")


def test_job_id_roundtrip():
    j = Job("case_i", "closed_loop", "mid", "qpsolvers-daqp")
    assert j.job_id == "case_i/qpsolvers-daqp/mid/closed_loop"
    assert Job.from_id(j.job_id) == j


def test_scale_and_random_suites_are_data():
    scale, rnd = suites.SUITES["scale"], suites.SUITES["random"]
    assert (
        scale.family == "scale" and scale.n == (3, 4, 5, 7, 10, 15, 20) and scale.solvers == "all"
    )
    assert set(scale.modes) == set(suites.MODES) and len(scale.seeds) >= 2
    assert rnd.family == "random" and rnd.seeds == tuple(range(50))


def test_parse_ints_ranges_and_lists():
    assert suites.parse_ints("0-3,7,2") == (0, 1, 2, 3, 7)
    for bad in ("3-1", "a", "-2", ""):
        with pytest.raises(SelectionError):
            suites.parse_ints(bad)


def test_a_bad_suites_file_names_file_key_value(tmp_path):
    text = suites.SUITES_FILE.read_text().replace("repeats = 5", "repeats = 0", 1)
    f = tmp_path / "suites.toml"
    f.write_text(text)
    with pytest.raises(SelectionError, match=r"suites.toml: suites.paper.repeats = 0"):
        suites.load_suites(f)


# ------------------------------------------------------------------ several families in one suite

_MULTI = """
[reproducers]
max_path_error_mm = 1.0

[suites.two]
description = "two families"
solvers = ["reference"]
profiles = ["mid"]
modes = ["closed_loop"]
repeats = 1

[[suites.two.families]]
family = "random"
seeds = "0-2"

[[suites.two.families]]
family = "scale"
seeds = [4]
n = [3, 20]
"""


def _suites_file(tmp_path, text: str = _MULTI):
    f = tmp_path / "suites.toml"
    f.write_text(text)
    return f


def test_a_suite_lists_several_families_each_with_its_seeds_and_n(tmp_path):
    s = suites.load_suites(_suites_file(tmp_path))[0]["two"]
    assert s.families == (
        suites.FamilySeeds("random", (0, 1, 2), ()),
        suites.FamilySeeds("scale", (4,), (3, 20)),
    )
    assert s.family is None and s.scenarios == ()


def test_a_one_family_suite_reads_as_before():
    scale = suites.SUITES["scale"]
    assert scale.families == (suites.FamilySeeds("scale", scale.seeds, scale.n),)
    assert suites.SUITES["paper"].families == ()


@pytest.mark.parametrize(
    "old,new,match",
    [
        ('family = "scale"', 'family = "nope"', r"suites.two.families\[1\].family = 'nope'"),
        ("n = [3, 20]", "n = [1]", r"suites.two.families\[1\] = .*n >= 2"),
        ('seeds = "0-2"', 'seeds = "2-0"', r"suites.two.families\[0\].seeds = '2-0'"),
        ("seeds = [4]", "seeds = [4]\nlinks = 3", r"suites.two.families\[1\].links = 3"),
        ('family = "scale"', 'family = "random"', r"families\[1\].family = 'random'.*once"),
        ("repeats = 1\n", 'repeats = 1\nfamily = "random"\n', r"suites.two = .*exactly one of"),
    ],
)
def test_bad_families_name_file_key_value(tmp_path, old, new, match):
    assert old in _MULTI
    f = _suites_file(tmp_path, _MULTI.replace(old, new, 1))
    with pytest.raises(SelectionError, match=rf"suites.toml: .*{match}"):
        suites.load_suites(f)


def test_the_cli_generates_every_family_of_the_suite(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from bench.cli import main as cli

    calls = []

    def generate(family, seed, n=None):
        calls.append((family, seed, n))
        return SimpleNamespace(name=f"{family}-{seed}-{n}")

    api = SimpleNamespace(generate=generate)
    s = suites.load_suites(_suites_file(tmp_path))[0]["two"]
    for fam in s.families:
        cli._generate_scenarios(api, fam.family, s, None, None)
    assert calls == [("random", i, None) for i in range(3)] + [("scale", 4, 3), ("scale", 4, 20)]
    calls.clear()
    for fam in s.families:  # --seeds replaces every family's; --n only where n is listed
        cli._generate_scenarios(api, fam.family, s, "7", "5")
    assert calls == [("random", 7, None), ("scale", 7, 5)]


def test_the_safety_suite_is_data():
    s = suites.SUITES["safety"]
    assert [f.family for f in s.families] == ["random", "scale", "panda", "pa10"]
    assert s.modes == ("closed_loop",) and s.repeats == 1 and "reference" in s.solvers
    assert "fuzzy_weighting" in s.formulations  # the paper's, beside the others


# ------------------------------------------------------------------ the literature suite

LIT = suites.SUITES["literature"]


def test_the_literature_suite_runs_every_registered_solver():
    jobs = resolve("literature", valid_scenarios=list(LIT.scenarios))
    assert {j.solver for j in jobs} == set(solvers.available())
    assert LIT.timeout is not None and LIT.timeout > 0
    mid = [j for j in jobs if j.profile == "mid"]
    avail = set(solvers.available())
    assert {(j.scenario, j.solver, j.mode) for j in mid} == {
        (sc, so, md) for sc in LIT.scenarios for so in avail for md in ("replay", "closed_loop")
    }


def test_the_literature_suite_adds_its_noise_jobs_for_the_literature_networks_alone():
    from bench.report.sections.literature import LITERATURE_NETWORKS

    jobs = resolve("literature", valid_scenarios=list(LIT.scenarios))
    noisy = [j for j in jobs if j.profile != "mid"]
    [extra] = LIT.also
    assert {(j.solver, j.profile, j.mode, j.scenario) for j in noisy} == {
        (so, pr, "closed_loop", sc)
        for so in LITERATURE_NETWORKS
        for pr in ("noise_constant", "noise_bounded")
        for sc in extra.scenarios
    }
    for j in noisy:  # the profile injects noise into that network, seeded
        got = settings_for(j.solver, j.profile)
        assert got["noise"] == j.profile.removeprefix("noise_") and "noise_seed" in got
    # an explicit solver or profile list replaces the suite's lists, its extras included;
    # --mode narrows them as it does the suite's own
    valid = list(LIT.scenarios)
    only = resolve("literature", solver_names=["dual-neural-network"], valid_scenarios=valid)
    assert {j.profile for j in only} == {"mid"}
    assert {j.profile for j in resolve("literature", profiles=["mid"], valid_scenarios=valid)} == {
        "mid"
    }
    replay = resolve("literature", modes=["replay"], valid_scenarios=valid)
    assert {j.profile for j in replay} == {"mid"}
    narrowed = resolve("literature", scenarios=["lit_planar6_rmp"], valid_scenarios=valid)
    assert {j.profile for j in narrowed} == {"mid"}


_ALSO = """
[reproducers]
max_path_error_mm = 1.0

[suites.one]
description = "one"
scenarios = ["case_i", "case_ii"]
solvers = ["reference"]
profiles = ["mid"]
modes = ["closed_loop"]
repeats = 1
timeout = 30

[[suites.one.also]]
scenarios = ["case_i"]
solvers = ["reference"]
profiles = ["high"]
modes = ["replay"]
"""


def test_a_suite_reads_its_timeout_and_job_sets(tmp_path):
    s = suites.load_suites(_suites_file(tmp_path, _ALSO))[0]["one"]
    assert s.timeout == 30.0
    assert s.also == (suites.JobSet(("reference",), ("high",), ("replay",), ("case_i",)),)
    assert suites.SUITES["quick"].timeout is None and suites.SUITES["quick"].also == ()


@pytest.mark.parametrize(
    "old,new,match",
    [
        ("timeout = 30", "timeout = 0", r"suites.one.timeout = 0"),
        ("timeout = 30", 'timeout = "long"', r"suites.one.timeout = 'long'"),
        ('profiles = ["high"]', "profiles = []", r"suites.one.also\[0\].profiles = \[\]"),
        ('modes = ["replay"]', 'modes = ["open"]', r"suites.one.also\[0\].modes = \['open'\]"),
        ('scenarios = ["case_i"]\nsolvers', "scenarios = []\nsolvers", r"also\[0\].scenarios"),
        ('modes = ["replay"]', 'modes = ["replay"]\nrepeats = 2', r"also\[0\].repeats = 2"),
    ],
)
def test_a_bad_timeout_or_job_set_names_file_key_value(tmp_path, old, new, match):
    assert old in _ALSO
    f = _suites_file(tmp_path, _ALSO.replace(old, new, 1))
    with pytest.raises(SelectionError, match=rf"suites.toml: .*{match}"):
        suites.load_suites(f)


def test_the_cli_takes_the_suites_timeout_unless_given(tmp_path):
    import scenarios
    from bench.cli import main as cli

    def plan(*more: str):
        argv = ["run", "--suite", "literature", "--scenario", "lit_planar6_rmp"]
        argv += ["--solver", "reference", "--out", str(tmp_path / "o"), *more]
        return cli.plan_from_args(cli.build_parser().parse_args(argv), scenarios)

    assert plan().opts.timeout == LIT.timeout
    assert plan("--timeout", "7").opts.timeout == 7.0
    argv = ["run", "--scenario", "case_i", "--solver", "reference", "--out", str(tmp_path / "p")]
    paper = cli.plan_from_args(cli.build_parser().parse_args(argv), scenarios)
    assert paper.opts.timeout == cli.DEFAULT_TIMEOUT


def test_a_job_set_may_name_scenarios_beyond_the_suites_run_only_without_scenario(
    tmp_path, monkeypatch
):
    """A suite's [[also]] may run scenarios of its own choosing (here: the fitted cases,
    with the reference alone); a --scenario selection leaves them out, and a name no
    scenario has is refused when the suite is planned."""
    import scenarios
    from bench.cli import main as cli

    fitted = ("case_i_fit", "case_i_fit_free")
    paper = suites.SUITES["paper"]
    extra = suites.JobSet(("reference",), ("mid",), ("replay",), fitted)
    monkeypatch.setitem(suites.SUITES, "paper", dataclasses.replace(paper, also=(extra,)))

    def jobs(*more: str):
        argv = ["run", "--suite", "paper", "--out", str(tmp_path / "o"), *more]
        return cli.plan_from_args(cli.build_parser().parse_args(argv), scenarios).jobs

    assert suites.SUITES["paper"].also_scenarios() == list(fitted)
    added = {(j.scenario, j.solver, j.mode) for j in jobs() if j.scenario in fitted}
    assert added == {(n, "reference", "replay") for n in fitted}
    assert {j.scenario for j in jobs()} - set(fitted) == set(paper.scenarios)
    assert not [j for j in jobs("--scenario", "case_i") if j.scenario in fitted]
    broken = suites.JobSet(("reference",), ("mid",), ("replay",), ("no_such_case",))
    monkeypatch.setitem(suites.SUITES, "paper", dataclasses.replace(paper, also=(broken,)))
    with pytest.raises(UsageError, match="no_such_case"):
        jobs()


def test_every_shipped_urdf_arm_is_in_the_arms_suite():
    """The UR5, Kinova and iiwa files were shipped in no suite: the arms suite runs every
    shipped URDF scenario (spatial, robot.kind urdf) but the Panda's twins and variants,
    with the Panda's panda_line beside them, both modes, every available solver."""
    import tomllib
    from pathlib import Path

    import scenarios

    data = Path(scenarios.__file__).with_name("data")

    def kind(name: str) -> str:
        return tomllib.loads((data / f"{name}.toml").read_text()).get("robot", {}).get("kind", "")

    urdf = {n for n in scenarios.spatial_names() if kind(n) == "urdf"}
    arms = set(suites.SUITES["arms"].scenarios)
    assert {n for n in urdf if not n.startswith("panda_")} | {"panda_line"} == arms
    jobs = resolve("arms", valid_scenarios=scenarios.names())
    assert {j.scenario for j in jobs} == arms
    assert {j.mode for j in jobs} == {"replay", "closed_loop"}
    assert {j.solver for j in jobs} == set(solvers.available())
