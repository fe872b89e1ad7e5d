"""bench.report.sections.literature: the literature's claims as data (the shipped file parses, bad
entries name file, entry, key and value), each kind of check on hand-made frames with
known answers, and the report section on a tiny real run."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pandas as pd
import pytest

import scenarios
from bench.errors import DataFileError
from bench.report import build
from bench.report.document import Block, Heading, Table
from bench.report.sections import literature
from bench.report.sections.literature import LitClaim
from bench.results.reader import read_results

REPO = Path(__file__).resolve().parents[3]


def test_the_shipped_claims_parse_and_name_shipped_cases():
    claims = literature.load_claims()
    assert claims and len({c.id for c in claims}) == len(claims)
    names = set(scenarios.literature_names())
    for c in claims:
        assert c.scenario in names and c.paper
        if c.kind == "drift_below":
            assert c.params["twin"] in names
    assert {c.kind for c in claims} == set(literature.KINDS)


def test_the_section_is_listed_in_the_report():
    assert ("literature", literature.section, False) in build.SECTIONS


GOOD = """
[[claim]]
id = "x.drift"
scenario = "lit_planar6_rmp"
paper = "P"
text = "no drift"
kind = "joint_drift"
max_deg = 0.1
"""


@pytest.mark.parametrize(
    "old, new, words",
    [
        ('kind = "joint_drift"', 'kind = "wobble"', ["claim[0]", "x.drift", "kind", "wobble"]),
        ("max_deg = 0.1", "max_deg = -1.0", ["claim[0]", "max_deg", "-1.0"]),
        ("max_deg = 0.1", 'max_deg = "small"', ["max_deg", "small"]),
        ("max_deg = 0.1", "max_error_mm = 0.1", ["needs", "max_deg"]),
        ("max_deg = 0.1", "max_deg = 0.1\nfactor = 2.0", ["factor", "2.0", "not a key"]),
        ('paper = "P"\n', "", ["claim[0]", "paper"]),
    ],
)
def test_bad_entries_name_file_entry_key_and_value(tmp_path, old, new, words):
    path = tmp_path / "lit_claims.toml"
    text = GOOD.replace(old, new)
    assert text != GOOD
    path.write_text(text)
    with pytest.raises(DataFileError) as err:
        literature.load_claims(path)
    for w in ["lit_claims.toml", *words]:
        assert w in str(err.value), (w, str(err.value))


def test_a_duplicate_id_and_a_stray_table_are_refused(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(GOOD + GOOD)
    with pytest.raises(DataFileError, match=r"c\.toml.*x\.drift.*twice"):
        literature.load_claims(path)
    path.write_text("[defaults]\nmin_steps = 3\n" + GOOD)
    with pytest.raises(DataFileError, match=r"c\.toml: defaults"):
        literature.load_claims(path)


# ------------------------------------------------------------------ checks on frames


def frame(q0: list[float], dq: list[float], steps: int = 10, error: float = 1e-5) -> pd.DataFrame:
    """Two joints moving by ``dq`` (rad) per step from ``q0``; dt 0.1 s; one link 0.2 m
    from an obstacle."""
    d: dict[str, Any] = {"step": np.arange(steps), "t": np.arange(steps) * 0.1}
    for i, (a, v) in enumerate(zip(q0, dq)):
        d[f"q_{i}"] = a + v * np.arange(steps)
        d[f"dq_{i}"] = np.full(steps, v)
    d["path_error"] = np.full(steps, error)
    d["clearance_0"] = np.full(steps, 0.2)
    return pd.DataFrame(d)


SCENARIO = SimpleNamespace(
    limits=SimpleNamespace(
        q_min=np.array([-1.0, -1.0]), q_max=np.array([1.0, 1.0]), v_max=np.array([1.0, 1.0])
    ),
    control=SimpleNamespace(dt=0.1),
)


def verdict(kind: str, traj: pd.DataFrame, other: pd.DataFrame | None = None, **params):
    c = LitClaim("c", "a", "P", "t", kind, params)
    table = {"a": traj, "b": other}
    return literature.judge([c], table.get, lambda name: SCENARIO)[0]


def test_joint_drift_counts_the_last_step():
    # 10 steps of 0.01 rad: q(T) - q(0) = 0.1 rad on joint 0
    tr = frame([0.0, 0.0], [0.01, 0.0])
    assert literature.joint_drift(tr) == pytest.approx(0.1)
    assert verdict("joint_drift", tr, max_deg=math.degrees(0.1) * 1.01).match is True
    assert verdict("joint_drift", tr, max_deg=math.degrees(0.1) * 0.99).match is False
    # a joint column another scenario of the results fills is empty here: not a joint
    wide = tr.assign(q_2=np.nan, dq_2=np.nan)
    assert verdict("limits", wide).match is True


def test_limits_catch_an_angle_and_a_speed():
    assert verdict("limits", frame([0.0, 0.0], [0.05, 0.0])).match is True
    # 0.95 + 10 x 0.01 = 1.05 > q_max = 1
    assert verdict("limits", frame([0.95, 0.0], [0.01, 0.0])).match is False
    # 0.2 rad per 0.1 s step = 2 rad/s > v_max = 1
    assert verdict("limits", frame([-0.9, 0.0], [0.0, 0.2], steps=2)).match is False


def test_tracking_clearance_and_drift_below():
    tr = frame([0.0, 0.0], [0.01, 0.0], error=2e-4)
    assert verdict("tracking", tr, max_error_mm=0.3).match is True
    assert verdict("tracking", tr, max_error_mm=0.1).match is False
    assert verdict("clearance", tr, min_mm=150.0).match is True
    assert verdict("clearance", tr, min_mm=250.0).match is False
    free = tr.assign(clearance_0=np.inf)
    assert verdict("clearance", free, min_mm=1.0).match is None  # no obstacle: n/a
    big = frame([0.0, 0.0], [0.2, 0.0])
    assert verdict("drift_below", tr, big, twin="b", factor=0.1).match is True
    assert verdict("drift_below", big, tr, twin="b", factor=0.1).match is False
    assert verdict("drift_below", tr, None, twin="b", factor=0.1).match is None


# ------------------------------------------------------------------ the section


class FakeWriter:
    def __init__(self, res: Any) -> None:
        self.res = res
        self.blocks: list[Block] = []

    def add(self, *blocks: Block | None) -> None:
        self.blocks.extend(b for b in blocks if b is not None)


def test_no_literature_case_no_section():
    w = FakeWriter(SimpleNamespace(scenario_names=["case_i", "case_i_free"]))
    literature.section(w)
    assert w.blocks == []


def test_the_section_renders_on_a_tiny_run(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable, "-m", "bench", "run", "--suite", "literature",
        "--scenario", "lit_planar6_rmp", "--solver", "reference,daqp",
        "--repeats", "1", "--out", str(out), "--quiet",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    w = FakeWriter(read_results(out))
    literature.section(w)
    heads = [b.text for b in w.blocks if isinstance(b, Heading)]
    assert heads == ["The literature's networks and cases"]
    tables = [b for b in w.blocks if isinstance(b, Table)]
    ref, per_solver, conv = tables
    planar6 = [c.id for c in literature.load_claims() if c.scenario == "lit_planar6_rmp"]
    assert [r[0] for r in ref.rows] == planar6
    assert all(r[-1] in ("yes", "no") for r in ref.rows)  # judged, not n/a
    assert [r[0] for r in per_solver.rows] == ["daqp", "reference"]
    assert all(r[-1].isdigit() for r in per_solver.rows)  # fallback steps counted
    assert {r[0] for r in conv.rows} == {"daqp", "reference"}


def test_a_literature_case_without_a_copy_links_its_shipped_file(tmp_path):
    from bench.report import failures
    from scenarios.config import LITERATURE_DIR

    res = SimpleNamespace(path=tmp_path, meta={})  # a folder with no copies, no reproducers
    found = failures.reproducer(res, "lit_pa10_window", "lit_pa10_window/osqp/mid/replay")
    assert found == LITERATURE_DIR / "lit_pa10_window.toml"


# ------------------------------------------------------------------ noise and unfinished jobs


def loop(errors_mm: list[float], fallback: list[bool], status: str) -> pd.DataFrame:
    """A closed loop's trajectory rows: path errors (mm), fallbacks and one status."""
    return pd.DataFrame(
        {
            "path_error": np.asarray(errors_mm) * 1e-3,
            "fallback": fallback,
            "status": [status] * len(errors_mm),
        }
    )


class FakeResults:
    """What the noise and unfinished tables read: the ledger, meta.json's solver settings
    and the trajectories by (scenario, solver, profile, mode)."""

    def __init__(self, runs: dict[tuple[str, str, str], pd.DataFrame | None], outcomes=None):
        outcomes = outcomes or {}
        self.runs = runs
        self.jobs = pd.DataFrame(
            [
                {
                    "scenario": sc,
                    "solver": so,
                    "profile": pr,
                    "mode": "closed_loop",
                    "outcome": outcomes.get((sc, so, pr), "done"),
                    "message": "no result within the time limit of 120 s (worker killed)"
                    if (sc, so, pr) in outcomes
                    else "",
                }
                for sc, so, pr in runs
            ]
        )
        noise = {"noise_level": 1e-3, "noise_seed": 0}
        self.meta = {
            "solvers": {
                so: {
                    "settings": {
                        "mid": {},
                        "noise_constant": {"noise": "constant", **noise},
                        "noise_bounded": {"noise": "bounded", **noise},
                    }
                }
                for _, so, _ in runs
            }
        }

    def trajectory(self, scenario: str, solver: str, profile: str, mode: str):
        return self.runs.get((scenario, solver, profile)) if mode == "closed_loop" else None


def test_the_noise_table_gives_error_acceptance_and_fallbacks_per_network_and_noise():
    net, case = "dual-neural-network", "lit_pa10_circle_rmp"
    base = loop([0.1, 0.2, 0.3], [False] * 3, "optimal")
    const = loop([0.1, 0.2, 0.9], [False] * 3, "inaccurate")
    bounded = loop([0.1, 0.2, 0.3], [True, True, False], "max_iter")
    refused = loop([0.1, 0.2, 0.3], [True] * 3, "max_iter")
    res = FakeResults(
        {
            (case, net, "mid"): base,
            (case, net, "noise_constant"): const,
            (case, net, "noise_bounded"): bounded,
            (case, "lvi-primal-dual-neural-network", "noise_bounded"): refused,
            (case, "daqp", "mid"): base,  # no noise: not in the table
        }
    )
    table = literature.noise_table(res, [case])
    assert table is not None
    rows = {(r[0], r[1]): r for r in table.rows}
    assert set(rows) == {
        (net, "mid"),
        (net, "noise_constant"),
        (net, "noise_bounded"),
        ("lvi-primal-dual-neural-network", "noise_bounded"),
    }
    head = table.header
    col = {h: head.index(h) for h in head}
    r = rows[(net, "noise_constant")]
    assert r[col["noise (field units)"]] == "constant 0.001 (seed 0)"
    assert float(r[col["path error p50 (mm)"]]) == pytest.approx(0.2)
    assert float(r[col["path error max (mm)"]]) == pytest.approx(0.9)
    assert r[col["fallback steps"]] == "0"
    assert "every answer accepted" in r[col["finding"]]
    assert "3.00 x the run without noise" in r[col["finding"]]
    r = rows[(net, "noise_bounded")]
    assert r[col["fallback steps"]] == "2" and r[col["statuses"]] == "max_iter 3"
    assert "refused" in r[col["finding"]] and "within 1%" in r[col["finding"]]
    r = rows[("lvi-primal-dual-neural-network", "noise_bounded")]
    assert "every answer refused" in r[col["finding"]]
    # no noisy run: no table
    assert literature.noise_table(FakeResults({(case, "daqp", "mid"): base}), [case]) is None


def test_a_timed_out_job_shows_as_such_not_vanishes():
    case = "lit_pa10_circle_rmp"
    res = FakeResults(
        {(case, "cvxpy-scs", "mid"): None, (case, "daqp", "mid"): loop([0.1], [False], "x")},
        outcomes={(case, "cvxpy-scs", "mid"): "timed_out"},
    )
    table = literature.unfinished_table(res, [case])
    assert table is not None and "1 of 2" in table.title
    [row] = table.rows
    assert row[:5] == ["cvxpy-scs", "mid", "closed_loop", "timed_out", "1"]
    assert "time limit" in row[-1]
    everything_done = FakeResults({(case, "daqp", "mid"): loop([0.1], [False], "x")})
    assert literature.unfinished_table(everything_done, [case]) is None
    # a noisy job that did not finish keeps its row in the noise table
    res = FakeResults(
        {(case, "dual-neural-network", "noise_bounded"): None},
        outcomes={(case, "dual-neural-network", "noise_bounded"): "timed_out"},
    )
    [row] = literature.noise_table(res, [case]).rows
    assert "timed_out 1" in row and "did not finish" in row[-1]


def test_the_noise_table_renders_on_a_tiny_run(tmp_path):
    out = tmp_path / "run"
    cmd = [
        sys.executable, "-m", "bench", "run", "--suite", "literature",
        "--scenario", "lit_planar6_rmp", "--solver", "dual-neural-network",
        "--profile", "mid,noise_constant", "--mode", "closed_loop",
        "--out", str(out), "--quiet",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    w = FakeWriter(read_results(out))
    literature.section(w)
    [noise] = [b for b in w.blocks if isinstance(b, Table) and b.title.startswith("Noise")]
    assert [(r[0], r[1]) for r in noise.rows] == [
        ("dual-neural-network", "mid"),
        ("dual-neural-network", "noise_constant"),
    ]
    assert noise.rows[1][2] == "constant 0.001 (seed 0)"
    # a profile that ran closed loops only (the suite's noise runs beside replayed mid):
    # the headline figures draw none of its solvers rather than fail
    from bench.report import build, groups
    from bench.results import claims

    writer = build._Writer(
        read_results(out), tmp_path / "rep", groups.load_groups(), gif_stride=40,
        pose_every=16, animate=False, claims_file=claims.CLAIMS_FILE, wp=None, wp_source=None,
    )  # fmt: skip
    assert writer.headline_names("noise_constant") == []
