"""The report's batch-mode section: throughput of batched solving against per-call
solvers looping (``python -m bench batch --out RESULTS/batch``, ``bench.experiments.batch``).

Read from ``RESULTS/batch/throughput.csv`` when the results folder has one; the section is
left out otherwise. One table (per n and K: the network batched, its own loop, the best
looping per-call solver and the ratios; each mode's timing said in the text) and one figure
(QPs/s against K, a panel per n).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from ...errors import ReportError
from ...experiments.batch import (
    COLUMNS,
    GOALS_HEADER,
    HEADER,
    MODES,
    arena,
    goal_rows,
    goals,
    ratios,
    table_rows,
    with_defaults,
)
from ..document import Heading, Para, Table
from ..writer import Writer

#: where the section looks inside a results folder
THROUGHPUT = Path("batch") / "throughput.csv"
#: each mode's name in the table's columns (``HEADER``)
_LABEL = {
    "batched": "batched, arrays read",
    "materialised": "batched, every Solution read",
    "core": "compiled core",
    "loop": "looped",
    "compiled": "daqp compiled",
    "map": "CasADi map",
    "parallel": "proxsuite parallel",
}


def read(path: Path) -> pd.DataFrame:
    """``throughput.csv`` of ``python -m bench batch`` (a table from before the modes
    ``batched`` / ``materialised`` were split has its ``batched`` rows read as
    ``materialised``: they timed every Solution built).

    Raises
    ------
    ReportError
        When a column is missing (naming the file and the columns).
    """
    df = with_defaults(pd.read_csv(path))
    missing = [c for c in COLUMNS if c not in df.columns]
    if missing:
        raise ReportError(
            f"{path}: not a batch throughput table (no column(s) {', '.join(missing)}; "
            "expected the throughput.csv of `python -m bench batch`)"
        )
    modes = set(df["mode"])
    if "batched" in modes and "materialised" not in modes:
        # a table written before the batched modes were split: its "batched" rows timed
        # the call with every Solution built, what "materialised" times now
        df = df.assign(mode=df["mode"].replace({"batched": "materialised"}))
    return df


def figure(df: pd.DataFrame, network: str) -> Any:
    """QPs per second against K (log-log), one panel per n, on the lockstep workload (the
    first in the table when it has none): the batched entries (solid; thick: the network's
    arrays read), the network looped and every per-call solver looped (dashed)."""
    import matplotlib.pyplot as plt

    df = with_defaults(df)
    loads = sorted(set(df["workload"]))
    df = df[df["workload"] == ("lockstep" if "lockstep" in loads else loads[0])]
    ns = sorted(df["n"].unique())
    fig, axes = plt.subplots(1, len(ns), figsize=(3.6 * len(ns), 3.2), squeeze=False)
    for ax, n in zip(axes[0], ns):
        sub = df[df["n"] == n]
        for (name, mode, threads), g in sub.groupby(["solver", "mode", "threads"], sort=True):
            g = g.sort_values("k")
            batched = mode != "loop"
            ax.plot(
                g["k"],
                g["qps_per_s"],
                "-" if batched else "--",
                marker="o" if batched else ".",
                lw=2.2 if mode == "batched" else 1.0,
                label=f"{name} ({mode} x{threads})",
                gid=f"solver:{name}",
            )
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("K (QPs per call)")
        ax.set_title(f"n = {n}")
    axes[0][0].set_ylabel("throughput (QPs/s)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=3, bbox_to_anchor=(0.5, 1.12))
    fig.tight_layout()
    return fig


def section(w: Writer) -> None:
    """Add the section to the report writer ``w`` when its results
    folder holds ``batch/throughput.csv``."""
    path = Path(w.res.path) / THROUGHPUT
    if not path.is_file():
        return
    df = read(path)
    batched = df[df["mode"] != "loop"]
    if batched.empty:
        return
    network = str(batched["solver"].iloc[0])
    rt = ratios(df, network)
    rows = table_rows(rt)
    steps = int(df["steps"].iloc[0])
    threads = int(df[df["mode"] != "loop"]["threads"].max())
    head, cells = arena(df)
    w.add(
        Heading(2, "Batched solving: throughput"),
        Para(
            f"K episodes of one family advanced in lockstep ({steps} control steps each, the "
            "first untimed), each step's K QPs solved in one call: "
            f"`{network}` by its compiled `solve_batch` (numba threads: "
            f"{int(batched['threads'].max())}), the batched contenders of the arena below "
            "in their own batched forms, every other solver by the plain loop over "
            "`solve`. What each mode times: "
            + "; ".join(f"{_LABEL[m]}: {what}" for m, what in MODES.items())
            + ". ok: optimal and within the profile's tolerance of the reference (from the "
            "arrays, from the Solutions, from the best solver's Solutions). "
            f"From `{THROUGHPUT}` (`python -m bench batch`)."
        ),
        Table(
            "Throughput per n and K (QPs/s)",
            list(HEADER),
            rows,
            ["l", "r", "r", "r", "r", "r", "r", "l", "r", "r", "r", "r", "r"],
        ),
        Para(
            "The arena: every batched contender and loop on the same QPs, per workload "
            "(lockstep: slot k's QP follows its last; cold: the same QPs shuffled across "
            "slots and steps), QPs/s and in brackets the share of answers within the "
            "profile's tolerance of the reference; each column names its threads. Threading: "
            + "; ".join(sorted(set(df["wait_policy"].astype(str))))
            + ". CasADi's map reports no per-problem status (its answers are judged by "
            "distance alone); contenders missing from the table were not available to the run "
            "(its summary.md says why)."
        ),
        Table(
            "Arena: QPs/s (share within tolerance)", head, cells, ["l"] + ["r"] * (len(head) - 1)
        ),
        Para(
            "Goals, from this run's figures: the network's compiled step (its solve's "
            "compiled call) within 2x of DAQP's own C time per step (the daqp adapter's "
            "reported solve time), at the smallest K, warm (lockstep) and cold; the network's "
            f"batch at least the daqp compiled loop's QPs/s on {threads} threads at K = 4096, "
            "n = 7, both workloads."
        ),
        Table(
            "Goals: the network against the DAQP floor",
            list(GOALS_HEADER),
            goal_rows(goals(df, network, threads)),
            ["l", "l", "r", "r", "r", "r", "r", "l"],
        ),
    )
    w.figure(
        figure(df, network),
        "batch_throughput",
        "Throughput (QPs per second) against the batch size K, one panel per n: "
        f"`{network}` batched (solid; thick: its arrays read, thin: every Solution read "
        "and the compiled core) and every solver looping over the same QPs (dashed: "
        "whole calls).",
    )
