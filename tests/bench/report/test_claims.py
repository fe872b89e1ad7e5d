"""bench.results.claims: each kind of check on hand-made trajectory frames with known answers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from bench.results import claims
from bench.results.claims import Claim


def frame(
    n: int = 100,
    dt: float = 0.1,
    danger: dict[int, tuple[float, float]] | None = None,
    redundant: list[tuple[float, float, int]] | None = None,
    dq: dict[int, float] | None = None,
    clearance: dict[int, float] | None = None,
    path_error: float = 1e-5,
) -> pd.DataFrame:
    """3 joints, 3 links; ``danger`` link -> [t0, t1) in danger; ``redundant`` (t0, t1, joint0)
    intervals; ``dq`` constant increments per joint (rad per step); clearance per link (m)."""
    t = np.arange(n) * dt
    d: dict[str, object] = {"step": np.arange(n), "t": t, "path_error": np.full(n, path_error)}
    for i in range(3):
        d[f"dq_{i}"] = np.full(n, (dq or {}).get(i, 0.0))
        d[f"clearance_{i}"] = np.full(n, (clearance or {}).get(i, 0.5))
        lo, hi = (danger or {}).get(i, (math.inf, math.inf))
        d[f"danger_{i}"] = (t >= lo) & (t < hi)
    rj = np.full(n, -1)
    for t0, t1, j in redundant or []:
        rj[(t >= t0) & (t < t1)] = j
    d["redundant_joint"] = rj
    return pd.DataFrame(d)


def claim(kind: str, **params) -> Claim:
    return Claim("x.1", "case", "text", kind, params)


def test_danger_phase_needs_the_exact_set_first_inside_the_window():
    tr = frame(danger={1: (5.0, 9.0), 2: (3.0, 7.0), 0: (7.0, 9.0)})
    # {L3} from 3, {L2, L3} from 5, {L1, L2} from 7
    v = claims.evaluate(claim("danger_phase", links=[1, 2], window_s=[6.5, 7.5]), tr)
    assert v.match is True and "first at 7.00 s" in v.measured
    v = claims.evaluate(claim("danger_phase", links=[1, 3], window_s=[6.5, 7.5]), tr)
    assert v.match is False and "never exactly {L1, L3}" in v.measured
    # {L2, L3} first at 5 s: a window after its start does not hold it
    v = claims.evaluate(claim("danger_phase", links=[2, 3], window_s=[5.5, 9.0]), tr)
    assert v.match is False
    # too few steps inside the window
    v = claims.evaluate(claim("danger_phase", links=[2, 3], window_s=[4.8, 5.2], min_steps=5), tr)
    assert v.match is False and "on 2 steps" in v.measured


def test_most_dangerous_and_no_collision():
    tr = frame(clearance={0: 0.2, 1: 0.03, 2: 0.01})
    assert claims.evaluate(claim("most_dangerous", link=3), tr).match is True
    assert claims.evaluate(claim("most_dangerous", link=2), tr).match is False
    assert claims.evaluate(claim("no_collision"), tr).match is True
    hit = frame(clearance={0: 0.2, 1: -0.002, 2: 0.01})
    v = claims.evaluate(claim("no_collision"), hit)
    assert v.match is False and "100 steps in collision" in v.measured
    assert claims.evaluate(claim("no_collision", link=3), hit).match is True
    free = frame(clearance={0: math.inf, 1: math.inf, 2: math.inf})
    assert claims.evaluate(claim("no_collision"), free).match is None


def test_avoiding_joint_counts_only_steps_with_exactly_the_named_links_in_danger():
    tr = frame(danger={2: (2.0, 8.0)}, redundant=[(0.0, 2.0, 0), (2.0, 6.0, 1), (6.0, 8.0, 0)])
    c = claim("avoiding_joint", joint=2, links=[3], window_s=[0.0, 8.0])
    assert claims.evaluate(c, tr).match is True
    c = claim("avoiding_joint", joint=1, links=[3], window_s=[6.0, -1])
    assert claims.evaluate(c, tr).match is True
    v = claims.evaluate(claim("avoiding_joint", joint=1, links=[3], window_s=[8.5, -1]), tr)
    assert v.match is False and "on 0 steps" in v.measured


def test_a_hollow_pass_now_fails():
    # only L3 is ever in danger, and joint 2 acts then: the old check (any link in danger)
    # passed "joint 2 moves L2 and L3 away"; the stricter one needs exactly {L2, L3}
    tr = frame(danger={2: (2.0, 8.0)}, redundant=[(2.0, 8.0, 1)], dq={1: 0.002})
    free = frame(dq={1: 0.001})
    v = claims.evaluate(claim("avoiding_joint", joint=2, links=[2, 3], window_s=[0.0, 13.0]), tr)
    assert v.match is False and "exactly {L2, L3} in danger on 0 steps" in v.measured
    assert "{L3} 60" in v.measured
    c = claim("velocity_change", joint=2, sign="+", links=[2, 3], window_s=[0.0, 13.0])
    assert claims.evaluate(c, tr, free).match is False
    # with L2 in danger too for long enough, both pass
    both = frame(danger={1: (4.0, 8.0), 2: (2.0, 8.0)}, redundant=[(2.0, 8.0, 1)], dq={1: 0.002})
    c2 = claim("avoiding_joint", joint=2, links=[2, 3], window_s=[0.0, 13.0], min_steps=5)
    assert claims.evaluate(c2, both).match is True
    assert claims.evaluate(c, both, free).match is True
    # ... but not with min_steps above the 40 steps of {L2, L3}
    c3 = claim("avoiding_joint", joint=2, links=[2, 3], window_s=[0.0, 13.0], min_steps=41)
    assert claims.evaluate(c3, both).match is False


def test_velocity_change_against_the_free_twin():
    tr = frame(danger={1: (2.0, 5.0)}, dq={1: 0.002})
    free = frame(dq={1: 0.001})
    c = claim("velocity_change", joint=2, sign="+", links=[2], window_s=[0.0, -1])
    v = claims.evaluate(c, tr, free)
    # (0.002 - 0.001) rad per 0.1 s step = 0.01 rad/s
    assert v.match is True and f"{math.degrees(0.01):+.3f} deg/s" in v.measured
    c_minus = claim("velocity_change", joint=2, sign="-", links=[2], window_s=[0.0, -1])
    assert claims.evaluate(c_minus, tr, free).match is False
    assert claims.evaluate(c, tr, None).match is None


def test_tracking_and_missing_scenario():
    assert (
        claims.evaluate(claim("tracking", max_error_mm=1.0), frame(path_error=0.5e-3)).match is True
    )
    assert (
        claims.evaluate(claim("tracking", max_error_mm=1.0), frame(path_error=2e-3)).match is False
    )
    assert claims.evaluate(claim("tracking", max_error_mm=1.0), None).match is None


def test_the_shipped_claims_load_and_name_known_kinds():
    cl = claims.load_claims()
    assert len({c.id for c in cl}) == len(cl) > 0
    assert {c.kind for c in cl} <= set(claims.KINDS)


def test_bad_claim_file_names_the_entry(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('[[claim]]\nid = "a"\nscenario = "s"\ntext = "t"\nkind = "telepathy"\n')
    with pytest.raises(ValueError, match=r"claim\[0\] \(a\): kind 'telepathy'"):
        claims.load_claims(p)
    p.write_text('[[claim]]\nid = "a"\ntext = "t"\nkind = "tracking"\n')
    with pytest.raises(ValueError, match="lacks 'scenario'"):
        claims.load_claims(p)
    head = '[[claim]]\nid = "a"\nscenario = "s"\ntext = "t"\n'
    p.write_text(head + 'kind = "avoiding_joint"\njoint = 2\nwindow_s = [0, 13]\n')
    with pytest.raises(ValueError, match=r"claim\[0\] \(a\): kind 'avoiding_joint' needs 'links'"):
        claims.load_claims(p)
    p.write_text(head + 'kind = "tracking"\nmax_error_mm = 1\nabout_s = 8\n')
    with pytest.raises(ValueError, match="about_s = 8 is not a key of kind 'tracking'"):
        claims.load_claims(p)
    p.write_text(head + 'kind = "danger_phase"\nlinks = [2]\nwindow_s = [9, 7]\n')
    with pytest.raises(ValueError, match=r"window_s = \[9, 7\]"):
        claims.load_claims(p)
    p.write_text("[defaults]\ntol_s = 1\n" + head + 'kind = "no_collision"\n')
    with pytest.raises(ValueError, match="defaults.tol_s = 1"):
        claims.load_claims(p)
