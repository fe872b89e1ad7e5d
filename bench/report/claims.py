"""The paper's reported behaviour checked against simulated trajectories.

The claims are data (``bench/report/claims.toml``: one entry per sentence of the paper, with the
kind of check and its numbers); this module measures each kind on a trajectory frame
(``scenarios.Trajectory.frame()`` columns, SI units) and says whether it matches.
Links and joints are numbered from 1 in the claims and in every message, as in the paper.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

from ..errors import DataFileError

CLAIMS_FILE = Path(__file__).with_name("claims.toml")
KINDS = (
    "danger_onset",
    "danger_set",
    "most_dangerous",
    "no_collision",
    "avoiding_joint",
    "velocity_change",
    "tracking",
)


@dataclass(frozen=True)
class Claim:
    """One checkable sentence of the paper; ``params`` holds the kind's numbers."""

    id: str
    scenario: str
    text: str
    kind: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Verdict:
    """What was measured for ``claim``; ``match`` None when it cannot be judged (n/a)."""

    claim: Claim
    measured: str
    match: bool | None

    @property
    def match_text(self) -> str:
        return {True: "yes", False: "no", None: "n/a"}[self.match]


def load_claims(path: Path | str = CLAIMS_FILE) -> list[Claim]:
    """Read the claims file; DataFileError (a ValueError) naming the entry and key on bad input."""
    path = Path(path)
    data = tomllib.loads(path.read_text())
    out = []
    for i, entry in enumerate(data.get("claim", [])):
        for key in ("id", "scenario", "text", "kind"):
            if key not in entry:
                raise DataFileError(f"{path}: claim[{i}] lacks {key!r}")
        if entry["kind"] not in KINDS:
            raise DataFileError(
                f"{path}: claim[{i}] ({entry['id']}): kind {entry['kind']!r}; valid: "
                f"{', '.join(KINDS)}"
            )
        params = {k: v for k, v in entry.items() if k not in ("id", "scenario", "text", "kind")}
        out.append(Claim(entry["id"], entry["scenario"], entry["text"], entry["kind"], params))
    return out


# ------------------------------------------------------------------ helpers on a frame


def _n_links(traj: pd.DataFrame) -> int:
    return sum(1 for c in traj.columns if c.startswith("clearance_"))


def _dt(traj: pd.DataFrame) -> float:
    t = traj["t"].to_numpy()
    return float(t[1] - t[0]) if len(t) > 1 else 1.0


def _danger(traj: pd.DataFrame) -> np.ndarray:
    """(steps, links) bool."""
    return np.stack(
        [traj[f"danger_{li}"].to_numpy(dtype=bool) for li in range(_n_links(traj))], axis=1
    )


def _links_text(links: Any) -> str:
    links = sorted(links)
    return "{" + ", ".join(f"L{li + 1}" for li in links) + "}" if links else "{}"


def _window(traj: pd.DataFrame, window: list[float]) -> np.ndarray:
    t = traj["t"].to_numpy()
    start, end = float(window[0]), float(window[1])
    end = t[-1] + _dt(traj) if end < 0 else end
    return (t >= start) & (t < end)


def _window_text(traj: pd.DataFrame, window: list[float]) -> str:
    end = "end" if window[1] < 0 else f"{window[1]:g} s"
    return f"{window[0]:g} s to {end}"


def danger_segments(traj: pd.DataFrame) -> list[tuple[float, frozenset[int]]]:
    """The set of links in danger (0-based) each time it changes: [(t, set)], first step
    included."""
    d = _danger(traj)
    t = traj["t"].to_numpy()
    out: list[tuple[float, frozenset[int]]] = []
    for k in range(len(t)):
        s = frozenset(np.flatnonzero(d[k]).tolist())
        if not out or out[-1][1] != s:
            out.append((float(t[k]), s))
    return out


# ------------------------------------------------------------------ the kinds


def _danger_onset(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    about, tol = float(c.params["about_s"]), float(c.params["tol_s"])
    d, t = _danger(traj), traj["t"].to_numpy()
    parts, ok = [], True
    for link in c.params["links"]:
        hit = np.flatnonzero(d[:, link - 1])
        if hit.size == 0:
            parts.append(f"L{link} never")
            ok = False
        else:
            onset = float(t[hit[0]])
            parts.append(f"L{link} at {onset:.2f} s")
            ok &= abs(onset - about) <= tol
    others = [
        f"L{li + 1} at {float(t[np.flatnonzero(d[:, li])[0]]):.2f} s"
        for li in range(d.shape[1])
        if li + 1 not in c.params["links"] and d[:, li].any()
    ]
    text = ", ".join(parts) + (f" (also {', '.join(others)})" if others else "")
    return Verdict(c, text, bool(ok))


def _danger_set(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    want = frozenset(li - 1 for li in c.params["links"])
    about, tol = float(c.params["about_s"]), float(c.params["tol_s"])
    first: dict[frozenset[int], float] = {}
    for t, s in danger_segments(traj):
        if s:
            first.setdefault(s, t)
    hit = first.get(want)
    seen = (
        "; ".join(f"{_links_text(s)} first at {t:.2f} s" for s, t in first.items())
        or "no link ever in danger"
    )
    if hit is None:
        return Verdict(c, f"never {_links_text(want)}; sets seen: {seen}", False)
    return Verdict(
        c, f"{_links_text(want)} first at {hit:.2f} s; sets seen: {seen}", abs(hit - about) <= tol
    )


def _min_clearances(traj: pd.DataFrame) -> np.ndarray:
    return np.array([traj[f"clearance_{li}"].min() for li in range(_n_links(traj))], dtype=float)


def _most_dangerous(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    mins = _min_clearances(traj)
    if not np.isfinite(mins).any():
        return Verdict(c, "no obstacle", None)
    worst = int(np.nanargmin(mins))
    text = ", ".join(f"L{li + 1} {mins[li] * 1e3:.1f} mm" for li in np.argsort(mins))
    return Verdict(c, f"L{worst + 1} (least clearance: {text})", worst == c.params["link"] - 1)


def _no_collision(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    mins = _min_clearances(traj)
    if not np.isfinite(mins).any():
        return Verdict(c, "no obstacle", None)
    if "link" in c.params:
        link = c.params["link"] - 1
        v = mins[link]
        collided = int((traj[f"clearance_{link}"] < 0).sum())
        return Verdict(
            c,
            f"L{link + 1} min clearance {v * 1e3:.1f} mm, {collided} steps in collision",
            bool(v > 0),
        )
    worst = int(np.nanargmin(mins))
    clear = np.stack([traj[f"clearance_{li}"].to_numpy() for li in range(len(mins))], axis=1)
    collided = int((clear < 0).any(axis=1).sum())
    return Verdict(
        c,
        f"min clearance {mins[worst] * 1e3:.1f} mm (L{worst + 1}), {collided} steps in collision",
        bool(mins[worst] > 0),
    )


def _avoiding_joint(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    win = _window(traj, c.params["window_s"]) & _danger(traj).any(axis=1)
    where = _window_text(traj, c.params["window_s"])
    if not win.any():
        return Verdict(c, f"no link in danger from {where}", False)
    rj = traj.loc[win, "redundant_joint"].to_numpy(dtype=int)
    rj = rj[rj >= 0]
    if rj.size == 0:
        return Verdict(
            c, f"{int(win.sum())} steps in danger from {where}, no redundant joint chosen", False
        )
    joints, counts = np.unique(rj, return_counts=True)
    order = np.lexsort((joints, -counts))
    top = int(joints[order[0]])
    tally = ", ".join(f"joint {joints[i] + 1}: {counts[i]}" for i in order)
    return Verdict(
        c,
        f"joint {top + 1} ({tally} of {int(win.sum())} steps in danger, {where})",
        top == c.params["joint"] - 1,
    )


def _velocity_change(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    j = c.params["joint"] - 1
    where = _window_text(traj, c.params["window_s"])
    win = _window(traj, c.params["window_s"]) & _danger(traj).any(axis=1)
    if not win.any():
        return Verdict(c, f"no link in danger from {where}", False)
    if free is None:
        return Verdict(c, "no obstacle-free twin in this run to compare with", None)
    steps = traj.loc[win, "step"].to_numpy()
    f = free.set_index("step")
    if not np.isin(steps, f.index).all():
        return Verdict(c, "the obstacle-free twin lacks some of these steps", None)
    v_obs = traj.loc[win, f"dq_{j}"].to_numpy() / _dt(traj)
    v_free = f.loc[steps, f"dq_{j}"].to_numpy() / _dt(free)
    change = math.degrees(float(np.mean(v_obs - v_free)))
    sign = "+" if change > 0 else "-" if change < 0 else "0"
    text = (
        f"{change:+.3f} deg/s (joint {j + 1}: {math.degrees(float(np.mean(v_obs))):+.3f} deg/s "
        "with obstacle, "
        f"{math.degrees(float(np.mean(v_free))):+.3f} without; {int(win.sum())} steps in danger, "
        f"{where})"
    )
    return Verdict(c, text, sign == c.params["sign"])


def _tracking(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    err = float(traj["path_error"].max()) * 1e3
    lim = float(c.params["max_error_mm"])
    return Verdict(c, f"max path error {err:.3g} mm (limit {lim:g} mm)", err <= lim)


_MEASURE: dict[str, Callable[[Claim, pd.DataFrame, pd.DataFrame | None], Verdict]] = {
    "danger_onset": _danger_onset,
    "danger_set": _danger_set,
    "most_dangerous": _most_dangerous,
    "no_collision": _no_collision,
    "avoiding_joint": _avoiding_joint,
    "velocity_change": _velocity_change,
    "tracking": _tracking,
}


def evaluate(claim: Claim, traj: pd.DataFrame | None, free: pd.DataFrame | None = None) -> Verdict:
    """Measure ``claim`` on ``traj`` (its scenario's trajectory frame; None: not in the run),
    with ``free`` the obstacle-free twin's trajectory at the same steps when there is one."""
    if traj is None or traj.empty:
        return Verdict(claim, f"scenario {claim.scenario} not in this run", None)
    return _MEASURE[claim.kind](claim, traj.sort_values("step").reset_index(drop=True), free)


def evaluate_all(
    claims: list[Claim],
    trajectory: Callable[[str], pd.DataFrame | None],
    free_suffix: str = "_free",
) -> list[Verdict]:
    """Verdicts for ``claims``; ``trajectory(scenario)`` returns a frame or None."""
    return [
        evaluate(c, trajectory(c.scenario), trajectory(c.scenario + free_suffix)) for c in claims
    ]
