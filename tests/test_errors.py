"""The project's error classes: validation raises them (never the bare builtin), each is
still a ``ValueError`` where callers expect one, and each builds its message in one place.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import bench.errors as bench_errors
import scenarios.errors as scenario_errors
import solvers
import solvers.errors as solver_errors
from bench.errors import DataFileError, OptionError, SchemaError, SelectionError
from bench.report.animation import frame_stride
from bench.results import metrics, storage
from scenarios.errors import ModelError, ScenarioError
from scenarios.kinematics import PlanarArm
from solvers import StepQP
from solvers.errors import (
    ArmBenchError,
    ProblemError,
    RegistrationError,
    SettingCheckError,
    SettingError,
)
from solvers.networks.base import positive_int
from solvers.registry import UnknownSolverError

TOOL = Path(__file__).parents[1] / "docs" / "tools" / "code_census.py"
ERROR_MODULES = (solver_errors, scenario_errors, bench_errors)


def _census():
    spec = importlib.util.spec_from_file_location("code_census", TOOL)
    assert spec is not None and spec.loader is not None
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def test_no_bare_value_error_is_raised_outside_the_errors_modules():
    tool = _census()
    bare = [
        f"{m}:{node.lineno}"
        for m, path in tool.modules().items()
        if m.rpartition(".")[2] != "errors"
        for node in ast.walk(ast.parse(path.read_text()))
        if tool.is_bare_value_error(node)
    ]
    assert bare == [], "raise the package's class from its errors module instead"


@pytest.mark.parametrize(
    "source, bare",
    [
        ("raise ValueError('x')", True),
        ("raise ValueError", True),
        ("raise ProblemError('f', 'why')", False),
        ("raise errors.ValueError('x')", False),
        ("raise", False),
    ],
)
def test_the_census_tells_the_builtin_from_the_projects_classes(source, bare):
    node = ast.parse(source).body[0]
    assert _census().is_bare_value_error(node) is bare


@pytest.mark.parametrize("module", ERROR_MODULES, ids=lambda m: m.__name__)
def test_every_error_class_is_the_projects_and_a_value_error_where_it_is_about_values(module):
    classes = [
        c
        for _, c in inspect.getmembers(module, inspect.isclass)
        if issubclass(c, BaseException) and c.__module__ == module.__name__
    ]
    assert classes
    for c in classes:
        assert issubclass(c, ArmBenchError), c
    # the roots and the command line's and a run's own errors are not about a value
    not_values = {"ArmBenchError", "SolverError", "BenchError", "UsageError", "RunError"}
    for c in classes:
        if c.__name__ not in not_values:
            assert issubclass(c, ValueError), c


def test_problem_error_names_the_field_first():
    e = ProblemError("StepQP.G", "the problem has no variables")
    assert (e.field, e.why) == ("StepQP.G", "the problem has no variables")
    assert str(e) == "StepQP.G: the problem has no variables"


def test_a_malformed_qp_raises_problem_error_naming_the_field():
    with pytest.raises(ProblemError) as info:
        StepQP(G=[1.0, -1.0], uhat=[0.0, 0.0], A=np.zeros((0, 2)), b=[], lb=[-1, -1], ub=[1, 1])
    assert info.value.field == "StepQP.G"
    assert "G[1] = -1.0" in info.value.why


def test_setting_error_names_solver_key_value_and_what_is_accepted():
    e = SettingError("projection-network", "grow", 0.5, ">= 1")
    assert (e.solver, e.key, e.value, e.expected) == ("projection-network", "grow", 0.5, ">= 1")
    assert str(e) == "projection-network: setting 'grow' must be >= 1, got 0.5"


def test_a_setting_check_says_what_it_accepts_and_the_solver_names_the_rest():
    with pytest.raises(SettingCheckError) as check:
        positive_int(0)
    assert check.value.expected == "an integer >= 1"
    with pytest.raises(SettingError) as made:
        solvers.make("projection-network", max_steps=0)
    assert (made.value.key, made.value.value) == ("max_steps", 0)
    assert made.value.expected == check.value.expected


def test_the_adaptive_step_outside_its_range_names_dt_and_the_range():
    with pytest.raises(SettingError, match=r"'dt' must be within \[dt_min, dt_max\]") as info:
        solvers.make("projection-network", scheme="adaptive", dt=10.0, dt_min=0.1, dt_max=1.0)
    assert (info.value.key, info.value.value) == ("dt", 10.0)


def test_registration_and_family_mistakes_have_their_own_classes():
    class Nameless(solvers.Solver):
        name = ""

    with pytest.raises(RegistrationError, match="Nameless has no name"):
        solvers.register(Nameless)
    with pytest.raises(UnknownSolverError, match="unknown solver family 'nope'"):
        solvers.names(family="nope")


def test_model_error_puts_the_object_where_a_scenario_error_puts_the_file():
    e = ModelError("PlanarArm", "lengths", (1.0,), "at least 2 links")
    assert isinstance(e, ScenarioError)
    assert (e.path, e.key, e.value) == ("PlanarArm", "lengths", (1.0,))
    assert str(e) == "PlanarArm: lengths = (1.0,): expected at least 2 links"
    with pytest.raises(ModelError, match="PlanarArm: lengths"):
        PlanarArm(lengths=(1.0, -2.0))


def test_selection_error_builders():
    e = SelectionError.not_one_of("batch", "mode", "fast", ["loop", "native"])
    assert str(e) == "batch: mode must be one of ['loop', 'native'], got 'fast'"
    e = SelectionError.unknown("mode", "fast", ("replay", "closed_loop"))
    assert str(e) == "unknown mode 'fast'; valid: replay, closed_loop"
    with pytest.raises(SelectionError, match="unknown part table 'nope'; valid: steps"):
        storage.write_part(Path("unused"), "nope", "key", pd.DataFrame())
    with pytest.raises(SelectionError, match="performance_ratios: time must be one of"):
        metrics.performance_ratios(pd.DataFrame(), time="wall")


def test_data_file_error_names_file_key_value_and_what_is_expected():
    e = DataFileError.bad_key("b.toml", "n", [1], "integers in [2, 7]")
    assert str(e) == "b.toml: key 'n' must be integers in [2, 7], got [1]"


def test_option_error_names_the_option_value_and_what_is_expected():
    e = OptionError.must_be("write_gif: stride", 0, ">= 1")
    assert str(e) == "write_gif: stride must be >= 1, got 0"
    with pytest.raises(OptionError, match="write_gif: stride must be >= 1, got 0"):
        frame_stride(10, 0)
    with pytest.raises(OptionError, match="times must be finite and >= 0"):
        metrics.shifted_geometric_mean([1.0, -1.0])


def test_a_row_outside_the_schema_is_a_schema_error():
    with pytest.raises(SchemaError, match="missing column"):
        storage.to_table(storage.STEPS, pd.DataFrame({"x": [1]}))


def test_a_scenario_error_keeps_a_long_path_whole_and_cuts_a_huge_value():
    """A URDF error's value (a temp path and the reason, about 200 characters) stays whole;
    a whole table or a 400-digit number is cut, saying how long it was."""
    from scenarios.errors import ScenarioError

    path_and_reason = "/tmp/" + "d" * 150 + "/arm.urdf: joint 'panda_joint1' velocity = 0"
    assert "panda_joint1" in str(ScenarioError("f.toml", "robot.urdf", path_and_reason, "x"))
    huge = str(ScenarioError("f.toml", "k", 10**400, "a small number"))
    assert "(401 characters)" in huge and len(huge) < 400
