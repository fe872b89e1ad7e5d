"""The local executor: each job in a forked worker process with a time limit.

Why fork: the parent imports solvers and scenarios once (about 2 s with cvxpy and casadi)
and builds each scenario's replay sequence; a forked child inherits all of it for the
cost of a page-table copy, and inherits the solver registry too (so solvers registered at
run time, such as the tests' fakes, exist in the worker). A job that crashes the
interpreter (segfault, ``os._exit``) or hangs costs only its worker: the parent records it
as ``crashed`` / ``timed_out`` and goes on.

One worker process serves the jobs of one solver in turn (its per-process costs, such as
numba loading compiled kernels, are paid once); after a crash or a time-out the solver's
remaining jobs get a fresh worker. The worker sends each job's tables back over a pipe;
only the parent writes (through ``record``). The replay sources are made first, one after
another, each in a forked process under the job time limit. Timing jobs run one at a
time; ``parallel > 1`` runs jobs side by side (accuracy only).
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import signal
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.plan.scenario_api import ScenarioAPI
from bench.plan.suites import Job
from bench.results import meta, storage
from bench.run import worker
from bench.run.executors import HOST, Pending, Record, RunContext, record_unrun
from bench.run.sources import SourceFailed, load_source, source_frames, write_source

TIMING_NOTES = [
    "solve and set-up times are the adapters' own (Solution.solve_time / setup_time), measured "
    "around the library's calls only",
    "one untimed warm-up pass over the first warmup_steps QPs of the reference sequence (-1: all "
    "of it) before the timed passes, then solver.reset()",
    "replay: up to `repeats` timed passes over the same sequence with one solver object made once "
    "per job, solver.reset() before each pass; no new pass starts once the timed passes have taken "
    "pass_budget s in all (at least one pass; jobs.parquet `repeats` says how many ran); reports "
    "take per-step medians over passes",
    "closed loop: one timed simulation per job (the solver is never reset during it)",
    "gc.collect() before and gc.disable() during every timed pass; the parent calls gc.freeze() "
    "before forking, so a worker's collections scan only the job's own objects",
    "timing jobs run one at a time in a forked worker process (one per solver, reused for its "
    "jobs, fresh after a crash or time-out); jobs run side by side (--jobs > 1) are marked "
    "timing=false",
    "BLAS/OpenMP pools limited to one thread in the workers (threadpoolctl) when available",
    "meta.json timing_protocol: solvers timed alone or interleaved, jobs side by side, the "
    "thread pools and numba threading layer a worker saw, OMP_WAIT_POLICY / KMP_BLOCKTIME; "
    "jobs.parquet load_before / load_after: the 1-minute load average around each job",
]
#: the timing note of a run with ``--interleave``
INTERLEAVE_NOTE = (
    "--interleave: the replay jobs of one (scenario, profile) run in one worker, interleaved: "
    "in each pass every solver solves step k before any solves step k+1 (the solvers' order "
    "rotating by one each step); each solver warmed up and reset as alone; all get the same "
    "passes, the pass budget being the jobs' budgets together; each job keeps its own parts "
    "and ledger row (its wall time the group's shared equally)"
)


def _die_with_parent() -> None:
    """Ask Linux to SIGKILL this worker when its parent dies (no orphan keeps running)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return


# ---------------------------------------------------------------- replay sources


def _source_child(
    conn: mpc.Connection, parent_pid: int, out: Path, api: ScenarioAPI, name: str, scenario: Any
) -> None:
    """Forked: make the replay source of ``name`` (its parts on disk), then report."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    if os.getppid() != parent_pid:
        os._exit(1)
    try:
        write_source(out, name, source_frames(api, name, scenario))
        conn.send(("ok", ""))
    except OSError as exc:  # disk full, file size limit: the run's problem, not the job's
        conn.send(("oserror", (exc.errno, exc.strerror or str(exc), exc.filename)))
    except BaseException:  # noqa: BLE001 - back to the parent as text
        conn.send(("error", traceback.format_exc(limit=20)))
    conn.close()


def make_source_bounded(
    ctx: Any, out: Path, api: ScenarioAPI, name: str, scenario: Any, timeout: float
) -> worker.QPSequence:
    """``source_frames`` and ``write_source`` in a forked process under ``timeout`` s (the
    job time limit): a scenario of millions of steps, or a reference that never returns,
    costs its jobs, not the run. Raises ``SourceFailed`` (outcome ``timed_out``,
    ``crashed`` or ``error``)."""
    ours, theirs = ctx.Pipe(duplex=False)
    proc = ctx.Process(
        target=_source_child,
        name=f"bench-source:{name}",
        args=(theirs, os.getpid(), out, api, name, scenario),
        daemon=True,
    )
    proc.start()
    theirs.close()
    try:
        if not ours.poll(timeout):
            proc.kill()
            proc.join()
            storage.drop_parts(out, storage.source_key(name))
            raise SourceFailed(
                "timed_out",
                f"the replay source of {name!r} (the reference's closed loop) did not finish "
                f"within the time limit of {timeout:g} s",
            )
        try:
            status, text = ours.recv()
        except (EOFError, OSError):
            proc.join()
            raise SourceFailed(
                "crashed", f"the replay source of {name!r}: its process died ({proc.exitcode})"
            ) from None
    finally:
        ours.close()
    proc.join()
    if status == "oserror":  # raised in the parent: a write failure ends the run
        errno, strerror, filename = text
        raise OSError(errno, strerror, filename)
    if status != "ok":
        last = text.strip().splitlines()[-1] if text.strip() else "failed"
        raise SourceFailed("error", f"the replay source of {name!r}: {last}")
    seq = load_source(out, name)
    if seq is None:  # pragma: no cover - the child reported success
        raise SourceFailed("error", f"the replay source of {name!r} was not written")
    return seq


# ---------------------------------------------------------------- worker processes


def _serve(
    conn: mpc.Connection,
    parent_pid: int,
    api: ScenarioAPI,
    scenarios: dict[str, Any],
    sequences: dict[str, worker.QPSequence],
    settings: worker.JobSettings,
) -> None:
    """Worker loop: receive a Job, run it, send ("ok", JobResult) or ("error", text); a
    list of replay jobs runs interleaved (("ok", list of JobResult)); a
    ``None`` or a closed pipe ends it. Scenarios and sequences come by fork inheritance."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides what Ctrl-C does
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)
    # Library chatter (banners, iteration logs) goes to stderr: the parent's stdout carries
    # only the results folder's path, for scripts.
    try:
        sys.stdout.flush()
        os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            break
        if job is None:
            break
        try:
            payload: tuple[str, Any] = (
                (
                    "ok",
                    worker.run_interleaved(job, sequences[job[0].scenario], settings),
                )
                if isinstance(job, list)  # a group of replay jobs timed interleaved
                else (
                    "ok",
                    worker.run_job(
                        job, api, scenarios[job.scenario], sequences[job.scenario], settings
                    ),
                )
            )
        except BaseException:  # noqa: BLE001 - everything goes back to the parent as text
            payload = ("error", traceback.format_exc(limit=20))
        try:
            conn.send(payload)
        except Exception as exc:  # e.g. an unpicklable result
            conn.send(
                ("error", f"could not send the result to the parent: {type(exc).__name__}: {exc}")
            )
    conn.close()


def _unit_jobs(unit: Job | list[Job]) -> list[Job]:
    """The jobs of one unit of work a worker is sent: a job, or an interleaved group."""
    return list(unit) if isinstance(unit, list) else [unit]


def _unit_name(unit: Job | list[Job]) -> str:
    """What the progress bar and the worker's process name show for a unit."""
    if isinstance(unit, list):
        return f"{unit[0].scenario}/*/{unit[0].profile}/replay (interleaved)"
    return unit.job_id


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return f"signal {-code}"


@dataclass
class _Slot:
    """One worker process serving the jobs of one solver, one job at a time.

    Reusing the process across a solver's jobs pays its per-process costs once (numba
    loading its compiled kernels, a library's lazy imports) instead of once per job; a
    crash or a time-out costs only the job in flight, and the rest get a fresh worker.
    """

    queue: list[Job | list[Job]]  # a list: replay jobs timed interleaved, as one unit
    proc: Any = None
    conn: Any = None
    job: Job | list[Job] | None = None
    started: float = 0.0
    deadline: float = float("inf")


def worker_queues(pending: list[Job], interleave: bool) -> list[list[Job | list[Job]]]:
    """The queue of each worker: one worker per solver, its jobs in the planned order;
    with ``interleave``, one worker per (scenario, profile) for its replay jobs, sent
    as one interleaved unit (the closed-loop jobs as before)."""
    queues: dict[Any, list[Job | list[Job]]] = {}
    units: dict[tuple[str, str], list[Job]] = {}
    for job in pending:
        if interleave and job.mode == "replay":
            units.setdefault((job.scenario, job.profile), []).append(job)
        else:
            queues.setdefault(job.solver, []).append(job)
    for key, unit in units.items():
        queues[key] = [unit]
    return list(queues.values())


class LocalExecutor:
    """Forked worker processes on this host (module docstring); ``bench.run.executors.Executor``."""

    def __init__(self) -> None:
        self.mp = mp.get_context("fork")
        self._slots: list[_Slot] = []
        self._ctx: RunContext | None = None
        self._record: Record | None = None

    @property
    def ctx(self) -> RunContext:
        assert self._ctx is not None, "bind the executor to its run first"
        return self._ctx

    # -- what meta.json says of this executor
    def bind(self, ctx: RunContext) -> None:
        self._ctx = ctx

    def open(self) -> None:
        return None

    def close(self) -> None:
        return None

    def timing(self) -> bool:
        return self.ctx.parallel == 1

    def side_by_side(self) -> int:
        return self.ctx.parallel

    def timing_notes(self) -> list[str]:
        return list(TIMING_NOTES) + ([INTERLEAVE_NOTE] if self.ctx.interleave else [])

    def cluster_meta(self) -> dict[str, Any]:
        return meta.local_cluster(self.ctx.parallel)

    def settle(self) -> None:
        return None

    # -- the work
    def execute(self, pending: Pending, record: Record) -> None:
        """Make the replay sources one after another (a failed one records its jobs
        unrun), then run the jobs in forked workers, recording each as it ends."""
        jobs = self._make_sources(pending, record)
        # Everything the parent holds (imports, sequences) goes to the permanent
        # generation: a worker's gc.collect() then scans only the job's own objects
        # (60-800 ms per collection otherwise), and forked pages stay shared.
        gc.collect()
        gc.freeze()
        try:
            self._record = record
            self._pool(jobs)
        finally:
            gc.unfreeze()

    def _make_sources(self, pending: Pending, record: Record) -> list[Job]:
        """Each missing replay source in a forked process under the job time limit; the
        jobs left to run (those whose scenario has its sequence)."""
        ctx = self.ctx
        failed: dict[str, SourceFailed] = {}
        for name in pending.sources:
            try:
                ctx.sequences[name] = make_source_bounded(
                    self.mp, ctx.out, ctx.api, name, ctx.scenarios[name], ctx.timeout
                )
            except SourceFailed as exc:
                failed[name] = exc
                ctx.log(f"{name}: {exc.outcome}: {exc}")
        for job in [j for j in pending.jobs if j.scenario in failed]:
            record_unrun(record, job, failed[job.scenario])
        return [j for j in pending.jobs if j.scenario not in failed]

    def _pool(self, pending: list[Job]) -> None:
        slots = self._slots = []
        waiting = worker_queues(pending, self.ctx.interleave)
        while waiting or slots:
            while waiting and len(slots) < self.ctx.parallel:
                slot = _Slot(queue=waiting.pop(0))
                if self._dispatch(slot):
                    slots.append(slot)
            timeout = max(0.0, min(s.deadline for s in slots) - time.monotonic())
            ready = set(mpc.wait([s.conn for s in slots], timeout=timeout))
            now = time.monotonic()
            for slot in list(slots):
                if slot.conn in ready:
                    pid = slot.proc.pid
                    self._finish(slot, pid, *self._collect(slot))
                elif slot.deadline <= now:
                    pid = slot.proc.pid
                    self._discard(slot)
                    self._finish(
                        slot,
                        pid,
                        "timed_out",
                        f"no result within the time limit of {self.ctx.timeout:g} s (worker "
                        "killed)",
                        None,
                    )
                else:
                    continue
                if not self._dispatch(slot):
                    slots.remove(slot)

    def abort(self) -> None:
        for slot in self._slots:
            self._discard(slot)

    # -- one worker's life
    def _spawn(self, slot: _Slot) -> None:
        ctx = self.ctx
        ours, theirs = self.mp.Pipe(duplex=True)
        proc = self.mp.Process(
            target=_serve,
            name="bench-worker:"
            + (slot.queue[0].solver if isinstance(slot.queue[0], Job) else "interleaved"),
            args=(theirs, os.getpid(), ctx.api, ctx.scenarios, ctx.sequences, ctx.settings),
            daemon=True,
        )
        proc.start()
        theirs.close()  # the worker's end lives in the worker only: its death gives us EOF
        slot.proc, slot.conn = proc, ours

    def _dispatch(self, slot: _Slot) -> bool:
        """Send the slot's next job (starting a worker if it has none); False when done."""
        if not slot.queue:
            self._stop(slot)
            return False
        if slot.proc is None or not slot.proc.is_alive():
            self._discard(slot)
            self._spawn(slot)
        job = slot.queue.pop(0)
        try:
            slot.conn.send(job)
        except (BrokenPipeError, OSError):  # died between jobs: once more with a fresh worker
            self._discard(slot)
            self._spawn(slot)
            slot.conn.send(job)
        slot.job = job
        self.ctx.show(_unit_name(job))
        slot.started = time.monotonic()
        # an interleaved group has each of its jobs' time limits
        slot.deadline = slot.started + self.ctx.timeout * len(_unit_jobs(job))
        return True

    def _stop(self, slot: _Slot) -> None:
        if slot.proc is not None and slot.proc.is_alive():
            try:
                slot.conn.send(None)
            except OSError:
                pass
            slot.proc.join(timeout=10)
        self._discard(slot)

    def _discard(self, slot: _Slot) -> None:
        """Kill (if need be) and forget the slot's worker."""
        if slot.proc is not None:
            if slot.proc.is_alive():
                slot.proc.kill()
            slot.proc.join()
        if slot.conn is not None:
            slot.conn.close()
        slot.proc = slot.conn = None

    def _collect(self, slot: _Slot) -> tuple[str, str, worker.JobResult | None]:
        try:
            status, payload = slot.conn.recv()
        except (EOFError, OSError):
            slot.proc.join(timeout=10)
            code = slot.proc.exitcode
            if code is None:
                self._discard(slot)
                return "crashed", "worker closed its pipe without a result", None
            self._discard(slot)
            how = f"killed by {_signal_name(code)}" if code < 0 else f"exited with code {code}"
            return "crashed", f"worker {how} before returning a result", None
        if status == "ok":
            return "done", "", payload
        return "error", str(payload), None

    def _finish(
        self,
        slot: _Slot,
        pid: int,
        outcome: str,
        message: str,
        payload: worker.JobResult | None,
    ) -> None:
        unit = slot.job
        assert unit is not None, "a slot finishes only the job it runs"
        assert self._record is not None, "only execute finishes jobs"
        wall = time.monotonic() - slot.started
        slot.job = None
        jobs = _unit_jobs(unit)
        results = payload if isinstance(payload, list) else [payload] * len(jobs)
        if len(jobs) > 1 and outcome != "done":
            message = f"{message} (in the interleaved group {', '.join(j.job_id for j in jobs)})"
        for job, res in zip(jobs, results):
            if isinstance(res, str):  # this solver of the group could not be made
                self._record(job, "error", res, wall / len(jobs), None, pid, HOST, "local")
                continue
            self._record(job, outcome, message, wall / len(jobs), res, pid, HOST, "local")
