"""The collision judge (bench/judge): agreement with the model, swept motions, its bounds."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import scenarios
import solvers
from bench.results import storage
from bench.run import worker
from bench.results.judge import (
    DisagreementError,
    JudgeError,
    body_of,
    judge_frame,
    judge_motion,
    judge_trajectory,
    link_clearances,
    segment_point_distance,
    summarise,
)
from bench.report import findings
from bench.results.reader import Results
from bench.results.rows import run_row
from bench.plan.suites import Job
from scenarios.geometry import Circle, point_segment_distance
from scenarios.geometry import link_clearances as model_link_clearances
from scenarios.kinematics import PlanarArm

PAPER = ["case_i", "case_i_free", "case_ii", "case_ii_free"]


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[object, pd.DataFrame]]:
    out = {}
    for name in [*PAPER, "panda_line", "pa10_circle"]:
        sc = scenarios.load(name)
        out[name] = (sc, scenarios.simulate(sc, solvers.make("reference")))
    return out


@pytest.mark.parametrize("name", [*PAPER, "panda_line", "pa10_circle"])
def test_agrees_with_the_model_on_shipped_runs(runs, name):
    sc, traj = runs[name]
    j = judge_frame(traj.frame(), sc).check()
    s, model = j.summary(), traj.summary()
    assert s["agrees"] and s["disagreements"] == 0 and s["worst_difference"] <= 1e-9
    assert s["collision_steps"] == model["collisions"]
    assert s["least_clearance"] == pytest.approx(model["min_clearance"], abs=1e-9)
    # the motion between steps passes every stored configuration, so it can only be closer
    assert s["least_clearance_lower_bound"] <= s["least_clearance_swept"] <= s["least_clearance"]
    if np.isfinite(s["least_clearance"]):
        assert 0 < s["largest_spacing"] <= s["resolution"]
        assert s["samples"] > s["steps"]
    else:  # an obstacle-free twin: nothing to sample
        assert s["samples"] == 0


def test_trajectory_and_frame_judge_alike(runs):
    sc, traj = runs["case_ii"]
    a, b = judge_trajectory(traj).summary(), summarise(traj.frame(), sc)
    assert a == b


def test_frame_with_columns_of_other_arms(runs):
    """trajectories.parquet holds every arm's columns: other arms' are NaN for this one."""
    (sc, planar), (_, spatial) = runs["case_i"], runs["panda_line"]
    both = pd.concat([planar.frame(), spatial.frame()], ignore_index=True)
    mine = both[both["q_3"].isna()]
    assert summarise(mine, sc) == summarise(planar.frame(), sc)
    with pytest.raises(JudgeError, match="'q_3' holds values"):
        judge_frame(both, sc)


def _two_link(centre: tuple[float, float], radius: float) -> SimpleNamespace:
    return SimpleNamespace(
        name="hand_made", arm=PlanarArm((1.0, 1.0)), obstacles=(Circle(centre, radius),)
    )


def _frame_of(sc: SimpleNamespace, qs: np.ndarray) -> pd.DataFrame:
    """A closed loop's frame from its configurations, clearances by the model."""
    dqs = np.diff(qs, axis=0, append=qs[-1:])
    rows = []
    for k, (q, dq) in enumerate(zip(qs, dqs)):
        d = model_link_clearances(sc.arm.joint_positions(q), sc.obstacles)
        row = {"step": k, **{f"q_{i}": v for i, v in enumerate(q)}}
        row.update({f"dq_{i}": v for i, v in enumerate(dq)})
        row.update({f"clearance_{i}": v for i, v in enumerate(d)})
        rows.append(row)
    return pd.DataFrame(rows)


def test_passing_through_an_obstacle_between_steps_is_caught():
    """Link 2 swings from -0.2 to +0.2 rad across a 1 cm circle on the x axis: both stored
    configurations are clear by about 0.29 m, so a per-step count sees no collision."""
    sc = _two_link((1.5, 0.0), 0.01)
    frame = _frame_of(sc, np.array([[-0.2, 0.0], [0.2, 0.0]]))
    clear = frame[["clearance_0", "clearance_1"]].to_numpy()
    assert (clear > 0.25).all()  # the per-step check: clear at both steps
    j = judge_frame(frame, sc).check()
    assert not j.collides_at_step.any()
    assert j.collides_between.tolist() == [True, False]
    assert j.hidden.tolist() == [True, False]
    s = j.summary()
    assert s["collision_steps"] == 0 and s["collision_intervals_between_steps"] == 1
    # the link's line passes through the centre: the clearance there is -radius
    assert s["least_clearance_swept"] == pytest.approx(-0.01, abs=1e-4)


def test_a_touch_within_the_resolution_is_possible_not_certain():
    """The swinging link's tip misses the circle by 1 um: no sample penetrates, but the
    lower bound cannot rule a touch out."""
    sc = _two_link((2.0 + 0.01 + 1e-6, 0.0), 0.01)  # beyond the tip by 1 um at q = 0
    frame = _frame_of(sc, np.array([[-0.2031, 0.0], [0.1993, 0.0]]))  # no sample at 0
    assert (frame[["clearance_0", "clearance_1"]].to_numpy() > 0.01).all()
    j = judge_frame(frame, sc).check()
    assert not j.collides_between.any()
    assert j.possibly_collides.tolist() == [True, False]
    s = j.summary()
    assert s["collision_intervals_possible"] == 1 and s["collision_intervals_certain"] == 0
    assert 0 <= s["least_clearance_swept"] < s["resolution"]
    assert -s["resolution"] / 2 <= s["least_clearance_lower_bound"] < 0


def test_tampered_clearance_is_flagged(runs):
    sc, traj = runs["case_i"]
    frame = traj.frame()
    frame.loc[100, "clearance_1"] += 1e-6
    frame.loc[200, "clearance_2"] = np.nan
    j = judge_frame(frame, sc)
    s = j.summary()
    assert not s["agrees"] and s["disagreements"] == 2 and s["worst_difference"] == np.inf
    assert np.flatnonzero(j.disagrees).tolist() == [100, 200]
    assert j.frame()["disagrees"].sum() == 2
    with pytest.raises(DisagreementError, match="2 step.*step 100, link 1"):
        j.check()


def test_tampered_clearance_within_the_tolerance_passes(runs):
    sc, traj = runs["case_i"]
    frame = traj.frame()
    frame.loc[100, "clearance_1"] += 1e-10
    assert summarise(frame, sc)["agrees"]


def test_unreadable_frames_are_refused(runs):
    sc, traj = runs["case_i"]
    frame = traj.frame()
    with pytest.raises(JudgeError, match="case_i: no column 'dq_2'"):
        judge_frame(frame.drop(columns="dq_2"), sc)
    with pytest.raises(JudgeError, match="'q_1' is nan at row 5"):
        judge_frame(frame.assign(q_1=frame["q_1"].where(frame["step"] != 5)), sc)
    twice = pd.concat([frame, frame.assign(step=frame["step"] + 320)], ignore_index=True)
    with pytest.raises(JudgeError, match="row 320's q is not row 319's q \\+ dq"):
        judge_frame(twice, sc)
    with pytest.raises(JudgeError, match="resolution 0 m must be > 0"):
        judge_frame(frame, sc, resolution=0)


def _dense_min(arm: PlanarArm, obstacles: tuple, q: np.ndarray, dq: np.ndarray) -> float:
    """The model's clearance on a fine grid of the motion q + s dq (brute force: the arm's
    own kinematics, the model's point-segment distance)."""
    pts = np.stack([arm.joint_positions(q + s * dq) for s in np.linspace(0.0, 1.0, 2001)])
    centres = np.array([o.centre for o in obstacles])[None, None]  # (1, 1, K, 2)
    radii = np.array([o.radius for o in obstacles])
    a, b = pts[:, :-1, None, :], pts[:, 1:, None, :]  # (S, n, 1, 2)
    return float((point_segment_distance(centres, a, b) - radii).min())


coord = st.floats(-2.0, 2.0)


@settings(max_examples=100, deadline=None)
@given(
    a=st.tuples(coord, coord, coord),
    b=st.tuples(coord, coord, coord),
    c=st.tuples(coord, coord, coord),
    planar=st.booleans(),
)
def test_segment_distance_matches_dense_sampling(a, b, c, planar):
    """The least distance over 10001 points of the segment is above the judged distance
    by at most half their spacing (and never below it)."""
    d = 2 if planar else 3
    a_, b_, c_ = (np.array(v[:d]) for v in (a, b, c))
    judged = float(segment_point_distance(a_, b_, c_))
    t = np.linspace(0.0, 1.0, 10001)[:, None]
    brute = float(np.linalg.norm(a_ + t * (b_ - a_) - c_, axis=1).min())
    spacing = float(np.linalg.norm(b_ - a_)) / 10000
    assert judged - 1e-12 <= brute <= judged + spacing / 2 + 1e-12


@settings(max_examples=40, deadline=None)
@given(
    lengths=st.lists(st.floats(0.2, 1.0), min_size=2, max_size=3),
    absolute=st.booleans(),
    q=st.lists(st.floats(-np.pi, np.pi), min_size=3, max_size=3),
    dq=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    centre=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    radius=st.floats(0.01, 0.3),
)
def test_swept_bound_holds_against_dense_sampling(lengths, absolute, q, dq, centre, radius):
    """With a coarse resolution (1 cm) the bound is stressed: the lower bound never
    exceeds the densely sampled least clearance, the samples' least is above it by at most
    half the spacing, and the two differ by at most the spacing."""
    n = len(lengths)
    arm = PlanarArm(tuple(lengths), absolute=absolute)
    sc = SimpleNamespace(name="random", arm=arm, obstacles=(Circle(centre, radius),))
    q_, dq_ = np.array(q[:n]), np.array(dq[:n])
    model = model_link_clearances(arm.joint_positions(q_), sc.obstacles)[None, :]
    j = judge_motion(body_of(sc), q_[None], dq_[None], model, resolution=1e-2).check()
    dense = _dense_min(arm, sc.obstacles, q_, dq_)
    spacing = float(j.spacing.max())
    lower, sampled = float(j.swept_lower.min()), float(j.swept_min.min())
    assert spacing <= 1e-2
    assert lower <= dense + 1e-12
    assert sampled <= dense + spacing / 2 + 1e-9
    assert sampled - lower <= spacing + 1e-12


@pytest.mark.parametrize("name", ["panda_line", "pa10_circle"])
def test_spatial_rates_bound_every_capsule_end_speed(name):
    """The bound the spatial sweep rests on: over a small joint motion h dq, no capsule
    end moves farther than h * (rates @ |dq|) (random configurations and directions)."""
    sc = scenarios.load(name)
    body = body_of(sc)
    rng = np.random.default_rng(7)
    h = 1e-4
    for _ in range(50):
        q = sc.q0 + rng.uniform(-1.0, 1.0, body.n)
        dq = rng.normal(size=body.n)
        ends0, ends1 = body.model_ends(q), body.model_ends(q + h * dq)
        moved = np.linalg.norm(ends1 - ends0, axis=-1).max(axis=1)  # (L,)
        assert (moved <= h * (body.rates @ np.abs(dq)) * (1 + 1e-6)).all()


def test_spatial_bound_holds_against_dense_sampling(runs):
    """On the spatial run's closest motion, judged coarsely (5 mm), the lower bound stays
    below the clearance of a dense sampling by the robot's own kinematics."""
    sc, traj = runs["panda_line"]
    j = judge_trajectory(traj, resolution=5e-3)
    k = int(np.argmin(j.swept_lower.min(axis=1)))
    q, dq = traj.steps[k].q, traj.steps[k].dq
    body = body_of(sc)
    dense = min(
        float(
            link_clearances(
                body.model_ends(q + s * dq), body.link_radius, body.centres, body.radii
            ).min()
        )
        for s in np.linspace(0.0, 1.0, 2001)
    )
    assert j.swept_lower[k].min() <= dense + 1e-12
    assert j.swept_min[k].min() <= dense + j.spacing[k].max() / 2 + 1e-9


# ------------------------------------------------------------------ in the runs table


def test_a_closed_loop_job_stores_the_judges_figures():
    sc = scenarios.load("case_i")
    ref = scenarios.simulate(sc, solvers.make("reference"))
    seq = worker.QPSequence(qps=list(ref.qps), ref=list(ref.solutions))
    res = worker.run_closed_loop(
        Job("case_i", "closed_loop", "mid", "reference"),
        scenarios,
        sc,
        seq,
        worker.JobSettings(warmup_steps=1),
    )
    r = res.runs.iloc[0]
    assert r["collisions"] == r["model_collisions"] == 0
    assert r["judge_disagreements"] == 0 and r["possible_collisions"] == 0
    # the motion between steps comes closer than any stored step (2.4 against 2.9 mm)
    assert 0 < r["min_clearance_swept"] < r["min_clearance"]
    assert storage.to_table("runs", res.runs).num_rows == 1  # the fixed schema holds


def test_the_runs_row_counts_the_judges_collisions_and_says_when_it_did_not_judge():
    summary = {
        "steps": 2,
        "max_path_error": 0.0,
        "rms_path_error": 0.0,
        "min_clearance": 0.29,
        "min_clearance_per_link": [0.29, 0.3],
        "collisions": 0,
        "fallbacks": 1,
        "fallback_kinds": {"least_violation": 1},
    }
    judged = {
        "collisions": 1,
        "possible_collisions": 0,
        "min_clearance_swept": -0.01,
        "judge_disagreements": 0,
    }
    row = run_row(summary, "s", "a", "mid", "closed_loop", judged=judged).iloc[0]
    assert (row["collisions"], row["model_collisions"]) == (1, 0)
    assert row["fallback_kinds"] == "least_violation 1"
    blind = run_row(summary, "s", "a", "mid", "closed_loop").iloc[0]
    assert blind["collisions"] == 0 and pd.isna(blind["judge_disagreements"])
    assert pd.isna(blind["min_clearance_swept"])


def test_the_report_calls_a_disagreement_a_failed_check():
    def runs(disagree):
        return pd.DataFrame(
            {
                "scenario": ["s", "s"],
                "solver": ["a", "b"],
                "profile": ["mid", "mid"],
                "mode": ["closed_loop"] * 2,
                "collisions": [0, 2],
                "fallbacks": [0, 0],
                "possible_collisions": pd.array([0, 1], dtype="Int64"),
                "judge_disagreements": pd.array([disagree, 0], dtype="Int64"),
            }
        )

    def results(runs: pd.DataFrame) -> Results:
        empty = pd.DataFrame(columns=["mode", "profile"])
        return Results(Path("."), {}, empty, empty, empty, runs)

    ok = findings.closed_loop(results(runs(0)), "mid", "x")
    assert ok is not None and "FAILED CHECK" not in ok.text
    assert "judged independently" in ok.text and "b 1" in ok.text  # b's possible one
    bad = findings.closed_loop(results(runs(3)), "mid", "x")
    assert bad is not None and "FAILED CHECK" in bad.text and "a 3" in bad.text
    old = runs(0).drop(columns=["possible_collisions", "judge_disagreements"])
    blind = findings.closed_loop(results(old), "mid", "x")
    assert blind is not None and "not judged" in blind.text
