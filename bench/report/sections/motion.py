"""Motion quality: how smoothly each solver's answers moved the arm.

Per stored trajectory (each solver's own closed loop, and the reference-driven run):

- the largest change of a joint velocity between two steps (rad/s as stored; deg/s in
  the report) and the joint acceleration it means (that change over the control step
  ``dt``), against the arm's acceleration limit ``limits.a_max`` where the scenario has
  one;
- the largest joint velocity against ``limits.v_max``;
- the switches of the redundant joint (the planar fuzzy weighting's choice, the
  trajectory's ``redundant_joint`` column): steps whose chosen joint differs from the
  previous step's, both steps having chosen one (-1: none chosen, no link in danger).

A spike (one joint reversing within a step as a link reaches the margin) or a
redundant joint flipping step after step passes the accuracy checks unseen; these
numbers show it. A run is *flagged* when its acceleration or velocity exceeds the limit
(beyond ``SLACK``, the rounding of the stored values).
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from bench.results.reader import Results

from ...errors import ReportError
from ..document import Details, Heading, Table
from ..formats import NA
from ..writer import Writer

#: relative excess over a limit that still counts as within it (stored rounding)
SLACK = 1e-6
ANCHOR = "motion-quality"
#: share of a limit from which a run is said to reach it (not flagged: the QP's bounds
#: allow it)
AT_LIMIT = 0.99
KEYS = ["scenario", "solver", "profile", "mode"]
#: the columns of ``quality``
COLUMNS = [
    *KEYS,
    "steps",
    "max_dv",
    "dv_joint",
    "max_acc",
    "acc_ratio",
    "max_v",
    "v_ratio",
    "switches",
    "flagged",
]


def _joint_columns(fr: pd.DataFrame, prefix: str) -> list[str]:
    """``prefix_<i>`` columns holding values, by joint index (the trajectories table holds
    every scenario's columns, empty for joints a scenario lacks)."""
    cols = [c for c in map(str, fr.columns) if re.fullmatch(rf"{prefix}_\d+", c)]
    cols = [c for c in cols if fr[c].notna().any()]
    return sorted(cols, key=lambda c: int(c.rsplit("_", 1)[1]))


def switches(chosen: np.ndarray) -> int:
    """Steps whose redundant joint differs from the previous step's, both chosen (>= 0)."""
    c = np.asarray(chosen, dtype=float)
    prev, cur = c[:-1], c[1:]
    return int(np.sum((prev >= 0) & (cur >= 0) & (prev != cur)))


def _ratio(peak: np.ndarray, limit: np.ndarray | None) -> float:
    """max over joints of peak / limit; NaN without a finite positive limit."""
    if limit is None:
        return float("nan")
    lim = np.asarray(limit, dtype=float)
    if lim.shape != peak.shape or not np.all(np.isfinite(lim) & (lim > 0)):
        return float("nan")
    return float(np.max(peak / lim))


def one(fr: pd.DataFrame, dt: float, v_max: np.ndarray | None, a_max: np.ndarray | None) -> dict:
    """The motion-quality numbers of one trajectory (rows sorted by step; SI units)."""
    dq = fr[_joint_columns(fr, "dq")].to_numpy(dtype=float)
    qdot = dq / dt  # rad/s: dq_<i> is rad per step
    dv = np.abs(np.diff(qdot, axis=0)) if len(qdot) > 1 else np.zeros((0, qdot.shape[1]))
    peak_dv = dv.max(axis=0) if len(dv) else np.zeros(qdot.shape[1])
    peak_v = np.abs(qdot).max(axis=0) if len(qdot) else np.zeros(qdot.shape[1])
    acc_ratio = _ratio(peak_dv / dt, a_max)
    v_ratio = _ratio(peak_v, v_max)
    red = fr["redundant_joint"] if "redundant_joint" in fr else None
    n_sw = switches(red.to_numpy(dtype=float)) if red is not None and red.notna().any() else None
    over = [r for r in (acc_ratio, v_ratio) if np.isfinite(r)]
    return {
        "steps": len(fr),
        "max_dv": float(peak_dv.max()) if peak_dv.size else 0.0,
        "dv_joint": int(np.argmax(peak_dv)) + 1 if peak_dv.size else 0,
        "max_acc": float(peak_dv.max() / dt) if peak_dv.size else 0.0,
        "acc_ratio": acc_ratio,
        "max_v": float(peak_v.max()) if peak_v.size else 0.0,
        "v_ratio": v_ratio,
        "switches": n_sw,
        "flagged": any(r > 1.0 + SLACK for r in over),
    }


def quality(res: Results) -> pd.DataFrame:
    """``COLUMNS`` for every stored trajectory of ``res`` (rad/s, rad/s^2; ``dv_joint``
    numbered from 1 as in the paper; ``switches`` None where no redundant joint is
    recorded; ratios NaN where the scenario gives no limit); a scenario whose file the
    folder lacks (so no step length) is left out."""
    t = res.trajectories
    if t.empty:
        return pd.DataFrame(columns=COLUMNS)
    rows = []
    for key, fr in t.groupby(KEYS, sort=True, observed=True):
        try:
            sc = res.scenario(str(key[0]))
        except ReportError:  # no file to read its step and limits from: not judged
            continue
        lim = getattr(sc, "limits", None)
        fr = fr.sort_values("step")
        rows.append(
            dict(
                zip(KEYS, map(str, key)),
                **one(
                    fr,
                    float(sc.control.dt),
                    getattr(lim, "v_max", None),
                    getattr(lim, "a_max", None),
                ),
            )
        )
    return pd.DataFrame(rows, columns=COLUMNS)


def _pct(x: float) -> str:
    return f"{x:.0%}" if np.isfinite(x) else NA


def table(res: Results, q: pd.DataFrame | None = None) -> Table | None:
    """One row per trajectory: largest velocity change and acceleration (deg/s, deg/s^2)
    with the joint, the share of the limits reached, the redundant joint's switches."""
    q = quality(res) if q is None else q
    if q.empty:
        return None
    q = q.sort_values(["flagged", "acc_ratio", "max_acc"], ascending=False, na_position="last")
    deg = np.degrees
    return Table(
        f"Motion quality: {len(q)} runs, {int(q['flagged'].sum())} over a velocity or "
        "acceleration limit",
        [
            "scenario",
            "solver",
            "profile",
            "mode",
            "max dv/step (deg/s)",
            "joint",
            "max accel (deg/s^2)",
            "of a_max",
            "max |v| of v_max",
            "redundant switches",
            "flag",
        ],
        [
            [
                r.scenario,
                r.solver,
                r.profile,
                r.mode,
                f"{deg(r.max_dv):.1f}",
                str(r.dv_joint),
                f"{deg(r.max_acc):.0f}",
                _pct(r.acc_ratio),
                _pct(r.v_ratio),
                NA if r.switches is None or pd.isna(r.switches) else str(int(r.switches)),
                "over limit" if r.flagged else "",
            ]
            for r in q.itertuples()
        ],
        ["l", "l", "l", "l", "r", "r", "r", "r", "r", "r", "l"],
        "Per run (replay: the reference-driven run every replay solves; closed_loop: the "
        "solver's own answers drive the arm): the largest change of one joint's velocity "
        "between two steps, that joint (from 1), the acceleration it means (change / dt) "
        "and its share of the arm's acceleration limit, the largest joint speed's share "
        "of the velocity limit, and how often the redundant joint the fuzzy rules chose "
        "switched to another (n/a: not recorded).",
        anchor=ANCHOR,
    )


def finding_text(res: Results, q: pd.DataFrame | None = None) -> tuple[str, dict] | None:
    """The findings line (its text and the values behind it; None without a trajectory):
    the largest acceleration of any run with its share of the limit, the runs over a
    limit, the most switches of the redundant joint."""
    q = quality(res) if q is None else q
    if q.empty:
        return None
    top = q.sort_values(["max_acc", "scenario", "solver"], ascending=[False, True, True]).iloc[0]
    flagged = q[q["flagged"]]
    sw = q[q["switches"].notna()]
    ratios = q[["acc_ratio", "v_ratio"]].astype(float).max(axis=1)
    at_limit = (ratios >= AT_LIMIT) & ~q["flagged"]
    text = (
        f"Motion quality ({len(q)} runs): largest joint acceleration "
        f"{np.degrees(top.max_acc):.0f} deg/s^2 ({top.solver} on {top.scenario}, {top['mode']}, "
        f"joint {top.dv_joint}"
        + (f", {_pct(top.acc_ratio)} of its limit" if np.isfinite(top.acc_ratio) else "")
        + f"); {len(flagged)} run(s) over a velocity or acceleration limit, "
        f"{int(at_limit.sum())} at {AT_LIMIT:.0%} of one or more"
        + (
            ": "
            + ", ".join(
                f"{r.solver} on {r.scenario} ({r.mode})" for r in flagged.head(4).itertuples()
            )
            if len(flagged)
            else ""
        )
    )
    values: dict = {
        "max_acc": float(top.max_acc),
        "solver": str(top.solver),
        "scenario": str(top.scenario),
        "flagged": sorted(
            f"{r.scenario}/{r.solver}/{r.profile}/{r.mode}" for r in flagged.itertuples()
        ),
    }
    if len(sw):
        most = sw.sort_values(
            ["switches", "scenario", "solver"], ascending=[False, True, True]
        ).iloc[0]
        text += (
            f"; the redundant joint switched up to {int(most.switches)} times "
            f"({most.solver} on {most.scenario}, {most['mode']})"
        )
        values["max_switches"] = int(most.switches)
    return text + ".", values


def section(w: Writer) -> None:
    """Each run's largest velocity change and acceleration against the arm's limits,
    and the redundant joint's switches (``table``); nothing without closed loops."""
    t = table(w.res)
    if t is not None:
        w.add(Heading(2, "Motion quality"), Details(t.title, [t]))
