"""The report's section on generated scenario families (suites ``scale``, ``random``, ...).

For a results folder whose scenarios were generated (``scenarios.generate``; each one's
file is kept in the folder's ``scenarios/``), this section gives

- the families and their scenarios (n, obstacles, path kind);
- per family, the replay p50 call time (what a user pays) and success per solver at each n;
- call time p50 / p95 vs n (log-log), one line per solver: the fastest few at the largest
  n, the networks and the reference drawn in colour, every other solver as a thin grey line;
- success vs n: replay steps passed, and closed-loop runs free of collisions and fallbacks;
- a difficulty axis: success and time against the reference run's clearance margin, the
  bounds active at the reference answer per step, and the conditioning of A G^-1 A^T.

Nothing here is written for a results folder without generated scenarios.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pandas as pd

from bench.results import storage
from bench.results.reader import Results

from ..document import Heading, Para, Table
from ..formats import pct, us
from ..writer import Writer

NAME = re.compile(r"^(?P<family>.+?)(?:-n(?P<n>\d+))?-s(?P<seed>\d+)(?:-o\w+)?$")
HIGHLIGHT = 6  # fastest solvers drawn in colour in the vs-n figures, besides the networks


def scenario_info(res: Results) -> pd.DataFrame:
    """One row per generated scenario of the run: family, seed, n, obstacles, path kind."""
    import scenarios

    rows = []
    for name in res.scenario_names:
        f = storage.scenario_file(res.path, name)
        m = NAME.match(name)
        if m is None or not f.is_file():
            continue
        sc = scenarios.load(f)
        rows.append(
            {
                "scenario": name,
                "family": m["family"],
                "seed": int(m["seed"]),
                "n": sc.arm.n,
                "obstacles": len(sc.obstacles),
                "kind": sc.path.kind,
                "steps": sc.steps,
            }
        )
    return pd.DataFrame(rows)


def difficulty(res: Results) -> pd.DataFrame:
    """Per step of each replay sequence: active bounds at the reference answer and
    log10 of the condition number of A G^-1 A^T."""
    probs = storage.read_table(res.path, storage.PROBLEMS)
    if probs.empty:
        return pd.DataFrame(columns=["scenario", "step", "active", "log_cond"])
    probs = probs[(probs["source"] == storage.REFERENCE) & (probs["mode"] == "replay")]
    rows = []
    r: Any  # one row of the problems table
    for r in probs.itertuples(index=False):
        n, m = int(r.n), int(r.m)
        A = np.asarray(r.A, dtype=float).reshape(m, n)
        G = np.asarray(r.G, dtype=float)
        M = (A / G) @ A.T
        u = np.asarray(r.u_ref, dtype=float)
        lb, ub = np.asarray(r.lb, dtype=float), np.asarray(r.ub, dtype=float)
        tol = 1e-9 * max(1.0, float(np.abs(np.concatenate([lb, ub])).max()))
        active = int(((u <= lb + tol) | (u >= ub - tol)).sum()) if len(u) else -1
        rows.append(
            {
                "scenario": r.scenario,
                "step": int(r.step),
                "active": active,
                "log_cond": float(np.log10(np.linalg.cond(M))) if m else 0.0,
            }
        )
    return pd.DataFrame(rows)


def _highlighted(table: pd.DataFrame, networks: tuple[str, ...]) -> list[str]:
    """The fastest solvers at the largest n (by p50), then the ``networks`` and the
    reference."""
    top = table[table["n"] == table["n"].max()].sort_values("p50_time")
    names = [s for s in top["solver"] if s not in networks and s != storage.REFERENCE]
    keep = names[:HIGHLIGHT] + [s for s in networks if s in set(table["solver"])]
    return keep + ([storage.REFERENCE] if storage.REFERENCE in set(table["solver"]) else [])


def by_n(res: Results, info: pd.DataFrame, mode: str = "replay") -> pd.DataFrame:
    """Per (family, n, solver): medians over the family's scenarios at that n of the
    p50 / p95 call time (s, what a user pays per step: ``bench.results.metrics.call_time``) and
    the mean success rate."""
    s = res.summary
    s = s[s["mode"] == mode].merge(info[["scenario", "family", "n"]], on="scenario")
    if s.empty:
        return s
    return (
        s.groupby(["family", "n", "solver"], observed=True)
        .agg(
            p50_time=("p50_call_time", "median"),
            p95_time=("p95_call_time", "median"),
            success=("success_rate", "mean"),
        )
        .reset_index()
    )


def closed_loop_by_n(res: Results, info: pd.DataFrame) -> pd.DataFrame:
    """Per (family, n, solver): the fraction of closed-loop runs with no collision and no
    fallback step."""
    runs = res.closed_loop(table="runs").merge(info[["scenario", "family", "n"]])
    if runs.empty:
        return runs
    runs = runs.assign(clean=(runs["collisions"] == 0) & (runs["fallbacks"] == 0))
    return runs.groupby(["family", "n", "solver"], observed=True)["clean"].mean().reset_index()


def section(w: Writer) -> None:
    """Add the families section to report writer ``w``; nothing when the run has no
    generated scenario."""
    res: Results = w.res
    info = scenario_info(res)
    if info.empty:
        return
    w.add(
        Heading(2, "Scenario families"),
        Para(
            "Scenarios generated from the families in `scenarios/data/families/` "
            "(`scenarios.generate(family, seed, n=...)`); each one's file is kept in the results "
            "folder's `scenarios/`, and closed-loop jobs that collided, fell back or ended off "
            "the path wrote theirs to `reproducers/`."
        ),
    )
    fam = (
        info.groupby("family")
        .agg(
            scenarios=("scenario", "count"),
            n=("n", lambda x: ", ".join(map(str, sorted(set(x))))),
            obstacles=("obstacles", lambda x: f"{min(x)}-{max(x)}"),
            kinds=("kind", lambda x: ", ".join(sorted(set(x)))),
            steps=("steps", lambda x: f"{min(x)}-{max(x)}"),
        )
        .reset_index()
    )
    w.add(
        Table(
            "Families in this run",
            list(fam.columns),
            [[str(v) for v in r] for r in fam.itertuples(index=False)],
        )
    )
    table = by_n(res, info)
    clean = closed_loop_by_n(res, info)
    for family, t in table.groupby("family"):
        ns = sorted(t["n"].unique())
        rows = []
        for solver, g in t.groupby("solver"):
            cells = []
            for n in ns:
                r = g[g["n"] == n]
                cells.append(
                    "-" if r.empty else f"{us(r['p50_time'].iloc[0])} / {pct(r['success'].iloc[0])}"
                )
            c = clean[(clean["family"] == family) & (clean["solver"] == solver)]
            cells.append(pct(c["clean"].mean()) if len(c) else "-")
            rows.append([f"`{solver}`", *cells])
        order = t[t["n"] == max(ns)].set_index("solver")["p50_time"]
        rows.sort(key=lambda r: float(order.get(r[0].strip("`"), np.inf)))
        w.add(
            Table(
                f"Family {family}: replay p50 call time (us) / steps passed, per n; closed-loop "
                "runs without collision or fallback (all n)",
                ["solver", *[f"n = {n}" for n in ns], "clean closed loops"],
                rows,
                note="medians over the family's seeds at each n; sorted by p50 at the largest n",
            )
        )
    _figures(w, table, clean)
    _difficulty(w, res, info)


def _figures(w: Writer, table: pd.DataFrame, clean: pd.DataFrame) -> None:
    import matplotlib.pyplot as plt

    for family, t in table.groupby("family"):
        if t["n"].nunique() < 2:
            continue
        keep = _highlighted(t, w.res.networks)
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.8))
        for solver, g in t.groupby("solver"):
            g = g.sort_values("n")
            style = (
                dict(w.styles.get(solver, {}), lw=1.6, label=solver)
                if solver in keep
                else dict(color="0.8", lw=0.7, label=None)
            )
            axes[0].loglog(g["n"], g["p50_time"] * 1e6, **style)
            axes[1].loglog(g["n"], g["p95_time"] * 1e6, **style)
            c = clean[(clean["family"] == family) & (clean["solver"] == solver)].sort_values("n")
            axes[2].semilogx(c["n"], c["clean"] * 100, **style)
        for ax, title in zip(
            axes, ("p50 call time (us)", "p95 call time (us)", "clean closed loops (%)")
        ):
            ax.set_xlabel("joints n")
            ax.set_title(title)
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xticks(sorted(t["n"].unique()))
            ax.get_xaxis().set_major_formatter(plt.matplotlib.ticker.ScalarFormatter())
            ax.get_xaxis().set_minor_formatter(plt.matplotlib.ticker.NullFormatter())
        axes[0].legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        w.figure(
            fig,
            f"family_{family}_vs_n",
            f"Family {family}: replay call time p50 and p95 vs n (log-log, medians over seeds) "
            "and the share of closed-loop runs without collision or fallback. In colour: the "
            f"{HIGHLIGHT} fastest at the largest n, the networks and the reference; grey: the "
            "rest.",
        )
        plt.close(fig)


def _difficulty(w: Writer, res: Results, info: pd.DataFrame) -> None:
    d = difficulty(res)
    if d.empty:
        return
    steps = res.replay()
    ps = (
        steps.groupby(["scenario", "solver", "step"], observed=True)
        .agg(passed=("passed", "all"), native_time=("native_time", "median"))
        .reset_index()
        .merge(d, on=["scenario", "step"])
    )
    ps = ps[ps["solver"] != storage.REFERENCE]
    w.add(Heading(3, "Difficulty axis"))
    for col, label, bins in (
        ("active", "bounds active at the reference answer", [-0.5, 0.5, 1.5, 2.5, 4.5, 100]),
        ("log_cond", "log10 cond(A G^-1 A^T)", [-1, 1, 2, 3, 4, 6, 20]),
    ):
        ps["bin"] = pd.cut(ps[col], bins)
        g = ps.groupby("bin", observed=True)
        rows = [
            [
                str(b),
                str(int(x["step"].size)),
                pct(x["passed"].mean()),
                us(x["native_time"].median()),
            ]
            for b, x in g
        ]
        w.add(
            Table(
                f"Replay steps of every solver but the reference, by {label}",
                [label, "solver-steps", "passed", "p50 native time (us)"],
                rows,
            )
        )
    src = res.replay(table="runs")
    src = src[src["solver"] == storage.REFERENCE].merge(info[["scenario", "n"]])
    cl = res.closed_loop(table="runs")
    cl = cl[cl["solver"] != storage.REFERENCE]
    if src.empty or cl.empty:
        return
    margin = src.set_index("scenario")["min_clearance"]
    cl = cl.assign(margin=cl["scenario"].map(margin))
    cl["bin"] = pd.cut(
        cl["margin"] * 1e3,
        [-np.inf, 0, 10, 20, 40, np.inf],
        labels=["below 0", "0 to 10", "10 to 20", "20 to 40", "above 40"],
    )
    rows = [
        [
            str(b),
            str(int(x["scenario"].nunique())),
            pct(((x["collisions"] == 0) & (x["fallbacks"] == 0)).mean()),
            pct((x["collisions"] > 0).mean()),
        ]
        for b, x in cl.groupby("bin", observed=True)
    ]
    w.add(
        Table(
            "Closed loops of every solver but the reference, by the reference run's least "
            "clearance (mm; below 0: even the reference collides)",
            ["reference clearance (mm)", "scenarios", "clean", "with collisions"],
            rows,
        )
    )


__all__ = ["by_n", "closed_loop_by_n", "difficulty", "scenario_info", "section"]
