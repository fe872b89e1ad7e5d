"""``python -m bench dask-scaling``: what the Dask path costs and gains on this machine.

Two measurements, each a real ``python -m bench run`` in a subprocess (fresh results
folders under ``--out``), timed by wall clock around the whole command and by the run's
own summary line (``N jobs: ... in T s``: from the results folder's creation to its last
ledger row, without the cluster's start and stop):

- scaling: ``--suite SUITE --accuracy-only`` (and any ``bench run`` options given after
  ``--``) on ``--cluster local:1`` and on
  ``local:N`` (default 2); the ratio of their wall times (the issue's target: <= 0.6 on 2
  workers). Default suite ``random`` when it exists, else ``paper`` (a stand-in: many
  accuracy-only jobs of the same character);
- overhead: the ``quick`` suite (timing jobs) by the local runner and on ``--cluster
  local:1``; the difference of their run times per job, the same for the run time spent
  outside the jobs (run time minus the sum of the ledger's ``wall_time``: dispatch,
  transfers, writing; less sensitive to the machine's load), and the cluster's start +
  stop (whole-command time minus run time, less the local runner's own).

Each row also gives the client's own CPU time (the ``bench run`` process, all its threads,
without its children: the cluster's workers and nannies), which bounds the scaling when
the client cannot keep the workers busy. Prints one Markdown table and the machine's load
averages before and after; ``--out DIR`` keeps the results folders (default: a temporary
folder, removed).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

from bench.plan.suites import SUITES
from bench.results import storage

from ..arguments import OneLineParser
from ..arguments import number as _number

#: most local workers to scale to: one process each on this machine
MAX_WORKERS = 256
_SUMMARY = re.compile(r"(\d+) jobs(?: \(\d+ already done\))?: (.*) in ([0-9.]+) s -> ")
_CPU = re.compile(r"^client cpu ([0-9.]+) s$", re.M)
#: ``python -m bench`` that says, last, the CPU time its own process used (s)
_CLIENT = (
    "import atexit, sys, time\n"
    "atexit.register(lambda: print(f'client cpu {time.process_time():.3f} s', file=sys.stderr))\n"
    "from bench.cli.main import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)


def timed_run(args: list[str], out: Path) -> tuple[float, float, int, str, float, float]:
    """Run ``python -m bench run ARGS --out OUT --quiet``; (command s, run s, jobs, outcomes,
    the sum of the ledger's per-job ``wall_time`` s, the client process's CPU s).

    Raises
    ------
    RuntimeError
        When the command fails or prints no summary line.
    """
    cmd = [sys.executable, "-c", _CLIENT, "run", *args, "--out", str(out), "--quiet"]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    took = time.monotonic() - t0
    m = _SUMMARY.search(proc.stderr)
    cpu = _CPU.search(proc.stderr)
    if proc.returncode != 0 or m is None or cpu is None:
        tail = proc.stderr.strip().splitlines()[-1:] or [""]
        raise RuntimeError(f"`{' '.join(cmd)}` failed (exit {proc.returncode}): {tail[0]}")
    jobs_wall = float(storage.read_table(out, storage.JOBS)["wall_time"].sum())
    return took, float(m.group(3)), int(m.group(1)), m.group(2), jobs_wall, float(cpu.group(1))


def main(argv: Sequence[str] | None = None) -> int:

    default_suite = "random" if "random" in SUITES else "paper"
    p = OneLineParser(prog="python -m bench dask-scaling", description=__doc__)
    p.add_argument(
        "--suite", choices=list(SUITES), default=default_suite, help=f"default {default_suite}"
    )
    p.add_argument(
        "--workers",
        type=_number(int, lambda v: 2 <= v <= MAX_WORKERS, f"an integer in 2..{MAX_WORKERS}"),
        default=2,
        help=f"N of local:N, 2..{MAX_WORKERS} (default 2; local:1 is the baseline)",
    )
    p.add_argument(
        "--repeats",
        type=_number(int, lambda v: v >= 1, "a positive integer"),
        default=1,
        help="passes per replay job (default 1)",
    )
    p.add_argument("--out", type=Path, default=None, help="keep the results folders here")
    p.add_argument(
        "run_args",
        nargs=argparse.REMAINDER,
        help="after --: more `bench run` options for the scaling runs (e.g. -- --mode replay)",
    )
    args = p.parse_args(list(argv) if argv is not None else None)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        base = args.out or Path(tmp)
        rows = []
        more = [a for a in args.run_args if a != "--"]
        extra = ["--suite", args.suite, "--repeats", str(args.repeats), "--accuracy-only", *more]
        for n in (1, args.workers):
            rows.append(
                (
                    f"{args.suite}, local:{n}",
                    *timed_run([*extra, "--cluster", f"local:{n}"], base / f"scaling-{n}"),
                )
            )
        rows.append(("quick, local runner", *timed_run(["--suite", "quick"], base / "quick-local")))
        rows.append(
            (
                "quick, local:1",
                *timed_run(["--suite", "quick", "--cluster", "local:1"], base / "quick-dask"),
            )
        )
    load_after = os.getloadavg()
    print("| run | command s | run s | jobs | sum of job walls s | client CPU s | outcomes |")
    print("|:--|--:|--:|--:|--:|--:|:--|")
    for name, took, run, jobs, outcomes, walls, cpu in rows:
        print(
            f"| {name} | {took:.1f} | {run:.1f} | {jobs} | {walls:.1f} | {cpu:.1f} | {outcomes} |"
        )
    one, many, local, dask = rows
    print(
        f"\nscaling {args.suite}, local:{args.workers} / local:1: command "
        f"{many[1] / one[1]:.2f}, run {many[2] / one[2]:.2f} (target <= 0.6)"
    )
    per_job = (dask[2] - local[2]) / dask[3]
    # run time not spent inside jobs: dispatch, transfers, writing (the replay source's
    # computation is in both): less sensitive to the machine's load than the run times
    outside = ((dask[2] - dask[5]) - (local[2] - local[5])) / dask[3]
    start_stop = (dask[1] - dask[2]) - (local[1] - local[2])
    print(
        f"overhead of the Dask path on quick, per job: {per_job * 1e3:+.0f} ms of run time, "
        f"{outside * 1e3:+.0f} ms outside the jobs; cluster start + stop {start_stop:.1f} s"
    )
    print(
        "load average (1, 5, 15 min) before "
        + ", ".join(f"{x:.2f}" for x in load_before)
        + "; after "
        + ", ".join(f"{x:.2f}" for x in load_after)
    )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
