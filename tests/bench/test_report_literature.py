"""bench.report.literature: the literature's claims as data (the shipped file parses, bad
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
from bench.results import read_results

REPO = Path(__file__).resolve().parents[2]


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
