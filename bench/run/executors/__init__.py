"""Executors: where a run's jobs and replay sources are computed.

``bench.run.runner.Runner`` owns the plan's bookkeeping (the results folder, meta.json, the
ledger, resume, the progress bar) and hands the work still to do to one executor:
``executor.execute(pending, record)``. ``pending`` holds the jobs without a ledger row and
the replay sources not yet stored; the executor computes them where it runs them and calls
``record`` once per job as it ends (done or not: ``crashed``, ``timed_out``, ``error``, or
the outcome of its scenario's failed source). ``record`` writes the job's parts and then
its ledger row, so an executor never writes a job's files itself; it writes the replay
sources it makes (``bench.run.sources.write_source``), problems last.

Two executors: ``bench.run.executors.local.LocalExecutor`` (forked worker processes on this
host, the default) and ``bench.run.executors.dask.DaskExecutor`` (tasks on a Dask cluster,
docs/DISTRIBUTED.md).
"""

from __future__ import annotations

import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Protocol

from bench.plan.scenario_api import ScenarioAPI
from bench.plan.suites import Job
from bench.run.sources import SourceFailed
from bench.run.worker import JobResult, JobSettings, QPSequence

#: the host name of this process, recorded in jobs.parquet's ``host`` for the jobs it ran
#: itself (forked workers) or could not start (a failed replay source)
HOST = socket.gethostname()


class Record(Protocol):
    """Record one finished job: its parts (``payload``; none unless done), then its ledger
    row. ``wall`` in s; ``pid``, ``host`` and ``worker`` say where it ran (jobs.parquet)."""

    def __call__(
        self,
        job: Job,
        outcome: str,
        message: str,
        wall: float,
        payload: JobResult | None,
        pid: int,
        host: str,
        worker: str,
        /,
    ) -> None: ...


def record_unrun(record: Record, job: Job, failure: SourceFailed) -> None:
    """The ledger row of a job that could not start: its replay source failed."""
    record(job, failure.outcome, str(failure), 0.0, None, 0, HOST, "none")


@dataclass
class Pending:
    """The work a run has left: jobs in planned order, and the scenarios whose replay
    source is to be made (in the order the jobs need them; the stored ones are already in
    ``RunContext.sequences``)."""

    jobs: list[Job]
    sources: list[str] = field(default_factory=list)


@dataclass
class RunContext:
    """What a run gives its executor (``Executor.bind``), shared for the run's length.

    ``sequences`` maps each scenario to its replay sequence; the executor adds those of
    the sources it makes. ``timeout`` is the per-job time limit (s), also a source's.
    """

    out: Path
    api: ScenarioAPI
    scenarios: dict[str, Any]
    sequences: dict[str, QPSequence]
    settings: JobSettings
    timeout: float
    parallel: int
    interleave: bool
    log: Callable[[str], None]
    #: show what runs now beside the progress bar (a job id)
    show: Callable[[str], None]


class Executor(Protocol):
    """Runs a run's pending work (module docstring); one executor serves one run."""

    def bind(self, ctx: RunContext) -> None:
        """Take the run's context; a ``RunError`` when this executor cannot run it."""
        ...

    def open(self) -> None:
        """Start or reach what runs the jobs (before the folder is locked); RunError if not."""
        ...

    def close(self) -> None:
        """Release what ``open`` started (always called, also after a failed ``open``)."""
        ...

    def timing(self) -> bool:
        """Whether the jobs are timing jobs (one at a time per host) or accuracy-only."""
        ...

    def side_by_side(self) -> int:
        """How many jobs run at once on one host (meta.json's ``timing_protocol``)."""
        ...

    def timing_notes(self) -> list[str]:
        """meta.json's ``timing_notes``: how this executor took the times."""
        ...

    def cluster_meta(self) -> dict[str, Any]:
        """meta.json's ``cluster``: the engine, its workers and the hosts they ran on; the
        same dict for the whole run, brought up to date by ``settle``."""
        ...

    def settle(self) -> None:
        """Before meta.json's last write: describe what joined during the run."""
        ...

    def execute(self, pending: Pending, record: Record) -> None:
        """Make ``pending.sources`` and run ``pending.jobs``, calling ``record`` once per
        job as it ends; a job whose source failed is recorded with the source's outcome."""
        ...

    def abort(self) -> None:
        """Ctrl-C / SIGTERM: stop the work in flight (its results are lost)."""
        ...
