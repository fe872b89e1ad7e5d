"""The report's section "The literature's networks and cases": the published test cases
(``scenarios.literature_names()``) with what their papers report, judged, and the
networks' convergence beside the paper's network and the libraries.

The claims are data (``bench/report/literature_claims.toml``: one entry per reported
figure, with its kind of check, its bound and its paper); this module measures each kind
on a trajectory frame (``scenarios.Trajectory.frame()`` columns, SI units), judges it on
the reference-driven run and on each solver's own closed loop, and tabulates, from the
steps table, how often each solver's answer came within 1e-6 of the reference and in how
many iterations. With no literature case in the results the section adds nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

from bench.results.claims_file import check_param_keys, read_claims
from bench.results.reader import SOURCE, Results

from ...errors import DataFileError
from ..document import Heading, Para, Table
from ..formats import iters, pct, us
from ..writer import Writer

CLAIMS_FILE = Path(__file__).parents[1] / "literature_claims.toml"
#: each kind's parameters: (required, optional), with their types; anything else is refused
PARAMS: dict[str, tuple[dict[str, type], dict[str, type]]] = {
    "tracking": ({"max_error_mm": float}, {}),
    "limits": ({}, {"tolerance_deg": float}),
    "joint_drift": ({"max_deg": float}, {}),
    "drift_below": ({"twin": str, "factor": float}, {}),
    "clearance": ({"min_mm": float}, {}),
}
KINDS = tuple(PARAMS)
ENTRY_KEYS = ("id", "scenario", "paper", "text", "kind")
#: the accuracy level of the convergence table: max |u - u_ref| (units of u)
LEVEL = 1e-6
#: the paper's networks, then the literature's (solvers/networks/literature*.py): the
#: convergence table's order (the libraries follow)
PAPER_NETWORKS = ("projection-network", "lagrangian-mdmm")
LITERATURE_NETWORKS = (
    "dual-neural-network",
    "simplified-dual-neural-network",
    "lvi-primal-dual-neural-network",
)
DEFAULT_TOLERANCE_DEG = 1e-6


@dataclass(frozen=True)
class LitClaim:
    """One reported figure of a paper; ``params`` holds the kind's numbers."""

    id: str
    scenario: str
    paper: str
    text: str
    kind: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class LitVerdict:
    """What was measured for ``claim``; ``match`` None when it cannot be judged (n/a)."""

    claim: LitClaim
    measured: str
    match: bool | None

    @property
    def match_text(self) -> str:
        return {True: "yes", False: "no", None: "n/a"}[self.match]


# ------------------------------------------------------------------ the file


def _param(where: str, kind: str, key: str, value: Any, want: type) -> Any:
    """``value`` checked against its type: a number (finite, >= 0) or a non-empty string."""
    if want is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (ok and math.isfinite(float(value)) and float(value) >= 0):
            raise DataFileError(f"{where}: {key} = {value!r}; a finite number >= 0")
        return float(value)
    if not (isinstance(value, str) and value):
        raise DataFileError(f"{where}: {key} = {value!r}; a non-empty string")
    return value


def load_claims(path: Path | str = CLAIMS_FILE) -> list[LitClaim]:
    """Read the claims file; DataFileError (a ValueError) naming the file, the entry, the
    key and the value on bad input."""
    out = []
    for e in read_claims(path, ENTRY_KEYS, KINDS).entries:
        required, optional = PARAMS[e.kind]
        check_param_keys(e.where, e.kind, e.params, required, optional)
        types = {**required, **optional}
        params = {k: _param(e.where, e.kind, k, v, types[k]) for k, v in e.params.items()}
        f = e.fields
        out.append(LitClaim(f["id"], f["scenario"], f["paper"], f["text"], e.kind, params))
    return out


# ------------------------------------------------------------------ measures on a frame


def _columns(traj: pd.DataFrame, prefix: str) -> list[str]:
    cols = [str(c) for c in traj.columns if str(c).startswith(prefix)]
    cols = [c for c in cols if c[len(prefix) :].isdigit()]
    return sorted(cols, key=lambda c: int(c[len(prefix) :]))


def joint_path(traj: pd.DataFrame) -> np.ndarray:
    """(steps + 1, n) rad: q at the start of every step, then after the last one."""
    q = traj[_columns(traj, "q_")].to_numpy(dtype=float)
    dq = traj[_columns(traj, "dq_")].to_numpy(dtype=float)
    return np.vstack([q, q[-1:] + dq[-1:]])


def joint_drift(traj: pd.DataFrame) -> float:
    """max_i |q_i(T) - q_i(0)| (rad) over the run."""
    q = joint_path(traj)
    return float(np.abs(q[-1] - q[0]).max())


def _tracking(c: LitClaim, traj: pd.DataFrame, sc: Any) -> LitVerdict:
    err = float(traj["path_error"].max()) * 1e3
    bound = c.params["max_error_mm"]
    return LitVerdict(c, f"max path error {err:.4f} mm (bound {bound:g})", err <= bound)


def _limits(c: LitClaim, traj: pd.DataFrame, sc: Any) -> LitVerdict:
    tol = math.radians(c.params.get("tolerance_deg", DEFAULT_TOLERANCE_DEG))
    q = joint_path(traj)
    lim = sc.limits
    margin = float(np.minimum(q - lim.q_min, lim.q_max - q).min())
    dq = traj[_columns(traj, "dq_")].to_numpy(dtype=float)
    speed = float((np.abs(dq) / sc.control.dt / lim.v_max).max())
    ok = margin >= -tol and speed <= 1.0 + tol
    return LitVerdict(
        c,
        f"least margin to a joint limit {math.degrees(margin):.2f} deg; "
        f"fastest joint at {speed * 100:.1f}% of its maximum speed",
        ok,
    )


def _drift(c: LitClaim, traj: pd.DataFrame, sc: Any) -> LitVerdict:
    d = math.degrees(joint_drift(traj))
    bound = c.params["max_deg"]
    return LitVerdict(c, f"joint drift {d:.4f} deg (bound {bound:g})", d <= bound)


def _clearance(c: LitClaim, traj: pd.DataFrame, sc: Any) -> LitVerdict:
    cols = _columns(traj, "clearance_")
    vals = traj[cols].to_numpy(dtype=float) if cols else np.zeros((0, 0))
    vals = vals[np.isfinite(vals)]
    if not vals.size:
        return LitVerdict(c, "no obstacle in the run", None)
    least = float(vals.min()) * 1e3
    bound = c.params["min_mm"]
    return LitVerdict(
        c, f"least obstacle distance {least:.2f} mm (bound {bound:g})", least >= bound
    )


MEASURES: dict[str, Callable[[LitClaim, pd.DataFrame, Any], LitVerdict]] = {
    "tracking": _tracking,
    "limits": _limits,
    "joint_drift": _drift,
    "clearance": _clearance,
}


def _own_columns(traj: pd.DataFrame | None) -> pd.DataFrame | None:
    """The frame without the columns only other scenarios fill (trajectories.parquet holds
    every scenario's columns: a 6-joint arm's q_6 is empty beside a 7-joint one's)."""
    return None if traj is None else traj.dropna(axis=1, how="all")


def judge(
    claims: list[LitClaim],
    trajectory: Callable[[str], pd.DataFrame | None],
    scenario: Callable[[str], Any],
) -> list[LitVerdict]:
    """Each claim on ``trajectory(scenario_name)`` (None or empty: n/a), with the scenario
    object ``scenario(name)`` for its limits and step."""
    out = []
    for c in claims:
        traj = _own_columns(trajectory(c.scenario))
        if traj is None or traj.empty:
            out.append(LitVerdict(c, "no trajectory of this scenario in the results", None))
            continue
        if c.kind == "drift_below":
            twin = _own_columns(trajectory(c.params["twin"]))
            if twin is None or twin.empty:
                out.append(LitVerdict(c, f"no trajectory of {c.params['twin']}", None))
                continue
            mine, theirs = math.degrees(joint_drift(traj)), math.degrees(joint_drift(twin))
            ok = mine <= c.params["factor"] * theirs
            out.append(
                LitVerdict(
                    c,
                    f"joint drift {mine:.4f} deg against {theirs:.4f} deg without the "
                    f"criterion ({c.params['twin']}; factor {c.params['factor']:g})",
                    ok,
                )
            )
            continue
        out.append(MEASURES[c.kind](c, traj, scenario(c.scenario)))
    return out


# ------------------------------------------------------------------ the section


def _role(solver: str) -> str:
    if solver in PAPER_NETWORKS:
        return "the paper's network"
    if solver in LITERATURE_NETWORKS:
        return "literature network"
    return "exact" if solver == SOURCE[0] else "library"


def _order(solvers: list[str]) -> list[str]:
    rank = {s: i for i, s in enumerate((*PAPER_NETWORKS, *LITERATURE_NETWORKS))}
    return sorted(solvers, key=lambda s: (rank.get(s, len(rank) + (s == SOURCE[0])), s))


def _closed_loop(res: Results, solver: str, profile: str) -> Callable[[str], pd.DataFrame | None]:
    """A scenario name -> that solver's closed-loop trajectory in ``res``."""

    def get(name: str) -> pd.DataFrame | None:
        return res.trajectory(name, solver, profile, "closed_loop")

    return get


def _fallbacks(res: Results, names: list[str], solver: str, profile: str) -> int:
    """Steps of the solver's closed loops over ``names`` that applied the fallback."""
    total = 0
    for name in names:
        traj = res.trajectory(name, solver, profile, "closed_loop")
        if traj is not None and "fallback" in traj.columns:
            total += int(traj["fallback"].fillna(False).astype(bool).sum())
    return total


def convergence_table(res: Results, names: list[str]) -> Table | None:
    """Per solver and profile, over the replayed steps of the literature cases: the share
    within LEVEL of the reference, the iterations those took, the call time."""
    st = res.steps
    if st.empty or "err_u" not in st.columns:
        return None
    st = st[st["scenario"].isin(names) & (st["mode"] == "replay")]
    if st.empty:
        return None
    rows = []
    for (solver, profile), g in st.groupby(["solver", "profile"]):
        ok = g["err_u"].to_numpy(dtype=float) <= LEVEL
        it = g["iterations"].to_numpy(dtype=float)[ok] if "iterations" in g else np.array([])
        it = it[np.isfinite(it)]
        call = g["call_time"].to_numpy(dtype=float) if "call_time" in g else np.array([])
        call = call[np.isfinite(call)]
        rows.append(
            (
                str(solver),
                [
                    str(solver),
                    _role(str(solver)),
                    str(profile),
                    str(len(g)),
                    pct(ok.mean()),
                    iters(np.median(it)) if it.size else "-",
                    iters(np.percentile(it, 95)) if it.size else "-",
                    us(np.median(call)) if call.size else "-",
                ],
            )
        )
    order = _order([r[0] for r in rows])
    rows.sort(key=lambda r: (order.index(r[0]), r[1][2]))
    return Table(
        f"Convergence on the literature cases' replayed steps (max |u - u_ref| <= {LEVEL:g})",
        [
            "solver",
            "kind",
            "profile",
            "steps",
            f"within {LEVEL:g}",
            "median iterations there",
            "p95 iterations there",
            "median call time (us)",
        ],
        [r[1] for r in rows],
        ["l", "l", "l", "r", "r", "r", "r", "r"],
        note="Iterations are the solver's own (a network's integration steps); '-' where it "
        "reports none.",
    )


def _noise(res: Results, solver: str, profile: str) -> dict[str, Any]:
    """The noise settings (``noise``, ``noise_level``, ...) the run of ``solver`` under
    ``profile`` had, as meta.json records them; empty where it had none."""
    settings = res.meta.get("solvers", {}).get(solver, {}).get("settings", {}).get(profile, {})
    kind = settings.get("noise", "none") if isinstance(settings, dict) else "none"
    return {} if kind == "none" else dict(settings)


def _noise_finding(errors: np.ndarray, accepted: float, base_max: float | None) -> str:
    """One line on a noisy run's figures: whose steps drove the loop, and the error against
    the same network's run without noise (mm; None when that run is absent)."""
    if accepted == 0.0:
        return (
            "every answer refused: the loop's fallback drove every step, so the error is the "
            "fallback's, not the network's"
        )
    head = (
        "every answer accepted"
        if accepted == 1.0
        else f"{pct(1.0 - accepted)} of the answers refused (the fallback drove those steps)"
    )
    if base_max is None:
        return head
    worst = float(errors.max())
    if worst <= 1.01 * base_max:
        return f"{head}; largest error within 1% of the run without noise ({base_max:.4f} mm)"
    return (
        f"{head}; largest error {worst / base_max:.2f} x the run without noise ({base_max:.4f} mm)"
    )


def noise_table(res: Results, names: list[str]) -> Table | None:
    """Per literature network and noise setting (a profile whose settings inject noise,
    meta.json), over its closed loops of the literature cases: the path error's median and
    largest value, the share of steps whose answer the loop accepted, the fallback steps,
    the statuses; beside it, the same network's runs without noise (profile mid) on the
    same cases. None when the results hold no noisy run."""
    jobs = res.jobs
    cl = jobs[(jobs["mode"] == "closed_loop") & jobs["scenario"].isin(names)]
    noisy = sorted(
        {(str(s), str(p)) for s, p in zip(cl["solver"], cl["profile"]) if _noise(res, s, p)}
    )
    if not noisy:
        return None
    rows = []
    for solver in _order(sorted({s for s, _ in noisy})):
        cases = sorted(
            {
                n
                for s, p, n in cl[["solver", "profile", "scenario"]].itertuples(False)
                if s == solver and (s, p) in noisy
            }
        )
        base = _noise_row(res, solver, "mid", cases)
        base_max = float(base[0].max()) if base is not None else None
        if base is not None:
            rows.append(
                _noise_cells(solver, "mid", "none", cases, *base, "the same cases without noise")
            )
        for _, profile in (x for x in noisy if x[0] == solver):
            cfg = _noise(res, solver, profile)
            got = _noise_row(res, solver, profile, cases)
            label = (
                f"{cfg['noise']} {cfg.get('noise_level', 0.0):g} (seed {cfg.get('noise_seed', 0)})"
            )
            if got is None:
                rows.append(
                    [
                        solver,
                        profile,
                        label,
                        ", ".join(cases),
                        "-",
                        "-",
                        "-",
                        "-",
                        _job_outcomes(cl, solver, profile),
                        "no trajectory: the job did not finish",
                    ]
                )
                continue
            finding = _noise_finding(got[0], got[1], base_max)
            rows.append(_noise_cells(solver, profile, label, cases, *got, finding))
    return Table(
        "Noise injected into the literature networks' dynamics: closed-loop path error",
        [
            "network",
            "profile",
            "noise (field units)",
            "cases",
            "path error p50 (mm)",
            "path error max (mm)",
            "answers accepted",
            "fallback steps",
            "statuses",
            "finding",
        ],
        rows,
        ["l", "l", "l", "l", "r", "r", "r", "r", "l", "l"],
        note="Noise as that literature tests it (solvers/networks/literature.py, settings "
        "noise, noise_level, noise_seed; profiles noise_constant and noise_bounded, "
        "solvers/profiles.toml): constant, entry j drawn once in [-level, level]; bounded, "
        "level sin(phi_j + t). Answers accepted: steps where the loop used the network's "
        "answer rather than its fallback (scenarios/loop.py); an accepted answer may be "
        "inaccurate (judged against the profile's 1e-6). Path errors pooled over the cases' "
        "steps.",
    )


def _noise_row(
    res: Results, solver: str, profile: str, cases: list[str]
) -> tuple[np.ndarray, float, int, str] | None:
    """Path errors (mm), accepted share, fallback steps and statuses of the closed loops
    of ``solver`` under ``profile`` on ``cases``; None when none of them is in ``res``."""
    frames = [res.trajectory(n, solver, profile, "closed_loop") for n in cases]
    got = [f for f in frames if f is not None and not f.empty]
    if not got:
        return None
    f = pd.concat(got, ignore_index=True)
    errors = f["path_error"].to_numpy(dtype=float) * 1e3
    fallback = (
        f["fallback"].fillna(False).astype(bool)
        if "fallback" in f
        else pd.Series(False, index=f.index)
    )
    counts = f["status"].astype(str).value_counts() if "status" in f else pd.Series(dtype=int)
    statuses = ", ".join(f"{k} {v}" for k, v in counts.items())
    return errors, float(1.0 - fallback.mean()), int(fallback.sum()), statuses


def _noise_cells(
    solver: str,
    profile: str,
    label: str,
    cases: list[str],
    errors: np.ndarray,
    accepted: float,
    fallbacks: int,
    statuses: str,
    finding: str,
) -> list[str]:
    return [
        solver,
        profile,
        label,
        ", ".join(cases),
        f"{np.median(errors):.4f}",
        f"{errors.max():.4f}",
        pct(accepted),
        str(fallbacks),
        statuses,
        finding,
    ]


def _job_outcomes(cl: pd.DataFrame, solver: str, profile: str) -> str:
    """The ledger outcomes of ``solver``'s jobs under ``profile`` (e.g. timed_out 2)."""
    sel = cl[(cl["solver"] == solver) & (cl["profile"] == profile)]
    return ", ".join(f"{k} {v}" for k, v in sel["outcome"].astype(str).value_counts().items())


def unfinished_table(res: Results, names: list[str]) -> Table | None:
    """The literature cases' jobs whose ledger outcome is not ``done`` (a solver out of
    its job time limit is ``timed_out``), per solver, profile, mode and outcome, so that a
    solver missing from the tables above shows why. None when every job finished."""
    jobs = res.jobs
    sel = jobs[jobs["scenario"].isin(names) & (jobs["outcome"].astype(str) != "done")]
    if sel.empty:
        return None
    rows = []
    keys = ["solver", "profile", "mode", "outcome"]
    for (solver, profile, mode, outcome), g in sel.groupby(keys, sort=True):
        rows.append(
            [
                str(solver),
                str(profile),
                str(mode),
                str(outcome),
                str(len(g)),
                ", ".join(sorted(map(str, g["scenario"]))),
                str(g["message"].iloc[0]) if "message" in g else "",
            ]
        )
    return Table(
        f"Jobs of the literature cases that did not finish: {len(sel)} of "
        f"{int(jobs['scenario'].isin(names).sum())}",
        ["solver", "profile", "mode", "outcome", "jobs", "cases", "message (first)"],
        rows,
        ["l", "l", "l", "l", "r", "l", "l"],
        note="timed_out: the job ran past the suite's job time limit (bench/plan/suites.toml, "
        "timeout; `bench run --timeout`) and its worker was killed; its rows are absent "
        "from the tables above.",
    )


def section(w: Writer, claims_file: Path = CLAIMS_FILE) -> None:
    """Add the section when the results hold a literature case; else nothing."""
    import scenarios

    res = w.res
    names = [n for n in res.scenario_names if n in set(scenarios.literature_names())]
    if not names:
        return
    claims = [c for c in load_claims(claims_file) if c.scenario in names]
    w.add(
        Heading(2, "The literature's networks and cases"),
        Para(
            "The published test cases of the recurrent-network redundancy-resolution "
            "literature (scenarios/data/literature/, each file citing its paper and marking "
            "the values the text leaves open) and what their papers report, each figure as a "
            "check, on the reference-driven run (the exact solver's closed loop) and on each "
            f"solver's own closed loop. Definitions and bounds: `{claims_file.name}` "
            "(bench/report/)."
        ),
    )
    verdicts = judge(claims, lambda n: res.trajectory(n), res.scenario)
    held = sum(v.match is True for v in verdicts)
    judged = sum(v.match is not None for v in verdicts)
    w.add(
        Table(
            f"Reported behaviour vs simulation (reference-driven run): {held} of {judged} "
            "judged claims hold",
            ["id", "scenario", "paper", "claim", "measured", "match?"],
            [
                [
                    v.claim.id,
                    v.claim.scenario,
                    v.claim.paper,
                    v.claim.text,
                    v.measured,
                    v.match_text,
                ]
                for v in verdicts
            ],
            ["l"] * 6,
        )
    )
    jobs = res.jobs
    cl = jobs[(jobs["mode"] == "closed_loop") & jobs["scenario"].isin(names)]
    rows = []
    pairs = sorted(set(zip(cl["solver"].astype(str), cl["profile"].astype(str))))
    for solver in _order(sorted({s for s, _ in pairs})):
        for profile in sorted(p for s, p in pairs if s == solver):
            vs = judge(claims, _closed_loop(res, solver, profile), res.scenario)
            bad = [v.claim.id for v in vs if v.match is False]
            ok = sum(v.match is True for v in vs)
            na = sum(v.match is None for v in vs)
            rows.append(
                [
                    solver,
                    _role(solver),
                    profile,
                    f"{ok} of {ok + len(bad)}",
                    ", ".join(bad) or "none",
                    str(na),
                    str(_fallbacks(res, names, solver, profile)),
                ]
            )
    if rows:
        w.add(
            Table(
                "The same claims on each solver's own closed loop",
                ["solver", "kind", "profile", "hold", "do not hold", "n/a", "fallback steps"],
                rows,
                ["l", "l", "l", "r", "l", "r", "r"],
                note="Fallback steps: steps of those closed loops where the solver's answer "
                "was refused and the loop's fallback applied instead (scenarios/loop.py), so "
                "a claim that holds there holds partly on the fallback's steps.",
            )
        )
    w.add(convergence_table(res, names))
    w.add(noise_table(res, names))
    w.add(unfinished_table(res, names))
