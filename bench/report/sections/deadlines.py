"""The deadline table: which solver a 1 kHz or 10 kHz controller can use.

Per profile, per QP size n (number of variables, the length of the steps' answers ``u``)
and per solver: the share of replay solves whose call finished within 10 us, 100 us and
1 ms and whose answer passed (``bench.results.metrics.deadline_shares``). Every solve counts
(every step of every repeat), so the tail decides, not the median.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from bench.results import metrics
from bench.results.reader import Results

from ..document import Heading, Para, Table
from ..formats import pct, us
from ..selection import run_title
from ..writer import Writer

if TYPE_CHECKING:
    from ..groups import SolverGroups

ANCHOR = "deadlines"


def qp_sizes(steps: pd.DataFrame) -> pd.Series:
    """n of each scenario of ``steps``: the longest answer ``u`` stored for it (every
    step of a scenario has the same variables; a failed step stores none)."""
    lengths = steps["u"].map(lambda u: 0 if u is None else len(u))
    return lengths.groupby(steps["scenario"], observed=True).max()


def frame(res: Results, profile: str) -> pd.DataFrame:
    """``deadline_shares`` of the replay steps of ``profile`` by n and solver, then over
    all n (``n`` = "all") when the run has several sizes."""
    st = res.replay(profile)
    if st.empty:
        return pd.DataFrame()
    st = st.assign(n=st["scenario"].map(qp_sizes(st)).astype(str))
    parts = [metrics.deadline_shares(st, by=("n", "solver"))]
    if st["n"].nunique() > 1:
        parts.append(metrics.deadline_shares(st.assign(n="all"), by=("n", "solver")))
    return pd.concat(parts, ignore_index=True)


def table(res: Results, profile: str, anchor: str) -> Table | None:
    """The deadline table of ``profile``: rows by n, then by share within 1 ms, 100 us
    and 10 us (most first), then solver."""
    df = frame(res, profile)
    if df.empty:
        return None
    cols = [metrics.deadline_column(d) for d in metrics.DEADLINES]
    order = sorted(df["n"].unique(), key=lambda n: (n == "all", int(n) if n != "all" else 0))
    df = df.assign(_n=df["n"].map({n: i for i, n in enumerate(order)}))
    df = df.sort_values(["_n", *cols[::-1], "solver"], ascending=[True, False, False, False, True])
    return Table(
        f"Deadlines, {run_title(res)}, profile {profile}: share of replay solves answered "
        "within the deadline and passed, per QP size n and solver",
        ["n", "solver", "solves", "within 10 us", "within 100 us", "within 1 ms"],
        [
            [str(r["n"]), str(r["solver"]), str(int(r["solves"]))] + [pct(r[c]) for c in cols]
            for _, r in df.iterrows()
        ],
        ["r", "l", "r", "r", "r", "r"],
        "A solve counts when its call time (what a user pays: `call_time`) is within the "
        "deadline and its answer passed (within the profile's tolerance of the reference); "
        "every step of every repeat is one solve, so a slow tail or a failure costs its "
        "share. 1 ms is a 1 kHz controller's whole step, 100 us a 10 kHz one's; n: number "
        "of variables of the QPs.",
        anchor=anchor,
    )


def section(w: Writer) -> None:
    """The report section after the solvers at a glance (``build.SECTIONS``)."""
    tables = [
        table(w.res, p, ANCHOR if i == 0 else f"{ANCHOR}-{p}") for i, p in enumerate(w.res.profiles)
    ]
    tables = [t for t in tables if t is not None]
    if not tables:
        return
    w.add(
        Heading(2, "Deadlines: which solver a 1 kHz or 10 kHz controller can use"),
        Para("Share of replay solves that finished within 10 us, 100 us and 1 ms and passed."),
        *tables,
    )


def _label(deadline: float) -> str:
    """10 us, 100 us, 1 ms."""
    return f"{deadline * 1e3:g} ms" if deadline >= 1e-3 else f"{deadline * 1e6:g} us"


def fastest_within(
    res: Results, profile: str, groups: "SolverGroups"
) -> dict[int, list[tuple[float, pd.Series | None]]]:
    """Per QP size n: per deadline of ``metrics.DEADLINES``, the fastest solver (least
    call p50) that passes every replay step at n and whose call p99 is within the deadline,
    as its pooled summary row (``findings.replay_by_solver``: times in s), None when no
    solver does. The exact solver is the yardstick, not a contender."""
    from ..findings import replay_by_solver
    from ..groups import EXACT

    st = res.replay(profile)
    if st.empty:
        return {}
    sizes = qp_sizes(st)
    out: dict[int, list[tuple[float, pd.Series | None]]] = {}
    for n in sorted(set(int(k) for k in sizes)):
        summ = replay_by_solver(res, profile, [s for s, k in sizes.items() if int(k) == n])
        if summ.empty:
            continue
        ok = summ[summ["passes_all"] & (summ["solver"].map(groups.group_of) != EXACT)]
        ok = ok.sort_values(["p50_call_time", "solver"])
        out[n] = []
        for d in metrics.DEADLINES:
            fit = ok[ok["p99_call_time"] <= d]
            out[n].append((d, fit.iloc[0] if len(fit) else None))
    return out


def summary_tables(res: Results, profile: str, groups: "SolverGroups") -> list[Table]:
    """The "which solver for my arm" tables: one short table per QP size n, a row per deadline with
    the fastest solver that meets it (``fastest_within``) and its call and native p50 and
    p99 (us), for a terminal (``--summary-only`` opens with them)."""
    out = []
    for n, rows in fastest_within(res, profile, groups).items():
        body = []
        for d, r in rows:
            if r is None:
                body.append([_label(d), "none", "", "", "", ""])
                continue
            body.append(
                [_label(d), str(r["solver"])]
                + [us(r[c]) for c in ("p50_call_time", "p99_call_time", "p50_time", "p99_time")]
            )
        out.append(
            Table(
                f"n = {n}, profile {profile}: fastest solver per deadline",
                ["deadline", "solver", "call p50", "call p99", "native p50", "native p99"],
                body,
                ["l", "l", "r", "r", "r", "r"],
                "Times in us per step. A solver meets a deadline when it passes every replay "
                "step at this n and its call p99 (the time a user pays per call) is within "
                "it; native: the library's own reported solve, else the compiled call.",
            )
        )
    return out
