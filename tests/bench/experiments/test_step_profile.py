"""The per-step profile of a network call (bench/experiments/step_profile.py)."""

from __future__ import annotations

from bench.cli import main as cli
from bench.experiments import step_profile
from solvers.problems import paper_sequence


def test_every_part_is_timed_for_the_network_and_the_whole_call_for_the_others():
    qps = paper_sequence(3, 6, seed=0)
    rows = step_profile.profile(qps, "projection-network", ["reference"], "mid", repeats=1)
    parts = {(s, p) for s, p, _ in rows}
    net = "projection-network"
    want = {(net, p) for p in ("dispatch", "adapter", "claim check", "Solution")}
    want |= {(s, p) for s in (net, "reference") for p in ("solve_time", "solve")}
    assert parts == want
    assert all(sec > 0 for _, _, sec in rows)
    # the whole call holds the solver's own solve time
    t = {(s, p): sec for s, p, sec in rows}
    assert t[net, "solve"] > t[net, "solve_time"]


def test_bad_options_are_one_line_errors(capsys):
    for argv, words in (
        (["--repeats", "0"], "--repeats must be >= 1, got 0"),
        (["--network", "nope"], "--network: 'nope'"),
    ):
        assert cli.main(["step-profile", *argv]) != 0
        err = capsys.readouterr().err.strip()
        assert words in err and len(err.splitlines()) == 1, err
