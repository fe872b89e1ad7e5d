"""Judging a closed loop's safety: at every stored step and over every motion between steps.

The controller applies ``q_{k+1} = q_k + dq_k``: between two control steps the arm moves
on the straight line ``q(s) = q_k + s dq_k``, s in [0, 1], in joint space. The judge
samples that motion at ``N_k + 1`` evenly spaced s (both ends included) and bounds what
the samples can miss:

- A point of link l moves, per unit s, at most ``B_kl = sum_j |dq_kj| rates_lj``
  (``bench.results.judge.bodies``: rates_lj bounds the distance from joint j to any point of link l
  that joint j moves; planar: the chain's length from joint j to link l's far end;
  spatial: a sum of the robot's constant frame-to-frame distances). Between two samples
  it moves at most ``D_kl = B_kl / N_k``.
- A link's clearance changes no faster than its points move (the distance to a fixed
  centre is 1-Lipschitz in the points), so between samples c_i and c_{i+1} the clearance
  is at least ``(c_i + c_{i+1} - D_kl) / 2``, which is at least ``min(c_i, c_{i+1}) - D_kl / 2``.
- ``N_k = ceil(max_l B_kl / resolution)`` (at least 1, at most ``max_samples``) keeps
  ``D_kl <= resolution`` (default 0.1 mm): the least sampled clearance of a motion is
  above the true least clearance by at most resolution / 2, and the reported lower bound
  is below it by at most as much. Where ``max_samples`` caps N_k the achieved D_kl is
  reported as it is (``spacing``), larger than the resolution.

A motion collides *certainly* when a sample's clearance is < 0, and *possibly* when every
sample is clear but the lower bound dips below 0 (a touch within the resolution cannot be
ruled out). A stored configuration collides when its judged clearance is < 0.

The judged clearance at each stored configuration is compared with the model's own
(the ``clearance_<l>`` columns): both models are exact (segment-circle for planar links,
capsule-sphere in 3-D; scenarios/spatial/distances.py documents no approximation), so a
difference above ``tolerance`` (1e-9 m) is a disagreement, flagged in the result and
raised by ``Judgement.check``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from scenarios import Scenario, Trajectory
from scenarios.spatial import SpatialScenario

from bench.errors import BenchError
from bench.results.judge.bodies import Body, body_of
from bench.results.judge.distances import link_clearances

RESOLUTION_M = 1e-4  # largest motion of any arm point between two samples (m)
TOLERANCE_M = 1e-9  # largest accepted |judged - model| clearance (m)
MAX_SAMPLES = 20_000  # samples of one motion at most (memory; spacing reported if capped)
CHUNK_SAMPLES = 20_000  # configurations evaluated in one vectorised call
KINEMATICS_TOLERANCE_M = 1e-9  # vectorised vs the arm's own kinematics at stored steps
CHAIN_TOLERANCE_RAD = 1e-9  # q_{k+1} vs q_k + dq_k in a stored closed loop


class JudgeError(BenchError, ValueError):
    """A trajectory the judge cannot read (missing column, not one closed loop in order)."""


class DisagreementError(BenchError):
    """The judge's clearance differs from the model's beyond the tolerance."""


@dataclass(frozen=True, eq=False)
class Judgement:
    """A judged closed loop (m); T steps, L links, arrays (T, L) unless stated.

    Motion k is the one from step k's configuration to the next (the last ends at the
    run's final configuration).

    Attributes
    ----------
    name : str
        The scenario's name.
    steps : ndarray of int, shape (T,)
    clearance : judged clearance at each stored configuration.
    model : the model's own clearance there (the ``clearance_<l>`` columns).
    swept_min : least sampled clearance over motion k (ends included).
    swept_lower : guaranteed lower bound of the clearance over motion k.
    end_clearance : clearance at the end of motion k (the next configuration).
    spacing : bound D_kl on any point's motion between two samples of motion k.
    samples : ndarray of int, shape (T,)
        N_k (motion k is sampled at N_k + 1 points; 0 without obstacles).
    resolution, tolerance : float
        The requested spacing bound and the accepted difference (m).
    """

    name: str
    steps: np.ndarray
    clearance: np.ndarray
    model: np.ndarray
    swept_min: np.ndarray
    swept_lower: np.ndarray
    end_clearance: np.ndarray
    spacing: np.ndarray
    samples: np.ndarray
    resolution: float
    tolerance: float

    @property
    def difference(self) -> np.ndarray:
        """|judged - model| (T, L), 0 where both are the same infinity, inf for NaN."""
        with np.errstate(invalid="ignore"):
            d = np.where(self.clearance == self.model, 0.0, np.abs(self.clearance - self.model))
        return np.where(np.isnan(d), np.inf, d)

    @property
    def disagrees(self) -> np.ndarray:
        """(T,) bool: a link's judged clearance differs from the model's beyond tolerance."""
        return np.asarray((self.difference > self.tolerance).any(axis=1))

    @property
    def collides_at_step(self) -> np.ndarray:
        """(T,) bool: the stored configuration penetrates an obstacle."""
        return np.asarray((self.clearance < 0).any(axis=1))

    @property
    def collides_between(self) -> np.ndarray:
        """(T,) bool: a sample of motion k penetrates an obstacle (certain)."""
        return np.asarray((self.swept_min < 0).any(axis=1))

    @property
    def possibly_collides(self) -> np.ndarray:
        """(T,) bool: every sample of motion k is clear but its lower bound is < 0."""
        return np.asarray(~self.collides_between & (self.swept_lower < 0).any(axis=1))

    @property
    def hidden(self) -> np.ndarray:
        """(T,) bool: motion k collides certainly though both of its ends are clear."""
        clear_ends = (self.clearance >= 0).all(axis=1) & (self.end_clearance >= 0).all(axis=1)
        return np.asarray(self.collides_between & clear_ends)

    def summary(self) -> dict[str, Any]:
        """The run's figures for the report.

        Returns
        -------
        dict
            ``steps``; ``collision_steps`` (stored configurations with a judged clearance
            < 0); ``collision_intervals_certain`` / ``collision_intervals_possible``
            (motions between steps, as in the module docstring) and
            ``collision_intervals_between_steps`` (certain ones with both ends clear: what
            a per-step count misses); ``least_clearance`` (m, at stored configurations),
            ``least_clearance_swept`` (m, least sample of every motion) and
            ``least_clearance_lower_bound`` (m, guaranteed); ``resolution`` and
            ``largest_spacing`` (m, the bound achieved); ``samples`` (configurations
            judged between steps); ``disagreements`` (steps), ``worst_difference`` (m),
            ``tolerance`` (m) and ``agrees`` (no disagreement).
        """
        diff = self.difference
        return {
            "steps": int(self.steps.shape[0]),
            "collision_steps": int(self.collides_at_step.sum()),
            "collision_intervals_certain": int(self.collides_between.sum()),
            "collision_intervals_possible": int(self.possibly_collides.sum()),
            "collision_intervals_between_steps": int(self.hidden.sum()),
            "least_clearance": _least(self.clearance),
            "least_clearance_swept": _least(self.swept_min),
            "least_clearance_lower_bound": _least(self.swept_lower),
            "resolution": self.resolution,
            "largest_spacing": float(self.spacing.max()) if self.spacing.size else 0.0,
            "samples": int((self.samples + (self.samples > 0)).sum()),
            "disagreements": int(self.disagrees.sum()),
            "worst_difference": float(diff.max()) if diff.size else 0.0,
            "tolerance": self.tolerance,
            "agrees": not bool(self.disagrees.any()),
        }

    def frame(self) -> pd.DataFrame:
        """One row per step as a ``pandas.DataFrame`` (m; least over links)."""
        return pd.DataFrame(
            {
                "step": self.steps,
                "clearance": self.clearance.min(axis=1, initial=np.inf),
                "model_clearance": self.model.min(axis=1, initial=np.inf),
                "difference": self.difference.max(axis=1, initial=0.0),
                "swept_min": self.swept_min.min(axis=1, initial=np.inf),
                "swept_lower": self.swept_lower.min(axis=1, initial=np.inf),
                "spacing": self.spacing.max(axis=1, initial=0.0),
                "samples": self.samples,
                "collides_at_step": self.collides_at_step,
                "collides_between": self.collides_between,
                "possibly_collides": self.possibly_collides,
                "disagrees": self.disagrees,
            }
        )

    def check(self) -> Judgement:
        """Self, if the judge agrees with the model everywhere; else DisagreementError."""
        bad = np.flatnonzero(self.disagrees)
        if bad.size:
            k = int(bad[0])
            link = int(np.argmax(self.difference[k]))
            raise DisagreementError(
                f"{self.name}: judged clearance differs from the model's at {bad.size} "
                f"step(s); first at step {int(self.steps[k])}, link {link}: judged "
                f"{float(self.clearance[k, link])!r} m, model {float(self.model[k, link])!r} m "
                f"(tolerance {self.tolerance:g} m)"
            )
        return self


def _least(a: np.ndarray) -> float:
    return float(a.min()) if a.size else float("inf")


def judge_motion(
    body: Body,
    qs: np.ndarray,
    dqs: np.ndarray,
    model: np.ndarray,
    *,
    name: str = "",
    steps: np.ndarray | None = None,
    resolution: float = RESOLUTION_M,
    tolerance: float = TOLERANCE_M,
    max_samples: int = MAX_SAMPLES,
) -> Judgement:
    """Judge the motions ``qs[k] -> qs[k] + dqs[k]`` of ``body`` (module docstring).

    Parameters
    ----------
    body : Body
        The arm and obstacles (``bench.results.judge.bodies.body_of``).
    qs, dqs : ndarray, shape (T, n)
        Configurations at the steps and the increments applied (rad).
    model : ndarray, shape (T, L)
        The model's clearances at ``qs`` (m).
    name : str
        For messages.
    steps : ndarray of int, shape (T,), optional
        Step numbers (default 0..T-1).
    resolution, tolerance : float
        Spacing bound and accepted difference (m), > 0.
    max_samples : int
        Most samples N_k of one motion (>= 1).
    """
    if not (resolution > 0 and tolerance >= 0 and max_samples >= 1):
        raise JudgeError(
            f"judge {name}: resolution {resolution!r} m must be > 0, tolerance "
            f"{tolerance!r} m >= 0, max_samples {max_samples!r} >= 1"
        )
    T, L = qs.shape[0], body.links
    at_steps = np.stack([body.model_ends(q) for q in qs]) if T else np.zeros((0, L, 2, 2))
    _check_kinematics(body, qs, at_steps, name)
    clearance = link_clearances(at_steps, body.link_radius, body.centres, body.radii)
    if body.centres.shape[0] == 0 or T == 0:  # nothing to hit: every motion is clear
        inf = np.full((T, L), np.inf)
        zeros = np.zeros(T, dtype=int)
        swept = (inf, inf.copy(), inf.copy(), np.zeros((T, L)), zeros)
    else:
        swept = _sweep(body, qs, dqs, resolution, max_samples)
        # a motion starts at its stored configuration: its least clearance is at most the
        # one judged there (the vectorised kinematics may differ from it by rounding)
        swept = (np.minimum(swept[0], clearance), np.minimum(swept[1], clearance), *swept[2:])
    return Judgement(
        name,
        np.arange(T) if steps is None else np.asarray(steps),
        clearance,
        np.asarray(model, dtype=float),
        *swept,
        resolution,
        tolerance,
    )


def _check_kinematics(body: Body, qs: np.ndarray, at_steps: np.ndarray, name: str) -> None:
    """The vectorised kinematics must reproduce the arm's own at every stored step."""
    if qs.shape[0] == 0:
        return
    gap = np.abs(body.batch_ends(qs) - at_steps).max(axis=(1, 2, 3))
    k = int(np.argmax(gap))
    if gap[k] > KINEMATICS_TOLERANCE_M:
        raise JudgeError(
            f"judge {name}: its vectorised kinematics differs from the arm's by "
            f"{gap[k]:.3g} m at step index {k} (tolerance {KINEMATICS_TOLERANCE_M:g} m)"
        )


def _sweep(
    body: Body, qs: np.ndarray, dqs: np.ndarray, resolution: float, max_samples: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """swept_min, swept_lower, end_clearance, spacing, samples of every motion."""
    speed = np.abs(dqs) @ body.rates.T  # (T, L): B_kl, m per unit s
    samples = np.clip(np.ceil(speed.max(axis=1) / resolution), 1, max_samples).astype(int)
    spacing = speed / samples[:, None]
    T, L = speed.shape
    out_min, out_lower, out_end = (np.empty((T, L)) for _ in range(3))
    start = 0
    while start < T:
        stop = start + 1  # at least one motion a chunk, however many samples it has
        total = samples[start] + 1
        while stop < T and total + samples[stop] + 1 <= CHUNK_SAMPLES:
            total += samples[stop] + 1
            stop += 1
        part = slice(start, stop)
        out_min[part], out_lower[part], out_end[part] = _sweep_chunk(
            body, qs[part], dqs[part], samples[part], spacing[part]
        )
        start = stop
    return out_min, out_lower, out_end, spacing, samples


def _sweep_chunk(
    body: Body, qs: np.ndarray, dqs: np.ndarray, samples: np.ndarray, spacing: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The motions of one chunk sampled in one vectorised call."""
    counts = samples + 1
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    owner = np.repeat(np.arange(qs.shape[0]), counts)
    s = (np.arange(owner.shape[0]) - starts[owner]) / samples[owner]
    configs = qs[owner] + s[:, None] * dqs[owner]
    c = link_clearances(body.batch_ends(configs), body.link_radius, body.centres, body.radii)
    lo, hi = c[:-1], c[1:]
    pair = np.minimum((lo + hi - spacing[owner[:-1]]) / 2, np.minimum(lo, hi))
    pair[starts[1:] - 1] = np.inf  # the pair joining one motion's end to the next's start
    swept_min = np.minimum.reduceat(c, starts, axis=0)
    swept_lower = np.minimum.reduceat(pair, starts, axis=0)
    return swept_min, swept_lower, c[starts + samples]


def judge_frame(
    frame: pd.DataFrame,
    scenario: Scenario | SpatialScenario,
    *,
    resolution: float = RESOLUTION_M,
    tolerance: float = TOLERANCE_M,
    max_samples: int = MAX_SAMPLES,
) -> Judgement:
    """Judge one run's trajectory frame (one scenario, solver, profile and mode).

    Parameters
    ----------
    frame : pandas.DataFrame
        ``Trajectory.frame()`` columns (docs/RESULTS.md, trajectories): ``step``,
        ``q_<i>``, ``dq_<i>``, ``clearance_<l>``; columns of other arms (all NaN) may be
        present.
    scenario : Scenario or SpatialScenario
        The scenario the run is of.
    resolution, tolerance, max_samples
        As for ``judge_motion``.
    """
    body = body_of(scenario)
    name = scenario.name
    if "step" in frame.columns:
        frame = frame.sort_values("step", kind="stable")
    qs = _columns(frame, "q", body.n, name)
    dqs = _columns(frame, "dq", body.n, name)
    model = _columns(frame, "clearance", body.links, name, finite=False)
    _check_chain(qs, dqs, name)
    steps = frame["step"].to_numpy() if "step" in frame.columns else None
    return judge_motion(
        body,
        qs,
        dqs,
        model,
        name=name,
        steps=steps,
        resolution=resolution,
        tolerance=tolerance,
        max_samples=max_samples,
    )


def _columns(
    frame: pd.DataFrame, prefix: str, count: int, name: str, finite: bool = True
) -> np.ndarray:
    """``prefix_0 .. prefix_{count-1}`` as a (T, count) array; no values beyond count."""
    cols = [f"{prefix}_{i}" for i in range(count)]
    missing = [c for c in cols if c not in frame.columns]
    if missing:
        raise JudgeError(f"trajectory frame of {name}: no column {missing[0]!r}")
    extra = f"{prefix}_{count}"
    if extra in frame.columns and frame[extra].notna().any():
        raise JudgeError(
            f"trajectory frame of {name}: column {extra!r} holds values, but the "
            f"scenario's arm has {count} (a frame of another scenario?)"
        )
    values = frame[cols].to_numpy(dtype=float)
    if finite and not np.isfinite(values).all():
        row, col = np.argwhere(~np.isfinite(values))[0]
        raise JudgeError(
            f"trajectory frame of {name}: column {cols[col]!r} is {float(values[row, col])!r} "
            f"at row {int(row)}"
        )
    return values


def _check_chain(qs: np.ndarray, dqs: np.ndarray, name: str) -> None:
    """Stored steps must follow q_{k+1} = q_k + dq_k (one closed loop, in step order)."""
    if qs.shape[0] < 2:
        return
    gap = np.abs(qs[1:] - (qs[:-1] + dqs[:-1])).max(axis=1)
    k = int(np.argmax(gap))
    if gap[k] > CHAIN_TOLERANCE_RAD:
        raise JudgeError(
            f"trajectory frame of {name}: row {k + 1}'s q is not row {k}'s q + dq "
            f"(off by {gap[k]:.3g} rad): not one closed loop in step order"
        )


def judge_trajectory(
    traj: Trajectory,
    *,
    resolution: float = RESOLUTION_M,
    tolerance: float = TOLERANCE_M,
    max_samples: int = MAX_SAMPLES,
) -> Judgement:
    """Judge a ``scenarios.Trajectory`` straight from its step records (options as for
    ``judge_motion``)."""
    body = body_of(traj.scenario)
    T = len(traj.steps)
    qs = np.array([s.q for s in traj.steps], dtype=float).reshape(T, body.n)
    dqs = np.array([s.dq for s in traj.steps], dtype=float).reshape(T, body.n)
    model = np.array([s.clearance for s in traj.steps], dtype=float).reshape(T, body.links)
    steps = np.array([s.step for s in traj.steps], dtype=int)
    return judge_motion(
        body,
        qs,
        dqs,
        model,
        name=traj.scenario.name,
        steps=steps,
        resolution=resolution,
        tolerance=tolerance,
        max_samples=max_samples,
    )


def summarise(
    frame: pd.DataFrame,
    scenario: Scenario | SpatialScenario,
    *,
    resolution: float = RESOLUTION_M,
    tolerance: float = TOLERANCE_M,
    max_samples: int = MAX_SAMPLES,
) -> dict[str, Any]:
    """``judge_frame(frame, scenario).summary()``: the report's figures of one run."""
    return judge_frame(
        frame, scenario, resolution=resolution, tolerance=tolerance, max_samples=max_samples
    ).summary()


def closed_loop_figures(traj: Trajectory) -> dict[str, Any] | None:
    """The judged figures a closed-loop job stores in the runs table, or None when the
    run's scenario is neither a planar nor a spatial scenario (a test double): not judged.

    Returns
    -------
    dict
        ``collisions`` (motions k whose start configuration or any sample collides:
        the run's collision count), ``possible_collisions`` (motions whose samples are
        all clear but whose lower bound is < 0), ``min_clearance_swept`` (m, the least
        guaranteed clearance over every motion), ``judge_disagreements`` (steps where the
        model's own clearance differs from the judge's beyond ``TOLERANCE_M``).
    """
    if not isinstance(traj.scenario, (Scenario, SpatialScenario)) or not traj.steps:
        return None
    j = judge_trajectory(traj)
    return {
        "collisions": int((j.collides_at_step | j.collides_between).sum()),
        "possible_collisions": int(j.possibly_collides.sum()),
        "min_clearance_swept": _least(j.swept_lower),
        "judge_disagreements": int(j.disagrees.sum()),
    }
