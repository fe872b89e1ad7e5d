"""bench.experiments.overhead runs, and its bare loops do the same work as the adapters
(same answers).

Timings are the benchmark's business, not a test's: nothing here asserts a speed.
"""

from __future__ import annotations

import pytest

from bench.errors import UsageError
from bench.experiments import overhead
from solvers.problems import drifting_sequence

QPS = drifting_sequence(0, n=3, m=2, steps=6)


@pytest.mark.parametrize(
    "name",
    [
        "osqp",
        "casadi-ipopt",
        "casadi-qrqp",
        "cvxpy-proxqp",
        "cvxpy-osqp",
        "qpsolvers-daqp",
        "qpsolvers-highs",
        "daqp",
        "proxqp",
        "piqp",
        "clarabel",
        "quadprog",
        "highs",
    ],
)
def test_bare_loop_gives_the_adapters_answers(name):
    r = overhead.measure(name, QPS, "mid", repeats=1)
    assert r["bare"] > 0 and r["adapter"] > 0
    assert r["diff"] <= 1e-12, f"{name}: bare and adapter answers differ by {r['diff']}"


def test_every_adapter_has_a_bare_loop():
    for name in overhead.selected(None):
        assert issubclass(overhead.bare_for(name), overhead.Bare)


def test_main_prints_a_table(capsys):
    assert (
        overhead.main(
            [
                "--solvers",
                "osqp,qpsolvers-quadprog",
                "--steps",
                "5",
                "--repeats",
                "1",
                "--source",
                "drift",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "| osqp " in out and "| qpsolvers-quadprog " in out and "overhead" in out


def test_unknown_solver_is_a_clear_error(capsys):
    from bench.cli import main as cli

    with pytest.raises(UsageError, match="--solvers nope: 'nope' matches no adapter"):
        overhead.main(["--solvers", "nope", "--steps", "5"])
    # through the CLI: one line on stderr, exit 2 (a SystemExit(message) once gave an
    # empty stderr)
    assert cli.main(["overhead", "--solvers", "nope", "--steps", "5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "--solvers nope" in err
