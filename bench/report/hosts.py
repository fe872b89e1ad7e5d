"""Which machines the timings came from: the report says so when they are not one CPU model.

A run on a Dask cluster (bench.run.executors.dask) may time its jobs on hosts of different CPU
models; a ranking that pools them compares machines as much as solvers. jobs.parquet
gives each job's ``host``, meta.json's ``cluster.hosts`` (and each resume's) its CPU model.
"""

from __future__ import annotations

import pandas as pd

from bench.results.meta import cluster_hosts
from bench.results.reader import Results

from .document import Block, Para, Table


def timing_cpu_models(res: Results) -> pd.DataFrame:
    """The done timing jobs per CPU model: columns ``cpu_model``, ``hosts`` (comma-separated
    names), ``jobs`` (count) and ``solvers`` (comma-separated names); one row per model.

    Jobs whose host meta.json does not describe count under the model ``unknown``; a
    results folder written before jobs.parquet had ``host`` counts as its one machine.
    """
    jobs = res.jobs
    done = jobs[(jobs["outcome"] == "done") & jobs["timing"].fillna(False).astype(bool)]
    hosts = cluster_hosts(res.meta)
    host_col = (
        done["host"].fillna("").astype(str)
        if "host" in done
        else pd.Series("", index=done.index, dtype=str)
    )
    if len(hosts) == 1:  # one machine described: every job ran on it (old folders too)
        ((only, _),) = hosts.items()
        host_col = host_col.where(host_col != "", only)
    model = host_col.map(lambda h: str(hosts.get(h, {}).get("cpu_model") or "unknown"))
    frame = pd.DataFrame({"cpu_model": model, "host": host_col, "solver": done["solver"]})
    rows = [
        {
            "cpu_model": m,
            "hosts": ", ".join(sorted(set(g["host"]))),
            "jobs": len(g),
            "solvers": ", ".join(sorted(set(g["solver"]))),
        }
        for m, g in frame.groupby("cpu_model", sort=True)
    ]
    return pd.DataFrame(rows, columns=["cpu_model", "hosts", "jobs", "solvers"])


def mixed_cpu_blocks(res: Results) -> list[Block]:
    """A warning and a table when the timing jobs ran on more than one CPU model; else []."""
    models = timing_cpu_models(res)
    if len(models) <= 1:
        return []
    return [
        Para(
            f"Warning: the timings of this run come from {len(models)} CPU models (table "
            "below). The rankings pool them: compare two solvers' times only when they were "
            "timed on the same model (jobs.parquet `host` gives each job's machine)."
        ),
        Table(
            "Timing jobs per CPU model",
            ["CPU model", "hosts", "timing jobs", "solvers"],
            [
                [str(r.cpu_model), str(r.hosts), str(r.jobs), str(r.solvers)]
                for r in models.itertuples()
            ],
            ["l", "l", "r", "l"],
        ),
    ]
