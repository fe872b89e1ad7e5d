"""Run the benchmark's jobs on a Dask distributed cluster instead of forked local workers.

``python -m bench run ... --cluster local:N`` starts a Dask ``LocalCluster`` of N
single-threaded worker processes on this machine; ``--scheduler ADDRESS`` connects to a
running cluster (docs/DISTRIBUTED.md: ``dask scheduler`` / ``dask worker`` by hand, or
``dask-jobqueue`` on a batch system). This executor (``bench.run.executors.Executor``) runs
the jobs and the replay sources; everything else is the run's (``bench.run.runner.Runner``):
the results folder, its meta.json, the ledger, resume, the progress bar.

Semantics, the same as the local executor's:

- one job = one Dask task (``run_task``), which calls ``bench.run.worker.run_job`` in the
  worker process; the client writes each finished job's parts atomically, then its ledger
  row, as the task's result arrives, so a client killed at any moment keeps every
  finished job and ``--resume`` (with this or another cluster, or the local runner) runs
  the rest exactly once;
- the replay source of each scenario is computed once, as a task (``run_source``, under
  the job time limit) on a worker, side by side with the other scenarios' sources and
  jobs; the client writes its rows as the local executor does (``bench.run.sources.write_source``)
  and then submits a small task (``_shared_of``, from those rows, not from the source
  task) that makes the scenario's shared data, which the jobs take as a dependency (other
  workers copy it; should every copy die with its worker the scheduler recomputes that
  small task, never the source). On resume the stored sources are read back by the client.
  A source that fails records its scenario's jobs unrun, with the local runner's outcome
  and message;
- the per-job time limit is enforced inside the worker by ``faulthandler``'s watchdog
  thread (a C thread: it fires even when a library holds the GIL), which dumps the stack
  to the worker's log and ends the process; the nanny restarts the worker;
- a job whose worker dies (crash, ``os._exit``, the watchdog) is recorded once,
  ``timed_out`` when it had run for the time limit and ``crashed`` otherwise, and never
  retried: the scheduler's ``allowed-failures`` is set to 0 (the task errs with
  ``KilledWorker`` at the first death). The client gives the cluster at most one job per
  worker thread at a time, so no other job waits on a worker that dies;
- timing jobs (the default) need the worker resource ``timing=1``: with one such worker
  per host they run one at a time per host. ``--accuracy-only`` (or ``local:N`` with N >
  1: N workers on one host) sends jobs to any worker and marks their ledger rows
  ``timing = false``. A timing run refuses a cluster with two timing workers on one host
  or a worker with more than one thread (the watchdog and crash isolation are per
  process).

jobs.parquet records each job's host and Dask worker address (``host``, ``worker``,
``worker_pid``); meta.json's ``cluster`` the engine, scheduler, dashboard, Dask versions,
worker counts and, per host, the CPU model and count.
"""

from __future__ import annotations

import faulthandler
import gc
import logging
import os
import socket
import sys
import tempfile
import time
import traceback
import uuid
from dataclasses import dataclass
from typing import Any

import solvers
from bench.errors import OptionError, RunError
from bench.plan.scenario_api import ScenarioAPI
from bench.plan.suites import Job
from bench.results import meta, storage
from bench.run import worker
from bench.run.executors import Pending, Record, RunContext, record_unrun
from bench.run.executors.local import TIMING_NOTES
from bench.run.sources import SourceFailed, source_frames, stored_sequence, write_source

#: the worker resource a timing job holds while it runs (one per host: docs/DISTRIBUTED.md)
TIMING_RESOURCE = "timing"
#: the event topic on which each task says where and when it started
START_TOPIC = "bench-job-start"
#: a worker death this close to the time limit (s) is the watchdog's: ``timed_out``
TIMEOUT_SLACK = 0.5
#: s for which the client reuses the scheduler's list of workers while dispatching (one
#: round trip per task otherwise; a death makes it ask again at once)
WORKERS_MAX_AGE = 1.0


DASK_TIMING_NOTES = [
    "Dask: each job is one task in a single-threaded Dask worker process (reused for the "
    "following jobs, restarted by its nanny after a crash or time-out); timing jobs hold the "
    "worker resource timing=1 (one such worker per host: one timing job at a time per host); "
    "jobs of an accuracy-only run go to any worker, side by side, and are marked timing=false",
    "Dask: the worker's event loop (heartbeats, data transfers) shares the process with the "
    "timed passes; gc.collect() then gc.freeze() before each job (what the worker holds is "
    "not scanned by the collections before the timed passes, as after the local fork)",
]


@dataclass(frozen=True)
class ClusterOptions:
    """Which Dask cluster runs the jobs.

    Attributes
    ----------
    local_workers : int or None
        N of ``--cluster local:N``: start a LocalCluster of N single-threaded workers.
    scheduler : str or None
        ``--scheduler ADDRESS``: connect to a running cluster (exclusive with the above).
    connect_timeout : float
        s to wait for the scheduler (and, for a timing run, a timing worker) before the
        run gives up with a one-line error.
    accuracy_only : bool
        Send jobs to any worker, side by side, and mark them ``timing = false``.
    """

    local_workers: int | None = None
    scheduler: str | None = None
    connect_timeout: float = 10.0
    accuracy_only: bool = False

    def __post_init__(self) -> None:
        if (self.local_workers is None) == (self.scheduler is None):
            raise OptionError("give exactly one of local_workers and scheduler")
        if self.local_workers is not None and self.local_workers < 1:
            raise OptionError.must_be("local_workers", self.local_workers, ">= 1")

    @property
    def timing(self) -> bool:
        """Whether jobs are timing jobs: not accuracy-only, and not N > 1 local workers."""
        return not self.accuracy_only and (self.local_workers or 1) == 1


def probe_scheduler(address: str, timeout: float) -> None:
    """Connect to ``address`` and ask its identity as Dask does, all within ``timeout`` s.

    ``distributed.Client(timeout=...)`` bounds the TCP connection only: a server that
    accepts it and never speaks Dask held the client forever. This bounds the whole
    exchange, so such an address fails like an unreachable one.

    Raises
    ------
    TimeoutError
        No Dask reply within ``timeout`` s.
    OSError
        The connection failed (refused, unreachable).
    ValueError
        ``address`` is not a Dask address.
    """
    import asyncio

    from distributed.comm import connect

    async def ask() -> None:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            reply = await comm.read()
        finally:
            comm.abort()
        if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
            raise OSError(f"{address} answered, but not as a Dask scheduler")

    try:
        asyncio.run(asyncio.wait_for(ask(), timeout))
    except asyncio.TimeoutError:
        raise TimeoutError(f"no Dask reply from {address} within {timeout:g} s") from None


# ---------------------------------------------------------------- on the workers


@dataclass(frozen=True)
class Shared:
    """What every job of one scenario needs: scattered once to the workers."""

    scenario: Any
    sequence: worker.QPSequence


_STDOUT_MOVED = False
_WATCHDOG_FILE: Any = None


def describe_worker() -> dict[str, Any]:
    """This worker process's host, CPU, Python and git commit (meta.json's hosts)."""
    import dask

    return {
        "hostname": socket.gethostname(),
        "pid": os.getpid(),
        **meta.host_info(),
        "python": sys.version.split()[0],
        "dask": dask.__version__,
        "git_commit": meta.git_state()["git_commit"],
    }


def _in_worker(
    task_id: str, timeout: float, fn: Any, *args: Any
) -> tuple[str, Any, dict[str, Any]]:
    """Run ``fn(*args)`` in this Dask worker process under the watchdog: ``("ok", its
    result, where)`` or ``("error", traceback text, where)``; ``where`` holds the task's
    id, host, worker address, pid, watchdog log and wall time (s). A start event on
    ``START_TOPIC`` tells the client where and when it began. Past ``timeout`` s the
    watchdog ends the process (see module docs)."""
    global _STDOUT_MOVED, _WATCHDOG_FILE
    from distributed import get_worker

    t0 = time.perf_counter()
    w = get_worker()
    where: dict[str, Any] = {
        "job_id": task_id,
        "host": socket.gethostname(),
        "worker": w.address,
        "pid": os.getpid(),
        "watchdog_log": os.path.join(tempfile.gettempdir(), f"bench-watchdog-{os.getpid()}.log"),
    }
    w.log_event(START_TOPIC, where)
    if not _STDOUT_MOVED:  # library chatter goes to stderr, as in the local runner
        try:
            sys.stdout.flush()
            os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        _STDOUT_MOVED = True
    # As the local runner's gc.freeze() before fork: what the worker holds (Dask, the
    # libraries, the shared data, what earlier jobs left) moves to the permanent
    # generation, so the collections before timed passes scan only this job's objects
    # (a full one costs 0.1-0.2 s here). Never unfrozen: what is frozen lives on anyway.
    gc.collect()
    gc.freeze()
    if _WATCHDOG_FILE is None:  # the stacks of a task killed at its time limit go here
        _WATCHDOG_FILE = open(where["watchdog_log"], "a")
    faulthandler.dump_traceback_later(timeout, exit=True, file=_WATCHDOG_FILE)
    try:
        payload: tuple[str, Any] = ("ok", fn(*args))
    except BaseException:  # noqa: BLE001 - everything goes back to the client as text
        payload = ("error", traceback.format_exc(limit=20))
    finally:
        faulthandler.cancel_dump_traceback_later()
    where["wall"] = time.perf_counter() - t0
    return payload[0], payload[1], where


def run_task(
    job: Job,
    api: ScenarioAPI,
    shared: Shared,
    settings: worker.JobSettings,
    timeout: float,
    solver_cls: type[solvers.Solver],
) -> tuple[str, Any, dict[str, Any]]:
    """One job in a Dask worker process: ``("ok", JobResult, where)`` or ``("error",
    traceback text, where)`` (``_in_worker``).

    ``solver_cls`` is registered here under the job's solver name when the worker does
    not know that name (solvers registered at run time in the client, such as tests'
    fakes; a worker's own registration wins).
    """
    if job.solver not in solvers.available():
        solvers.register(solver_cls, name=job.solver)
    return _in_worker(
        job.job_id, timeout, worker.run_job, job, api, shared.scenario, shared.sequence, settings
    )


def run_source(
    name: str, api: ScenarioAPI, scenario: Any, timeout: float
) -> tuple[str, Any, dict[str, Any]]:
    """The replay source of scenario ``name`` in a Dask worker process (the reference's
    closed loop, under the job time limit as in the local runner): ``("ok", its rows per
    table (bench.run.sources.source_frames), where)`` or ``("error", traceback text, where)``.
    The client writes the rows; ``_shared_of`` turns them into the jobs' shared data."""
    return _in_worker(storage.source_key(name), timeout, source_frames, api, name, scenario)


def _shared(data: Shared) -> Shared:
    """The task whose result is a scenario's shared data read back by the client (resume)."""
    return data


def _shared_of(source: tuple[str, Any, dict[str, Any]], scenario: Any) -> Shared | None:
    """The task whose result is a scenario's shared data, from its source task's result
    (None when the source failed: no job depends on it then). The sequence is the one a
    resume reads back from the written rows (``bench.run.sources.stored_sequence``)."""
    status, frames, _ = source
    return Shared(scenario, stored_sequence(frames)) if status == "ok" else None


def _configure_scheduler(dask_scheduler: Any) -> dict[str, Any]:
    """On the scheduler: a task whose worker dies errs at once (no retry)."""
    dask_scheduler.allowed_failures = 0
    return {"allowed_failures": dask_scheduler.allowed_failures}


# ---------------------------------------------------------------- on the client


def check_workers(workers: dict[str, dict[str, Any]], timing: bool) -> None:
    """Refuse a cluster that would make the results dishonest (module docs).

    Parameters
    ----------
    workers : dict
        Address -> the scheduler's description of each worker (``nthreads``, ``host``,
        ``resources``), as ``Client.scheduler_info()["workers"]``.
    timing : bool
        Whether the run's jobs are timing jobs.

    Raises
    ------
    RunError
        A worker with more than one thread; for a timing run, a host with more than one
        worker holding the timing resource.
    """
    threads = {a: w.get("nthreads", 1) for a, w in workers.items()}
    multi = sorted(a for a, n in threads.items() if n != 1)
    if multi:
        raise RunError(
            f"Dask worker {multi[0]} has {threads[multi[0]]} threads; start workers with "
            "--nthreads 1 (the time limit and crash isolation are per process)"
        )
    if timing:
        per_host: dict[str, int] = {}
        for w in workers.values():
            if w.get("resources", {}).get(TIMING_RESOURCE, 0) >= 1:
                per_host[w.get("host", "")] = per_host.get(w.get("host", ""), 0) + 1
        crowded = sorted(h for h, n in per_host.items() if n > 1)
        if crowded:
            raise RunError(
                f"host {crowded[0]} has {per_host[crowded[0]]} workers holding "
                f"{TIMING_RESOURCE}=1: timing jobs must run one at a time per host; give "
                "the resource to one worker per host, or pass --accuracy-only"
            )


class DaskExecutor:
    """A run's jobs as tasks on a Dask cluster (module docs); ``bench.run.executors.Executor``."""

    def __init__(self, cluster: ClusterOptions) -> None:
        self._ctx: RunContext | None = None
        self.cluster = cluster
        self._client: Any = None
        self._local: Any = None
        self._cluster_meta: dict[str, Any] = {}
        self._started: dict[str, tuple[float, dict[str, Any]]] = {}
        self._futures: dict[Any, Job] = {}
        self._sources: dict[Any, str] = {}  # source task -> its scenario
        self._known: tuple[float, dict[str, dict[str, Any]]] | None = None  # (when, workers)
        self._noted: set[str] = set()

    @property
    def ctx(self) -> RunContext:
        assert self._ctx is not None, "bind the executor to its run first"
        return self._ctx

    def bind(self, ctx: RunContext) -> None:
        if ctx.interleave:  # its groups would need one task per group: not built
            raise RunError(
                "--interleave is the local runner's (one forked worker per scenario group); "
                "it cannot be combined with --cluster/--scheduler"
            )
        self._ctx = ctx

    def log(self, msg: str) -> None:
        self.ctx.log(msg)

    def timing(self) -> bool:
        return self.cluster.timing

    def cluster_meta(self) -> dict[str, Any]:
        return self._cluster_meta

    def side_by_side(self) -> int:
        """Timing jobs: one per host at a time; else N of local:N, or every worker."""
        if self.cluster.timing:
            return 1
        return self.cluster.local_workers or int(self._cluster_meta.get("workers", 1))

    def timing_notes(self) -> list[str]:
        fork = "timing jobs run one at a time in a forked worker process"
        return [n for n in TIMING_NOTES if not n.startswith(fork)] + DASK_TIMING_NOTES

    # -- the cluster
    def open(self) -> None:
        """Start the cluster (or reach it) and name its dashboard; RunError if not."""
        self.connect()
        dash = self._cluster_meta.get("dashboard")
        if dash:
            self.log(f"Dask dashboard: {dash}")

    def connect(self) -> None:
        """Start the LocalCluster or connect to the scheduler; check its workers; describe
        it for meta.json. RunError (one line) when it cannot be reached in time."""
        import dask
        import distributed

        c = self.cluster
        config = {"distributed.scheduler.allowed-failures": 0}
        try:
            if c.local_workers is not None:
                with dask.config.set(config):
                    self._local = distributed.LocalCluster(
                        n_workers=c.local_workers,
                        threads_per_worker=1,
                        processes=True,
                        resources={TIMING_RESOURCE: 1} if c.timing else None,
                        dashboard_address=":0",
                        # worker deaths are the run's to report (as crashed / timed_out)
                        silence_logs=logging.CRITICAL,
                    )
                self._client = distributed.Client(self._local, timeout=c.connect_timeout)
                address = self._local.scheduler_address
            else:
                assert c.scheduler is not None
                address = c.scheduler
                probe_scheduler(address, c.connect_timeout)
                self._client = distributed.Client(address, timeout=c.connect_timeout)
        except (OSError, TimeoutError, RuntimeError, ValueError) as exc:
            self.close()
            why = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise RunError(
                f"--scheduler {c.scheduler}: no Dask scheduler answered within "
                f"{c.connect_timeout:g} s ({why})"
                if c.scheduler
                else f"--cluster local:{c.local_workers}: could not start ({why})"
            ) from None
        try:
            scheduler_conf = self._client.run_on_scheduler(_configure_scheduler)
        except Exception as exc:  # e.g. a scheduler that refuses pickled functions
            raise RunError(
                f"the Dask scheduler at {address} would not set allowed_failures = 0 "
                f"({type(exc).__name__}: {exc}); start it with "
                "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=0 and "
                "DASK_DISTRIBUTED__SCHEDULER__PICKLE=True"
            ) from None
        workers = self._eligible_workers(wait=c.connect_timeout)
        self._check_workers(workers)
        self._client.subscribe_topic(START_TOPIC, self._on_start)
        self._cluster_meta = {
            "engine": "dask",
            "kind": f"local:{c.local_workers}" if c.local_workers else "scheduler",
            "scheduler": address,
            "dashboard": self.dashboard(),
            "dask_version": dask.__version__,
            "distributed_version": distributed.__version__,
            "allowed_failures": scheduler_conf["allowed_failures"],
            "timing": c.timing,
            "workers": len(self._client.scheduler_info(n_workers=-1)["workers"]),
            "hosts": {},
        }
        self._describe_hosts()

    def dashboard(self) -> str | None:
        """The Dask dashboard's address, or None when the cluster serves none (no bokeh)."""
        try:
            link = self._client.dashboard_link
        except (KeyError, AttributeError, OSError):
            return None
        return link or None

    def _workers(self, max_age: float = 0.0) -> dict[str, dict[str, Any]]:
        """The scheduler's workers (address -> description), asked again when the last
        answer is older than ``max_age`` s or a worker has died since."""
        now = time.monotonic()
        if self._known is None or now - self._known[0] > max_age:
            self._known = (now, dict(self._client.scheduler_info(n_workers=-1)["workers"]))
        return self._known[1]

    def _usable(self, w: dict[str, Any]) -> bool:
        return not self.cluster.timing or w.get("resources", {}).get(TIMING_RESOURCE, 0) >= 1

    def _eligible_workers(self, wait: float = 0.0) -> dict[str, dict[str, Any]]:
        """The workers this run's jobs can use (a timing run: those holding ``timing``),
        waiting up to ``wait`` s for at least one. RunError if none came."""
        deadline = time.monotonic() + wait
        while True:
            workers = {a: w for a, w in self._workers().items() if self._usable(w)}
            if workers or time.monotonic() >= deadline:
                break
            time.sleep(0.2)
        if not workers:
            what = (
                f"holds the resource {TIMING_RESOURCE}=1 (start one worker per host with "
                f"--resources {TIMING_RESOURCE}=1, or pass --accuracy-only)"
                if self.cluster.timing
                else "joined"
            )
            where = self.cluster.scheduler or f"local:{self.cluster.local_workers}"
            raise RunError(f"the Dask cluster {where}: no worker {what}")
        return workers

    def _check_workers(self, workers: dict[str, dict[str, Any]]) -> None:
        check_workers(self._workers(), self.cluster.timing)

    def _describe_hosts(self) -> None:
        """Fill meta's ``cluster.hosts`` from the workers now in the cluster."""
        try:
            described = self._client.run(describe_worker, on_error="return")
        except (OSError, TimeoutError):
            return
        workers = self._workers()
        hosts = self._cluster_meta.setdefault("hosts", {})
        for address, d in described.items():
            if not isinstance(d, dict):
                continue
            h = hosts.setdefault(d["hostname"], {k: v for k, v in d.items() if k != "pid"})
            resources = workers.get(address, {}).get("resources", {})
            h.setdefault("workers_seen", {})[address] = {
                "pid": d["pid"],
                TIMING_RESOURCE: resources.get(TIMING_RESOURCE, 0),
            }
        client_commit = meta.git_state()["git_commit"]
        for name, h in hosts.items():
            if h.get("git_commit") != client_commit and name not in self._noted:
                self._noted.add(name)
                self.log(
                    f"note: host {name} runs commit {h.get('git_commit')}, this client "
                    f"{client_commit}: its workers run their own checkout's code"
                )

    def _on_start(self, event: Any) -> None:
        """Event handler (client's loop thread): a task said where it started."""
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict) and "job_id" in msg:
            self._started[msg["job_id"]] = (time.monotonic(), msg)

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.close(timeout=10)
            except (OSError, TimeoutError, RuntimeError):
                pass
            self._client = None
        if self._local is not None:
            try:
                self._local.close(timeout=10)
            except (OSError, TimeoutError, RuntimeError):
                pass
            self._local = None

    # -- the run
    def settle(self) -> None:
        """The workers that joined during the run, in ``cluster_meta()``'s hosts."""
        if self._client is not None:
            self._describe_hosts()

    def execute(self, pending: Pending, record: Record) -> None:
        """Run the missing replay sources and ``pending`` as tasks, each to a usable worker
        that has none (one task per worker at a time); record each as its result (or its
        worker's death) arrives.

        A free worker takes the next job (planned order) whose scenario's shared data exist,
        else the next missing source (in the order the jobs need them), else waits. A
        source task's rows come back to the client, which writes them as the local runner
        does (``bench.run.sources.write_source``), then submits a small task that turns those
        rows into the scenario's shared data (its lineage holds the rows, not the source:
        a lost copy costs that task again, never the source), which the other workers copy
        when their jobs need them, and which is released once the scenario's last job is
        recorded. A
        source that fails records its scenario's jobs unrun, as the local runner does.
        """
        _Dispatch(self, pending, record).run()

    def _record_source(self, fut: Any, res: Any, name: str) -> SourceFailed | None:
        """Write a finished source task's rows (``bench.run.sources.write_source``; an OSError
        ends the run, as in the local executor); or what failed, as the local one says it."""
        from distributed import KilledWorker

        started = self._started.pop(storage.source_key(name), None)
        if fut.status == "finished":
            status, payload, _ = res
            if status == "ok":
                write_source(self.ctx.out, name, payload)
                return None
            last = str(payload).strip().splitlines()[-1] if str(payload).strip() else "failed"
            return SourceFailed("error", f"the replay source of {name!r}: {last}")
        exc = fut.exception() if fut.status == "error" else None
        if not isinstance(exc, KilledWorker):
            return SourceFailed(
                "error",
                f"the replay source of {name!r}: the Dask cluster did not run it "
                f"({fut.status}): {type(exc).__name__ if exc is not None else ''}: {exc}",
            )
        where = started[1] if started else {}
        if started and time.monotonic() - started[0] >= self.ctx.timeout - TIMEOUT_SLACK:
            return SourceFailed(
                "timed_out",
                f"the replay source of {name!r} (the reference's closed loop) did not finish "
                f"within the time limit of {self.ctx.timeout:g} s",
            )
        return SourceFailed(
            "crashed",
            f"the replay source of {name!r}: its Dask worker {where.get('worker', '(unknown)')} "
            f"(pid {where.get('pid', -1)} on {where.get('host', '?')}) died",
        )

    def _record_future(self, fut: Any, res: Any, job: Job, record: Record) -> None:
        """Record one job from its task's end: ``res`` is its result when it finished."""
        from distributed import KilledWorker

        started = self._started.pop(job.job_id, None)
        where = started[1] if started else {}
        elapsed = time.monotonic() - started[0] if started else float("nan")
        host, addr, pid = where.get("host", ""), where.get("worker", ""), where.get("pid", -1)
        if fut.status == "finished":
            status, payload, where = res
            wall = float(where["wall"])
            host, addr, pid = where["host"], where["worker"], where["pid"]
            if status == "ok":
                record(job, "done", "", wall, payload, pid, host, addr)
            else:
                record(job, "error", str(payload), wall, None, pid, host, addr)
            return
        exc = fut.exception() if fut.status == "error" else None
        if isinstance(exc, KilledWorker):
            if started and elapsed >= self.ctx.timeout - TIMEOUT_SLACK:
                outcome = "timed_out"
                message = (
                    f"no result within the time limit of {self.ctx.timeout:g} s (the Dask "
                    f"worker {addr} on {host} was stopped by its watchdog; the stacks: "
                    f"{where.get('watchdog_log')})"
                )
            else:
                outcome = "crashed"
                message = (
                    f"the Dask worker {addr or '(unknown)'} (pid {pid} on {host or '?'}) died "
                    "before returning a result (not retried; its log says how)"
                )
        else:
            outcome = "error"
            message = (
                f"the Dask cluster did not run the job ({fut.status}): "
                f"{type(exc).__name__ if exc is not None else ''}: {exc}"
            )
        record(job, outcome, message, elapsed, None, pid, host, addr)

    def abort(self) -> None:
        """Ctrl-C / SIGTERM: cancel the tasks in flight (their results are lost)."""
        if self._client is not None and (self._futures or self._sources):
            try:
                self._client.cancel([*self._futures, *self._sources], force=True)
            except (OSError, TimeoutError, RuntimeError):
                pass
        self._futures.clear()
        self._sources.clear()


def _pin(addr: str) -> dict[str, Any]:
    """``Client.submit``'s placement of a task given to worker ``addr`` ("": any)."""
    # One task per worker, chosen here: the scheduler would otherwise queue tasks
    # where their shared data are, and a worker's death would take the queued
    # tasks with it. Another worker only if this one has gone.
    return {"workers": [addr] if addr else None, "allow_other_workers": bool(addr)}


class _Dispatch:
    """One ``DaskExecutor.execute`` on the client: what waits, what runs where, and each
    scenario's shared data (``DaskExecutor.execute`` says the rules)."""

    def __init__(self, ex: DaskExecutor, pending: Pending, record: Record) -> None:
        from distributed import as_completed

        self.ex, self.record = ex, record
        self.client = ex._client
        self.ctx = ex.ctx
        self.resources = {TIMING_RESOURCE: 1} if ex.cluster.timing else None
        self.shared: dict[str, Any] = {}  # scenario -> future of its Shared, once usable
        self.waiting: dict[str, list[Job]] = {}  # scenario -> its jobs not yet submitted
        for job in pending.jobs:
            self.waiting.setdefault(job.scenario, []).append(job)
        # jobs not yet recorded, per scenario
        self.left = {name: len(jobs) for name, jobs in self.waiting.items()}
        self.to_make = list(pending.sources)
        # Results are gathered by the client's event loop as they come (with_results), and,
        # accuracy-only, a freed worker gets its next task before the client writes what
        # came back: the workers are not kept waiting for the client's writes. A timing run
        # writes first, as the local runner does, so that no timed pass shares the client's
        # host with the client's writes.
        self.ready = as_completed(with_results=True, raise_errors=False)
        self.busy: dict[Any, str] = {}  # task -> the worker it was given to
        self.requeued: set[str] = set()  # jobs whose lost task was given again

    def run(self) -> None:
        """Dispatch and record until every job and source has ended."""
        while any(self.waiting.values()) or self.to_make or self.busy:
            self.fill()
            done = [next(self.ready)]
            while self.ready.has_ready():
                done.append(next(self.ready))
            for fut, _ in done:
                self.busy.pop(fut, None)
            if any(f.status != "finished" for f, _ in done):
                self.ex._known = None  # a worker may have died: ask the scheduler again
            # sources first: they may give the freed workers their jobs
            self.take_sources([(f, r) for f, r in done if f in self.ex._sources])
            if not self.ex.cluster.timing:  # a timing job never shares its host with our writes
                self.fill()
            self.take_jobs(done)

    def submit_job(self, job: Job, addr: str) -> Any:
        ctx, client = self.ctx, self.client
        fut = self.shared.get(job.scenario)
        if fut is None:  # a source read back by the client (resume)
            # The data travel inside a task's spec, held by the scheduler: computed by
            # one worker, copied to the others that need it, recomputed if every copy
            # dies with its worker (scattered data would be lost for good).
            data = Shared(ctx.scenarios[job.scenario], ctx.sequences[job.scenario])
            fut = self.shared[job.scenario] = client.submit(
                _shared, data, key=f"shared-{uuid.uuid4().hex}", pure=False
            )
        task = client.submit(
            run_task,
            job,
            ctx.api,
            fut,
            ctx.settings,
            ctx.timeout,
            solvers.solver_class(job.solver),
            key=f"{job.solver}-{uuid.uuid4().hex}",
            resources=self.resources,
            pure=False,
            **_pin(addr),
        )
        self.ex._futures[task] = job
        return task

    def submit_source(self, name: str, addr: str) -> Any:
        ctx = self.ctx
        task = self.client.submit(
            run_source,
            name,
            ctx.api,
            ctx.scenarios[name],
            ctx.timeout,
            key=f"source-{uuid.uuid4().hex}",
            resources=self.resources,
            pure=False,
            **_pin(addr),
        )
        self.ex._sources[task] = name
        return task

    def next_task(self, addr: str) -> Any:
        for name, jobs in self.waiting.items():
            if jobs and (name in self.shared or name in self.ctx.sequences):
                return self.submit_job(jobs.pop(0), addr)
        return self.submit_source(self.to_make.pop(0), addr) if self.to_make else None

    def fill(self) -> None:
        """Give each free usable worker its next task (none when there is none)."""
        if not (self.to_make or any(self.waiting.values())):
            return
        taken = set(self.busy.values())
        workers = self.ex._workers(max_age=WORKERS_MAX_AGE)
        free = [a for a, w in workers.items() if self.ex._usable(w) and a not in taken]
        if not free and not self.busy:
            free = [""]  # no usable worker now: one task waits for the next to join
        for addr in free:
            task = self.next_task(addr)
            if task is None:
                break
            self.busy[task] = addr
            self.ready.add(task)

    def take_sources(self, sources: list[tuple[Any, Any]]) -> None:
        """Write each ended source's rows and submit its shared data, or record its
        scenario's jobs unrun."""
        for fut, res in sources:
            name = self.ex._sources.pop(fut)
            failure = self.ex._record_source(fut, res, name)
            if failure is None:
                # built from the rows the client now holds, not from the source task:
                # a worker that dies holding the shared data then costs this small task
                # again, never the source (Dask would recompute a lost result's lineage)
                self.shared[name] = self.client.submit(
                    _shared_of,
                    res,
                    self.ctx.scenarios[name],
                    key=f"shared-{uuid.uuid4().hex}",
                    pure=False,
                )
            else:
                self.ex.log(f"{name}: {failure.outcome}: {failure}")
                for job in self.waiting.pop(name, []):
                    record_unrun(self.record, job, failure)
            fut.release()

    def take_jobs(self, done: list[tuple[Any, Any]]) -> None:
        """Record each ended job (a lost one is given again, once)."""
        for fut, res in done:
            if fut not in self.ex._futures:
                continue
            job = self.ex._futures.pop(fut)
            if fut.status == "lost" and job.job_id not in self.requeued:
                # its result (or the task pinned there) died with another task's
                # worker before reaching the client: nothing was recorded, so the job
                # runs again, once (a second loss is recorded as the error it is)
                self.requeued.add(job.job_id)
                self.ex._started.pop(job.job_id, None)
                self.waiting.setdefault(job.scenario, []).insert(0, job)
                fut.release()
                continue
            self.ex._record_future(fut, res, job, self.record)
            self.left[job.scenario] -= 1
            if not self.left[job.scenario] and job.scenario in self.shared:
                self.shared.pop(job.scenario).release()  # its workers may drop the data
            fut.release()
