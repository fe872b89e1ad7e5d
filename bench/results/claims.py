"""The paper's reported behaviour checked against simulated trajectories.

The claims are data (``bench/results/claims.toml``: one entry per sentence of the paper, with the
kind of check and its numbers); this module measures each kind on a trajectory frame
(``scenarios.Trajectory.frame()`` columns, SI units) and says whether it matches.
Links and joints are numbered from 1 in the claims and in every message, as in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from bench.errors import DataFileError
from bench.results.claims_file import check_param_keys, read_claims

CLAIMS_FILE = Path(__file__).with_name("claims.toml")
#: each kind's parameters: (required, optional); anything else in an entry is refused
PARAMS: dict[str, tuple[frozenset[str], frozenset[str]]] = {
    "danger_phase": (frozenset({"links", "window_s"}), frozenset({"min_steps"})),
    "most_dangerous": (frozenset({"link"}), frozenset()),
    "no_collision": (frozenset(), frozenset({"link"})),
    "avoiding_joint": (frozenset({"joint", "links", "window_s"}), frozenset({"min_steps"})),
    "velocity_change": (
        frozenset({"joint", "sign", "links", "window_s"}),
        frozenset({"min_steps"}),
    ),
    "tracking": (frozenset({"max_error_mm"}), frozenset()),
}
KINDS = tuple(PARAMS)
#: the file's ``[defaults]`` keys, given to every claim whose kind takes them
DEFAULT_KEYS = frozenset({"min_steps"})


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


def _check_params(path: Path, i: int, cid: str, kind: str, params: dict[str, Any]) -> None:
    required, optional = PARAMS[kind]
    where = f"{path}: claim[{i}] ({cid})"
    check_param_keys(where, kind, params, required, optional)
    for key in ("links",):
        v = params.get(key)
        if v is not None and not (
            isinstance(v, list) and v and all(isinstance(x, int) and x >= 1 for x in v)
        ):
            raise DataFileError(f"{where}: links = {v!r}; a non-empty list of link numbers >= 1")
    w = params.get("window_s")
    if w is not None and not (
        isinstance(w, list)
        and len(w) == 2
        and all(isinstance(x, (int, float)) for x in w)
        and (w[1] < 0 or w[1] > w[0])
    ):
        raise DataFileError(f"{where}: window_s = {w!r}; [start, end] with end > start or -1")
    m = params.get("min_steps")
    if m is not None and not (isinstance(m, int) and m >= 1):
        raise DataFileError(f"{where}: min_steps = {m!r}; an integer >= 1")


def load_claims(path: Path | str = CLAIMS_FILE) -> list[Claim]:
    """Read the claims file; DataFileError (a ValueError) naming the entry and key on bad input."""
    read = read_claims(path, ("id", "scenario", "text", "kind"), KINDS, tables=("defaults",))
    defaults = read.tables["defaults"]
    for key in sorted(set(defaults) - DEFAULT_KEYS):
        raise DataFileError(
            f"{read.path}: defaults.{key} = {defaults[key]!r}; valid: "
            f"{', '.join(sorted(DEFAULT_KEYS))}"
        )
    out = []
    for e in read.entries:
        _check_params(read.path, e.index, e.id, e.kind, e.params)
        taken = PARAMS[e.kind][0] | PARAMS[e.kind][1]
        params = {**{k: v for k, v in defaults.items() if k in taken}, **e.params}
        out.append(Claim(e.id, e.fields["scenario"], e.fields["text"], e.kind, params))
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


def _exactly(traj: pd.DataFrame, links: list[int]) -> np.ndarray:
    """(steps,) bool: the links in danger are exactly ``links`` (numbered from 1)."""
    d = _danger(traj)
    want = np.zeros(d.shape[1], dtype=bool)
    for link in links:
        if link - 1 < want.size:
            want[link - 1] = True
    return (d == want[None, :]).all(axis=1)


def _phase(c: Claim, traj: pd.DataFrame) -> tuple[np.ndarray, str | None]:
    """The steps a joint claim is judged on: inside window_s, exactly the claim's links in
    danger. Second item: why the claim cannot hold (fewer than min_steps such steps)."""
    links, window = c.params["links"], c.params["window_s"]
    steps = _window(traj, window) & _exactly(traj, links)
    need = int(c.params.get("min_steps", 1))
    if int(steps.sum()) < need:
        seen = ", ".join(
            f"{_links_text(s)} {n}"
            for s, n in _danger_sets(traj.loc[_window(traj, window)]).items()
            if s
        )
        why = (
            f"exactly {_links_text(li - 1 for li in links)} in danger on {int(steps.sum())} "
            f"steps from {_window_text(traj, window)} (at least {need} needed); "
            f"steps per danger set there: {seen or 'no link in danger'}"
        )
        return steps, why
    return steps, None


def _danger_sets(traj: pd.DataFrame) -> dict[frozenset[int], int]:
    """How many steps each set of links (0-based) is the set in danger, in step order."""
    out: dict[frozenset[int], int] = {}
    for row in _danger(traj):
        s = frozenset(np.flatnonzero(row).tolist())
        out[s] = out.get(s, 0) + 1
    return out


def _danger_phase(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    links, window = c.params["links"], c.params["window_s"]
    want = _links_text(li - 1 for li in links)
    exact = _exactly(traj, links)
    t = traj["t"].to_numpy()
    seen = (
        "; ".join(f"{_links_text(s)} first at {t0:.2f} s" for t0, s in _first_sets(traj))
        or "no link ever in danger"
    )
    if not exact.any():
        return Verdict(c, f"never exactly {want}; sets seen: {seen}", False)
    first = int(np.flatnonzero(exact)[0])
    inside = _window(traj, window)
    n_in = int((exact & inside).sum())
    need = int(c.params.get("min_steps", 1))
    ok = bool(inside[first]) and n_in >= need
    return Verdict(
        c,
        f"exactly {want} first at {t[first]:.2f} s, on {n_in} steps from "
        f"{_window_text(traj, window)} (at least {need} needed); sets seen: {seen}",
        ok,
    )


def _first_sets(traj: pd.DataFrame) -> list[tuple[float, frozenset[int]]]:
    first: dict[frozenset[int], float] = {}
    for t, s in danger_segments(traj):
        if s:
            first.setdefault(s, t)
    return [(t, s) for s, t in first.items()]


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
    win, why = _phase(c, traj)
    if why:
        return Verdict(c, why, False)
    where = f"{_links_text(li - 1 for li in c.params['links'])} in danger, " + _window_text(
        traj, c.params["window_s"]
    )
    rj = traj.loc[win, "redundant_joint"].to_numpy(dtype=int)
    rj = rj[rj >= 0]
    if rj.size == 0:
        return Verdict(c, f"{int(win.sum())} steps with {where}, no redundant joint chosen", False)
    joints, counts = np.unique(rj, return_counts=True)
    order = np.lexsort((joints, -counts))
    top = int(joints[order[0]])
    tally = ", ".join(f"joint {joints[i] + 1}: {counts[i]}" for i in order)
    return Verdict(
        c,
        f"joint {top + 1} ({tally} of {int(win.sum())} steps with {where})",
        top == c.params["joint"] - 1,
    )


def _velocity_change(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    j = c.params["joint"] - 1
    win, why = _phase(c, traj)
    if why:
        return Verdict(c, why, False)
    where = f"{_links_text(li - 1 for li in c.params['links'])} in danger, " + _window_text(
        traj, c.params["window_s"]
    )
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
        f"{math.degrees(float(np.mean(v_free))):+.3f} without; {int(win.sum())} steps with "
        f"{where})"
    )
    return Verdict(c, text, sign == c.params["sign"])


def _tracking(c: Claim, traj: pd.DataFrame, free: pd.DataFrame | None) -> Verdict:
    err = float(traj["path_error"].max()) * 1e3
    lim = float(c.params["max_error_mm"])
    return Verdict(c, f"max path error {err:.3g} mm (limit {lim:g} mm)", err <= lim)


_MEASURE: dict[str, Callable[[Claim, pd.DataFrame, pd.DataFrame | None], Verdict]] = {
    "danger_phase": _danger_phase,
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


# ------------------------------------------------------------------ which claims a run holds

#: the suite that runs every scenario the claims are about (bench/plan/suites.toml)
PAPER_SUITE = "paper"
#: the report section's heading (its anchor is where a finding of no claim judged links)
SECTION = "The paper's claims"


def claim_scenarios(claims: list[Claim], free_suffix: str = "_free") -> list[str]:
    """The scenarios ``claims`` are about, in file order: each claim's own and, for a claim
    compared with the obstacle-free motion (``velocity_change``), its free twin."""
    out: list[str] = []
    for c in claims:
        twin = [c.scenario + free_suffix] if c.kind == "velocity_change" else []
        for name in [c.scenario, *twin]:
            if name not in out:
                out.append(name)
    return out


def split_by_run(
    verdicts: list[Verdict], held: Callable[[str], bool]
) -> tuple[list[Verdict], list[Verdict]]:
    """(the verdicts whose claim's scenario the run holds, the others); ``held(name)``:
    whether the run holds the shipped scenario ``name``."""
    mine = [v for v in verdicts if held(v.claim.scenario)]
    return mine, [v for v in verdicts if not held(v.claim.scenario)]


def _names(names: list[str]) -> str:
    return ", ".join(f"`{n}`" for n in names)


def none_held_text(claims: list[Claim], foreign: Sequence[str] = ()) -> str:
    """One line for a run that holds none of the claims' scenarios: which would, and the
    command that runs them; ``foreign``: the run's scenarios of those names that are not
    the shipped files."""
    text = (
        "This run holds none of the scenarios the paper's claims are about "
        f"({_names(claim_scenarios(claims))}): `python -m bench run --suite {PAPER_SUITE}` "
        "runs them."
    )
    return text + _foreign_text(foreign)


def not_in_run_text(absent: list[Verdict], foreign: Sequence[str] = ()) -> str:
    """One line naming the claims whose scenario the run does not hold, by scenario;
    ``foreign`` as for ``none_held_text``."""
    by: dict[str, list[str]] = {}
    for v in absent:
        by.setdefault(v.claim.scenario, []).append(v.claim.id)
    parts = "; ".join(f"{', '.join(ids)} (`{s}`)" for s, ids in by.items())
    text = f"Not in this run: {parts}; `python -m bench run --suite {PAPER_SUITE}` runs them."
    return text + _foreign_text(foreign)


def _foreign_text(foreign: Sequence[str]) -> str:
    if not foreign:
        return ""
    return f" This run's {_names(list(foreign))} differ from the shipped files of those names."
