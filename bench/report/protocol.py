"""The warnings at the top of a report whose timings were taken under load.

Two causes, both from the results folder: jobs run side by side (meta.json's
``timing_protocol.side_by_side`` > 1, i.e. ``--jobs N`` or ``--cluster local:N`` with
N > 1; ``bench.results.meta.protocol_of`` for folders written before it was recorded), and timing
jobs that started or ended on a loaded machine (jobs.parquet ``load_before`` /
``load_after``, the 1-minute load average, above the host's CPU count).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bench.results import meta
from bench.results.reader import Results

from .document import Block, Para


def loaded_jobs(res: Results) -> pd.DataFrame:
    """The timing jobs of ``res`` whose load average before or after the job was above
    the CPU count of their host (none for a ledger without the load columns)."""
    jobs = res.jobs
    if "load_before" not in jobs or "load_after" not in jobs or jobs.empty:
        return jobs.iloc[:0]
    hosts = meta.cluster_hosts(res.meta)
    default = res.meta.get("cpu_count")

    def cpus(host: object) -> float:
        n = hosts.get(str(host) if pd.notna(host) else "", {}).get("cpu_count", default)
        return float(n) if n else np.nan

    host = jobs["host"] if "host" in jobs else pd.Series("", index=jobs.index)
    limit = host.map(cpus)
    load = jobs[["load_before", "load_after"]].apply(pd.to_numeric, errors="coerce").max(axis=1)
    timing = jobs["timing"].fillna(False).astype(bool) if "timing" in jobs else True
    return jobs[timing & (load > limit)]


def warnings(res: Results) -> list[Block]:
    """The warning paragraphs (none when the timings were taken one job at a time on a
    machine that was not loaded)."""
    out: list[Block] = []
    tp = meta.protocol_of(res.meta)
    n = int(tp.get("side_by_side", 1))
    if n > 1:
        out.append(
            Para(
                f"**Warning: timings from {n} jobs run side by side** (`--jobs {n}` or "
                f"`--cluster local:{n}`): the jobs shared the CPUs, caches and memory "
                "bandwidth, so their times are slower and noisier than one job at a time "
                "(the ledger marks them timing=false). Rerun with one job at a time for "
                "timings; accuracy is unaffected."
            )
        )
    loaded = loaded_jobs(res)
    if len(loaded):
        peak = float(loaded[["load_before", "load_after"]].max(axis=1).max())
        out.append(
            Para(
                f"**Warning: {len(loaded)} of {int(res.jobs['timing'].fillna(False).sum())} "
                "timing jobs ran on a loaded machine** (1-minute load average before or after "
                f"the job above the host's CPU count, up to {peak:.1f}; jobs.parquet "
                "`load_before` / `load_after`): other processes competed for the CPUs, so "
                "those times are slower and noisier than on an idle machine."
            )
        )
    return out
