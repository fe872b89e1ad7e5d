"""``python -m bench compare DIR_A DIR_B [--out PATH]``: what changed from run A to run B.

Per (scenario, solver, profile): replay median time ratio B/A against the run-to-run
spread of the repeats, accuracy and violation changes, newly failing steps, jobs that no
longer finish; closed loop: collisions, fallbacks and path error. Writes a short Markdown
report (stdout when no path is given) and returns 1 when a change crosses a threshold of
``bench/compare_thresholds.toml`` (a regression), else 0.
"""

from __future__ import annotations

import dataclasses
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.results import meta, metrics
from bench.results.reader import Results, read_results

from .errors import DataFileError, ReportError
from .report.document import Bullets, Heading, Para, Table, to_markdown
from .report.formats import mm, ratio, sci, us

THRESHOLDS_FILE = Path(__file__).with_name("compare_thresholds.toml")
KEYS = ["scenario", "solver", "profile", "mode"]


@dataclass(frozen=True)
class Thresholds:
    time_ratio: float = 1.25
    time_min_delta_us: float = 1.0
    min_repeats_for_spread: int = 2
    unknown_spread: float = 0.5
    normalise_drift: bool = True
    accuracy_growth: float = 10.0
    new_failed_steps: int = 0
    job_not_done: bool = True
    job_missing: bool = False
    collisions: int = 0
    fallbacks: int = 0
    path_error_growth: float = 10.0
    path_error_mm: float = 1.0

    @classmethod
    def load(cls, path: Path | str = THRESHOLDS_FILE) -> "Thresholds":
        d = tomllib.loads(Path(path).read_text())
        flat = {
            "time_ratio": d.get("time", {}).get("ratio"),
            "time_min_delta_us": d.get("time", {}).get("min_delta_us"),
            "min_repeats_for_spread": d.get("time", {}).get("min_repeats_for_spread"),
            "unknown_spread": d.get("time", {}).get("unknown_spread"),
            "normalise_drift": d.get("time", {}).get("normalise_drift"),
            "accuracy_growth": d.get("accuracy", {}).get("growth"),
            "new_failed_steps": d.get("failures", {}).get("new_failed_steps"),
            "job_not_done": d.get("failures", {}).get("job_not_done"),
            "job_missing": d.get("failures", {}).get("job_missing"),
            "collisions": d.get("closed_loop", {}).get("collisions"),
            "fallbacks": d.get("closed_loop", {}).get("fallbacks"),
            "path_error_growth": d.get("closed_loop", {}).get("path_error_growth"),
            "path_error_mm": d.get("closed_loop", {}).get("path_error_mm"),
        }
        for k, v in flat.items():
            if (
                v is not None
                and isinstance(getattr(cls, k), (int, float))
                and not isinstance(v, (int, float))
            ):
                raise DataFileError(f"{path}: {k} = {v!r}; expected a number")
        return cls(**{k: v for k, v in flat.items() if v is not None})


@dataclass(frozen=True)
class Regression:
    job: str  # scenario/solver/profile/mode
    what: str
    a: str
    b: str
    limit: str


def repeat_spread(steps: pd.DataFrame) -> pd.DataFrame:
    """Per job: the median over repeats of each repeat's median per-step native time (s,
    ``bench.results.metrics.native_times``: what ``p50_time`` summarises), the relative IQR of those
    per-repeat medians (0 with one repeat), and the repeat count."""
    steps = steps.assign(native_time=metrics.native_times(steps))
    per_rep = steps.groupby(KEYS + ["repeat"], observed=True)["native_time"].median()
    g = per_rep.groupby(level=KEYS, observed=True)
    out = pd.DataFrame(
        {
            "rep_median": g.median(),
            "q25": g.quantile(0.25),
            "q75": g.quantile(0.75),
            "repeats": g.size(),
        }
    )
    out["rel_iqr"] = (
        ((out["q75"] - out["q25"]) / out["rep_median"])
        .where(out["rep_median"] > 0, 0.0)
        .fillna(0.0)
    )
    return out[["rep_median", "rel_iqr", "repeats"]]


def run_drift(a: Results, b: Results) -> float:
    """Median over replay jobs present in both runs of the p50 time ratio B/A (1.0 if none)."""
    sa, sb = a.replay(table="summary"), b.replay(table="summary")
    m = sa.merge(sb, on=KEYS, suffixes=("_a", "_b"))
    r = (m["p50_time_b"] / m["p50_time_a"]).replace([np.inf, -np.inf], np.nan).dropna()
    r = r[r > 0]
    return float(r.median()) if len(r) else 1.0


def side_spread(rel_iqr: Any, repeats: Any, th: "Thresholds") -> float:
    """One run's contribution to a job's spread: its relative IQR, or ``unknown_spread``
    when it was timed in fewer than ``min_repeats_for_spread`` repeats."""
    if (
        not np.isfinite(float(repeats if repeats is not None else np.nan))
        or repeats < th.min_repeats_for_spread
    ):
        return th.unknown_spread
    return float(np.nan_to_num(rel_iqr))


def _job_id(row: Any) -> str:
    return f"{row['scenario']}/{row['solver']}/{row['profile']}/{row['mode']}"


def _replay_rows(
    a: Results, b: Results, th: Thresholds, regs: list[Regression], times: bool = True
) -> list[list[str]]:
    """One row per replay job of both runs; ``times`` False: no time ratio or time
    regression (the runs were timed under different protocols), accuracy as ever."""
    sa, sb = a.replay(table="summary"), b.replay(table="summary")
    m = sa.merge(sb, on=KEYS, suffixes=("_a", "_b"))
    # (the repeat counts come with the summaries: repeats_a / repeats_b)
    sp = (
        repeat_spread(a.steps)
        .drop(columns="repeats")
        .merge(
            repeat_spread(b.steps).drop(columns="repeats"),
            left_index=True,
            right_index=True,
            suffixes=("_a", "_b"),
        )
        .reset_index()
    )
    m = m.merge(sp, on=KEYS, how="left")
    fails = new_failures(a.steps, b.steps)
    drift = run_drift(a, b) if th.normalise_drift and times else 1.0
    rows = []
    for _, r in m.sort_values(["scenario", "profile", "solver"]).iterrows():
        job = _job_id(r)
        verdict: list[str] = []
        ta, tb = float(r["p50_time_a"]), float(r["p50_time_b"])
        rt = tb / ta if ta > 0 else np.inf if tb > 0 else 1.0
        spread = side_spread(r.get("rel_iqr_a"), r.get("repeats_a"), th) + side_spread(
            r.get("rel_iqr_b"), r.get("repeats_b"), th
        )
        limit = th.time_ratio * (1.0 + spread)
        if times and rt / drift > limit and (tb - ta) * 1e6 >= th.time_min_delta_us:
            regs.append(
                Regression(
                    job,
                    "median time",
                    f"{us(ta)} us",
                    f"{us(tb)} us",
                    f"ratio {rt:.2f} / run drift {drift:.2f} > {th.time_ratio:g} x (1 + spread "
                    f"{spread:.2f}) = {limit:.2f}",
                )
            )
            verdict.append("slower")
        tol = b.tolerance(str(r["profile"]))
        for col, name in (
            ("max_err_u", "max error"),
            ("max_eq_residual", "max eq residual"),
            ("max_bound_violation", "max bound violation"),
            ("max_ineq_violation", "max row violation"),
        ):
            va, vb = float(r[f"{col}_a"]), float(r[f"{col}_b"])
            if (
                np.isfinite(vb)
                and vb > tol
                and (not np.isfinite(va) or vb > th.accuracy_growth * va)
            ):
                regs.append(
                    Regression(
                        job,
                        name,
                        sci(va),
                        sci(vb),
                        f"> {th.accuracy_growth:g} x A and > tolerance {tol:.0e}",
                    )
                )
                verdict.append(name.replace("max ", "") + " up")
        nf = fails.get(job, (0, ""))
        if nf[0] > th.new_failed_steps:
            regs.append(
                Regression(
                    job, "new failed steps", "0", f"{nf[0]} ({nf[1]})", f"> {th.new_failed_steps}"
                )
            )
            verdict.append("new failures")
        rows.append(
            [
                str(r["scenario"]),
                str(r["solver"]),
                str(r["profile"]),
                us(ta),
                us(tb),
                ratio(rt) if times else "not compared",
                ratio(spread),
                f"{r['success_rate_a'] * 100:.1f}% -> {r['success_rate_b'] * 100:.1f}%",
                f"{sci(r['max_err_u_a'])} -> {sci(r['max_err_u_b'])}",
                f"{sci(max(r['max_eq_residual_a'], r['max_bound_violation_a']))} -> "
                f"{sci(max(r['max_eq_residual_b'], r['max_bound_violation_b']))}",
                str(nf[0]),
                ", ".join(verdict) or "ok",
            ]
        )
    return rows


def new_failures(steps_a: pd.DataFrame, steps_b: pd.DataFrame) -> dict[str, tuple[int, str]]:
    """Per job id: (steps that passed in every repeat of A and not in B, B's statuses on them)."""
    pa = metrics.per_step(steps_a)[KEYS + ["step", "passed"]]
    pb = metrics.per_step(steps_b)[KEYS + ["step", "passed"]]
    m = pa.merge(pb, on=KEYS + ["step"], suffixes=("_a", "_b"))
    bad = m[m["passed_a"] & ~m["passed_b"]]
    if bad.empty:
        return {}
    status = (
        steps_b.groupby(KEYS + ["step"], observed=True)["status"]
        .agg(lambda s: s.value_counts().index[0])
        .reset_index()
    )
    bad = bad.merge(status, on=KEYS + ["step"], how="left")
    out = {}
    for key, d in bad.groupby(KEYS, observed=True):
        counts = d["status"].value_counts()
        out["/".join(map(str, key))] = (
            len(d),
            ", ".join(f"{s}: {n}" for s, n in sorted(counts.items())),
        )
    return out


def _closed_loop_rows(
    a: Results, b: Results, th: Thresholds, regs: list[Regression]
) -> list[list[str]]:
    ra, rb = a.closed_loop(table="runs"), b.closed_loop(table="runs")
    m = ra.merge(rb, on=KEYS, suffixes=("_a", "_b"))
    fails = new_failures(a.closed_loop(), b.closed_loop())
    rows = []
    for _, r in m.sort_values(["scenario", "profile", "solver"]).iterrows():
        job = _job_id(r)
        verdict = []
        for col, lim in (("collisions", th.collisions), ("fallbacks", th.fallbacks)):
            if int(r[f"{col}_b"]) - int(r[f"{col}_a"]) > lim:
                regs.append(
                    Regression(
                        job,
                        col,
                        str(int(r[f"{col}_a"])),
                        str(int(r[f"{col}_b"])),
                        f"increase > {lim}",
                    )
                )
                verdict.append(f"{col} up")
        ea, eb = float(r["max_path_error_a"]), float(r["max_path_error_b"])
        if eb * 1e3 > th.path_error_mm and eb > th.path_error_growth * ea:
            regs.append(
                Regression(
                    job,
                    "max path error",
                    f"{mm(ea)} mm",
                    f"{mm(eb)} mm",
                    f"> {th.path_error_growth:g} x A and > {th.path_error_mm:g} mm",
                )
            )
            verdict.append("path error up")
        nf = fails.get(job, (0, ""))
        if nf[0] > th.new_failed_steps:
            regs.append(
                Regression(
                    job, "new failed steps", "0", f"{nf[0]} ({nf[1]})", f"> {th.new_failed_steps}"
                )
            )
            verdict.append("new failures")
        rows.append(
            [
                str(r["scenario"]),
                str(r["solver"]),
                str(r["profile"]),
                f"{int(r['collisions_a'])} -> {int(r['collisions_b'])}",
                f"{int(r['fallbacks_a'])} -> {int(r['fallbacks_b'])}",
                f"{mm(ea)} -> {mm(eb)}",
                f"{mm(r['min_clearance_a'])} -> {mm(r['min_clearance_b'])}",
                str(nf[0]),
                ", ".join(verdict) or "ok",
            ]
        )
    return rows


def _job_rows(
    a: Results, b: Results, th: Thresholds, regs: list[Regression]
) -> tuple[list[str], list[str]]:
    ja, jb = a.jobs.set_index("job_id"), b.jobs.set_index("job_id")
    for job in sorted(set(ja.index) & set(jb.index)):
        oa, ob = ja.loc[job, "outcome"], jb.loc[job, "outcome"]
        if th.job_not_done and oa == "done" and ob != "done":
            why = (str(jb.loc[job, "message"]).strip().splitlines() or [""])[-1][:120]
            regs.append(Regression(job, "job outcome", oa, f"{ob}: {why}", "must stay done"))
    only_a = sorted(set(ja.index) - set(jb.index))
    only_b = sorted(set(jb.index) - set(ja.index))
    if th.job_missing:
        regs.extend(
            Regression(
                j, "job missing in B", str(ja.loc[j, "outcome"]), "not run", "every job of A"
            )
            for j in only_a
        )
    return only_a, only_b


def _run_line(name: str, r: Results) -> str:
    m = r.meta
    dirty = " (dirty)" if m.get("git_dirty") else ""
    return (
        f"{name}: `{r.path}`: suite {m.get('plan', {}).get('suite')}, commit "
        f"`{str(m.get('git_commit'))[:12]}`{dirty}, "
        f"{m.get('repeats')} repeats, started {m.get('started')}, {m.get('cpu_model')} "
        f"x{m.get('cpu_count')}"
    )


def protocol_mismatch(a: Results, b: Results) -> str | None:
    """How the timing protocols of the runs differ (meta.json ``timing_protocol``: solvers
    timed alone or interleaved, jobs side by side), or None when they agree."""
    pa, pb = meta.protocol_of(a.meta), meta.protocol_of(b.meta)
    keys = ("order", "side_by_side")
    if all(pa.get(k) == pb.get(k) for k in keys):
        return None
    return f"A: {meta.protocol_line(pa)}; B: {meta.protocol_line(pb)}"


def build(
    a: Results, b: Results, th: Thresholds, allow_protocol_mismatch: bool = False
) -> tuple[str, list[Regression]]:
    """The Markdown comparison and its regressions. Runs timed under different protocols
    (``protocol_mismatch``) have their accuracy compared, their times only with
    ``allow_protocol_mismatch``."""
    regs: list[Regression] = []
    mismatch = protocol_mismatch(a, b)
    times = mismatch is None or allow_protocol_mismatch
    only_a, only_b = _job_rows(a, b, th, regs)
    replay = _replay_rows(a, b, th, regs, times=times)
    closed = _closed_loop_rows(a, b, th, regs)
    blocks: list[Any] = [
        Heading(1, "Comparison of two benchmark runs"),
        Bullets([_run_line("A", a), _run_line("B", b)]),
        Para(
            "Thresholds (`bench/compare_thresholds.toml`): time ratio B/A"
            + (
                f", divided by the run-wide drift {run_drift(a, b):.2f} (median ratio over replay "
                "jobs),"
                if th.normalise_drift
                else ""
            )
            + f" > {th.time_ratio:g} x (1 + spread) and at least "
            f"{th.time_min_delta_us:g} us slower, spread = relative IQR of per-repeat medians of A "
            "+ of B "
            f"({th.unknown_spread:g} for a side with fewer than {th.min_repeats_for_spread} "
            "repeats); error or "
            f"violation > {th.accuracy_growth:g} x A and above the profile's tolerance; more than "
            f"{th.new_failed_steps} newly "
            "failing steps; a job no longer done; closed loop: collisions or fallbacks up by more "
            "than "
            f"{th.collisions} / {th.fallbacks}, max path error > {th.path_error_growth:g} x A and "
            f"> {th.path_error_mm:g} mm."
        ),
    ]
    if a.meta.get("cpu_model") != b.meta.get("cpu_model") or a.meta.get("cpu_count") != b.meta.get(
        "cpu_count"
    ):
        blocks.append(
            Para(
                "**Note:** the runs were made on different machines; time ratios compare machines "
                "as well as code."
            )
        )
    if mismatch is not None:
        blocks.append(
            Para(
                f"**Timing protocols differ** ({mismatch}): timings compared anyway "
                "(--allow-protocol-mismatch); time ratios compare protocols as well as code."
                if allow_protocol_mismatch
                else f"**Timing protocols differ** ({mismatch}): timings not compared (no time "
                "ratio, no time regression), accuracy only; pass --allow-protocol-mismatch to "
                "compare the timings anyway."
            )
        )
    verdict = f"**{len(regs)} regression(s)**" if regs else "**No regression.**"
    blocks.append(Para(verdict))
    if regs:
        blocks.append(
            Table(
                f"Regressions: {len(regs)}",
                ["job", "what", "A", "B", "threshold"],
                [
                    [r.job, r.what, r.a, r.b, r.limit]
                    for r in sorted(regs, key=lambda r: (r.job, r.what))
                ],
                ["l"] * 5,
            )
        )
    if replay:
        blocks.append(
            Table(
                f"Replay, B vs A: {len(replay)} jobs in both runs",
                [
                    "scenario",
                    "solver",
                    "profile",
                    "p50 A (us)",
                    "p50 B (us)",
                    "ratio B/A",
                    "spread",
                    "success",
                    "max error",
                    "max violation",
                    "new failed steps",
                    "verdict",
                ],
                replay,
                ["l", "l", "l", "r", "r", "r", "r", "r", "r", "r", "r", "l"],
            )
        )
    if closed:
        blocks.append(
            Table(
                f"Closed loop, B vs A: {len(closed)} jobs in both runs",
                [
                    "scenario",
                    "solver",
                    "profile",
                    "collisions",
                    "fallbacks",
                    "max path error (mm)",
                    "min clearance (mm)",
                    "new failed steps",
                    "verdict",
                ],
                closed,
                ["l", "l", "l", "r", "r", "r", "r", "r", "l"],
            )
        )
    if only_a or only_b:
        blocks.append(
            Table(
                "Jobs in one run only",
                ["job", "in"],
                [[j, "A only"] for j in only_a] + [[j, "B only"] for j in only_b],
                ["l", "l"],
            )
        )
    return to_markdown(blocks), regs


def changed_scenarios(a: Results, b: Results) -> set[str]:
    """Scenarios of both runs whose recorded hash differs (``meta.json``: the content hash
    of the scenario with its base chain and rules where both runs have it, else the
    file's): the same name, a different scenario, so their jobs are different jobs."""
    sa, sb = a.meta.get("scenarios", {}), b.meta.get("scenarios", {})
    out = set()
    for name in set(sa) & set(sb):
        ha, hb = sa[name].get("sha256"), sb[name].get("sha256")
        ca, cb = sa[name].get("content_sha256"), sb[name].get("content_sha256")
        if ca is not None and cb is not None:  # the whole base chain and the rules
            if ca != cb:
                out.add(name)
        elif ha is None or hb is None or ha != hb:
            out.add(name)
    return out


def _without(r: Results, names: set[str]) -> Results:
    """``r`` without the rows of scenarios ``names``."""
    if not names:
        return r

    def drop(df: Any) -> Any:
        return df[~df["scenario"].isin(names)] if "scenario" in df.columns else df

    return dataclasses.replace(
        r,
        jobs=drop(r.jobs),
        steps=drop(r.steps),
        trajectories=drop(r.trajectories),
        runs=drop(r.runs),
    )


def compare(
    dir_a: Path | str,
    dir_b: Path | str,
    out: Path | str | None = None,
    thresholds: Path | str | Thresholds = THRESHOLDS_FILE,
    allow_protocol_mismatch: bool = False,
) -> int:
    """Compare results folder B against A and write the comparison as Markdown.

    Parameters
    ----------
    dir_a, dir_b : Path or str
        Results folders written by ``python -m bench run``: A the baseline, B the run
        judged against it.
    out : Path or str, optional
        File to write the Markdown to (its folder is created); default: stdout.
    thresholds : Path, str or Thresholds
        The regression thresholds, or a TOML file of them (default
        ``bench/compare_thresholds.toml``). Times there are in us, path errors in mm.
    allow_protocol_mismatch : bool
        Compare the timings of runs whose timing protocols differ (``protocol_mismatch``);
        default False: their accuracy only, and the output says why.

    Returns
    -------
    int
        1 when a change crosses a threshold (a regression), else 0.

    Raises
    ------
    ReportError
        When either folder is not a results folder.
    DataFileError
        When the thresholds file holds a value that is not a number where one is expected.
    """
    th = thresholds if isinstance(thresholds, Thresholds) else Thresholds.load(thresholds)
    a, b = read_results(dir_a), read_results(dir_b)
    changed = changed_scenarios(a, b)
    a, b = _without(a, changed), _without(b, changed)
    common = set(a.jobs["job_id"]) & set(b.jobs["job_id"])
    if not common:
        why = f" (changed scenario(s): {', '.join(sorted(changed))})" if changed else ""
        raise ReportError(
            f"{dir_a} and {dir_b} have no job in common{why}: nothing to compare, so no verdict"
        )
    text, regs = build(a, b, th, allow_protocol_mismatch)
    if changed:
        text += (
            "\nNot compared: scenario(s) "
            + ", ".join(f"`{n}`" for n in sorted(changed))
            + " changed between the runs (sha256 of the scenario file in meta.json): a changed "
            "scenario makes different jobs.\n"
        )
    if out is None:
        sys.stdout.write(text)
    else:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
    return 1 if regs else 0
