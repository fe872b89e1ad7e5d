"""Run a plan's jobs into a results folder: its bookkeeping, with an executor doing the work.

The runner owns the folder: it creates it (or checks it on ``--resume``), writes
``meta.json``, reads the ledger (``jobs.parquet``), repairs a resumed folder, reads back
the stored replay sources (``bench.run.sources``) and hands what is left to its executor
(``bench.run.executors``: forked local workers by default, or a Dask cluster), which calls
``record`` as each job ends. Only ``record`` writes a job's files: each part atomically
and then the ledger row, so a run killed at any moment keeps every finished job, and
``resume`` redoes only jobs without a ledger row (a part written just before a kill is
replaced, never duplicated, because its name is the job's). Timing jobs run one at a
time; jobs run side by side get ledger rows marked ``timing = false`` (accuracy only).
"""

from __future__ import annotations

import dataclasses
import json
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pandas as pd

from bench.errors import RunError
from bench.plan.scenario_api import ScenarioAPI
from bench.plan.suites import REPRODUCER_MAX_PATH_ERROR, Job
from bench.results import folder as results_folder
from bench.results import meta, storage
from bench.results.rows import job_row
from bench.run import lock, worker
from bench.run.executors import Executor, Pending, Record, RunContext
from bench.run.executors.local import LocalExecutor
from bench.run.sources import load_source


@dataclass
class RunOptions:
    repeats: int = 5
    warmup_steps: int = 10
    pass_budget: float = 1.0
    timeout: float = 120.0  # s per job, warm-up included
    parallel: int = 1
    seed: int = 0
    quiet: bool = False
    blas_threads: int | None = 1
    #: time the replay jobs of each (scenario, profile) interleaved, step by step
    #: (``worker.run_interleaved``), instead of each job's passes alone
    interleave: bool = False
    #: the formulation variants of the run (``bench.plan.formulations.expand``): name ->
    #: [scenario as given, kind]; empty when the run has no formulation axis
    formulations: dict[str, list[str]] = field(default_factory=dict)


@dataclass
class RunResult:
    out_dir: Path
    planned: int
    skipped: int  # already in the ledger (resume)
    outcomes: dict[str, int] = field(default_factory=dict)
    failed: list[tuple[str, str, str]] = field(default_factory=list)  # (job_id, outcome, message)
    wall_time: float = 0.0
    interrupted: bool = False


# ---------------------------------------------------------------- output folder / meta


def prepare_out_dir(out: Path, resume: bool) -> None:
    """Create ``out`` (or check it for resume) and prove it is writable; RunError if not."""
    out = Path(out)
    if resume:
        if not (out / "meta.json").is_file():
            raise RunError(
                f"--resume: {out} has no meta.json (not a results folder of `bench run`)"
            )
    elif out.exists() and any(p.name != lock.LOCK_NAME for p in out.iterdir()):
        raise RunError(
            f"--out {out} exists and is not empty; pass --resume to finish it, or choose another "
            "folder"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-probe"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise RunError(f"--out {out}: not writable ({exc.strerror or exc})") from None


def read_meta(out: Path) -> dict[str, Any]:
    """meta.json of ``out``, checked against its schema (``bench.results.meta.validate``); raises
    RunError naming the file, key and value when it is unreadable or not of the schema."""
    return meta.read(out, RunError)


def plan_dict(suite: str, jobs: list[Job], opts: RunOptions) -> dict[str, Any]:
    """meta.json's ``plan``; ``formulations`` only when the run has the formulation axis."""
    plan: dict[str, Any] = {
        "suite": suite,
        "jobs": [j.job_id for j in jobs],
        "repeats": opts.repeats,
        "warmup_steps": opts.warmup_steps,
        "pass_budget": opts.pass_budget,
        "seed": opts.seed,
        "timeout": opts.timeout,
        "parallel": opts.parallel,
    }
    if opts.interleave:  # only when set: older plans compare equal on resume
        plan["interleave"] = True
    if opts.formulations:
        plan["formulations"] = {k: list(v) for k, v in opts.formulations.items()}
    return plan


# ---------------------------------------------------------------- the run


class Runner:
    """Runs ``jobs`` into ``out``; see the module docstring."""

    def __init__(
        self,
        out: Path,
        suite: str,
        jobs: list[Job],
        scenarios: dict[str, Any],
        opts: RunOptions,
        api: ScenarioAPI,
        argv: list[str] | None = None,
        resume: bool = False,
        log: Callable[[str], None] | None = None,
        executor: Executor | None = None,
    ) -> None:
        self.out = Path(out)
        self.suite = suite
        self.jobs = list(jobs)
        self.scenarios = scenarios
        self.opts = opts
        self.api = api
        self.argv = list(argv if argv is not None else sys.argv)
        self.resume = resume
        self._log = log
        self.sequences: dict[str, worker.QPSequence] = {}
        self._rebuild: set[str] = set()  # scenarios whose replay source --resume remakes
        #: thread pools and numba layer the first finished job reported (meta.json)
        self._worker_seen: dict[str, Any] = {}
        self._recorded = 0  # jobs this session recorded
        self.executor: Executor = executor if executor is not None else LocalExecutor()
        self.executor.bind(
            RunContext(
                out=self.out,
                api=api,
                scenarios=self.scenarios,
                sequences=self.sequences,
                settings=worker.JobSettings(
                    repeats=opts.repeats,
                    warmup_steps=opts.warmup_steps,
                    pass_budget=opts.pass_budget,
                    seed=opts.seed,
                    blas_threads=opts.blas_threads,
                ),
                timeout=opts.timeout,
                parallel=opts.parallel,
                interleave=opts.interleave,
                log=self.log,
                show=self._show,
            )
        )

    # -- logging / progress
    def log(self, msg: str) -> None:
        if self._log is not None:
            self._log(msg)
        elif self._bar is not None:
            self._bar.write(msg, file=sys.stderr)
        else:
            print(msg, file=sys.stderr, flush=True)

    _bar = None

    def _show(self, text: str) -> None:
        """What runs now, beside the progress bar."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def _open_bar(self, total: int, initial: int) -> None:
        if self.opts.quiet:
            return
        from tqdm import tqdm

        tqdm.monitor_interval = 0  # no monitor thread: the parent forks, threads and fork mix badly
        self._bar = tqdm(
            total=total,
            initial=initial,
            unit="job",
            file=sys.stderr,
            dynamic_ncols=True,
            smoothing=0.1,
        )

    # -- meta
    def _write_meta_start(self) -> dict[str, Any]:
        plan = plan_dict(self.suite, self.jobs, self.opts)
        if self.resume:
            m = read_meta(self.out)
            old = m.get("plan", {})
            for key in ("jobs", "repeats", "warmup_steps", "pass_budget", "seed", "interleave"):
                if old.get(key) != plan.get(key):
                    raise RunError(
                        f"--resume: {key} differs from the run in {self.out} "
                        f"(stored {_short(old.get(key))}, given {_short(plan.get(key))}); "
                        "resume with the same selection, or omit it to reuse the stored one"
                    )
            now = meta.scenario_descriptions(self.scenarios)
            for name, d in now.items():
                stored = m.get("scenarios", {}).get(name, {})
                was = stored.get("sha256")
                was_content = stored.get("content_sha256")
                if was_content is not None and d["content_sha256"] != was_content:
                    raise RunError(
                        f"--resume: scenario {name!r} changed since the run in {self.out} "
                        f"started ({d['source']} or a file it inherits from); start a new run"
                    )
                if was is not None and d["sha256"] != was:
                    raise RunError(
                        f"--resume: scenario {name!r} changed since the run in {self.out} started "
                        f"({d['source']}: sha256 {str(d['sha256'])[:12]}, stored {was[:12]}); "
                        "start a new run"
                    )
            if meta.git_state()["git_commit"] != m.get("git_commit"):
                self.log(
                    f"note: resuming at commit {meta.git_state()['git_commit']}, the run started "
                    f"at {m.get('git_commit')}"
                )
            m.setdefault("resumed", []).append(
                {
                    "at": meta.utc_now(),
                    "command": self.argv,
                    "timeout": self.opts.timeout,
                    "parallel": self.opts.parallel,
                    "cluster": self.executor.cluster_meta(),
                }
            )
            m["finished"] = None
        else:
            names = sorted({j.solver for j in self.jobs} | {storage.REFERENCE})
            m = meta.collect(self.argv, plan, names, self.scenarios, self.executor.timing_notes())
            m["cluster"] = self.executor.cluster_meta()
            m["timing_protocol"] = meta.timing_protocol(
                "interleaved" if self.opts.interleave else "alone",
                self.executor.side_by_side(),
                self.executor.timing(),
                self.opts.blas_threads,
            )
        storage.write_json_atomic(m, self.out / "meta.json")
        return m

    def _write_meta_end(self, m: dict[str, Any], ledger: storage.Ledger, interrupted: bool) -> None:
        self.executor.settle()  # e.g. the hosts of Dask workers that joined during the run
        tp = m.get("timing_protocol")
        if isinstance(tp, dict) and self._worker_seen:
            tp.update(self._worker_seen)  # as a worker saw them, after its job ran
        if isinstance(tp, dict) and self.resume and self._recorded:
            # jobs this resume ran beside others make the folder's times so
            tp["side_by_side"] = max(int(tp.get("side_by_side", 1)), self.executor.side_by_side())
            tp["timing"] = bool(tp.get("timing", True)) and self.executor.timing()
        m["finished"] = meta.utc_now()
        m["interrupted"] = interrupted
        frame = ledger.frame()
        m["outcomes"] = (
            {str(k): int(v) for k, v in frame["outcome"].value_counts().items()}
            if len(frame)
            else {}
        )
        storage.write_json_atomic(m, self.out / "meta.json")

    # -- scenario files and reproducers
    def _keep_scenario_files(self) -> None:
        """Write every scenario's own file into the results folder (``scenarios/``); a
        generated one (no file of its own) is then known by that file in meta.json, so the
        run can be replayed, shared and resumed."""
        for name, sc in list(self.scenarios.items()):
            text = getattr(sc, "text", None)
            if not text:
                continue
            path = storage.scenario_file(self.out, name)
            if not path.is_file():
                storage.write_text_atomic(text, path)
            source = getattr(sc, "source", None)
            if source is not None and not Path(str(source)).is_file():
                self.scenarios[name] = dataclasses.replace(sc, source=str(path))

    def _write_reproducer(self, job: Job, outcome: str, payload: worker.JobResult | None) -> None:
        """A closed-loop job that failed, collided, fell back or ended off its path
        (``suites.REPRODUCER_MAX_PATH_ERROR``) writes its scenario file as a reproducer."""
        text = getattr(self.scenarios.get(job.scenario), "text", None)
        if job.mode != "closed_loop" or not text:
            return
        why = [] if outcome == "done" else [f"job {outcome}"]
        runs = payload.runs if payload is not None else None
        if runs is not None and len(runs):
            r = runs.iloc[0]
            if r["collisions"]:
                why.append(f"{int(r['collisions'])} steps in collision")
            disagree = r.get("judge_disagreements")
            if pd.notna(disagree) and disagree > 0:
                why.append(f"the judge disagrees with the model on {int(disagree)} steps")
            if r["fallbacks"]:
                why.append(f"{int(r['fallbacks'])} fallback steps")
            if r["max_path_error"] > REPRODUCER_MAX_PATH_ERROR:
                why.append(f"path error up to {r['max_path_error'] * 1e3:.3g} mm")
        if not why:
            return
        header = (
            f"# reproducer of {job.job_id}: {'; '.join(why)}\n"
            f"# replay: python -m bench run --scenario THIS_FILE --solver {job.solver} "
            f"--profile {job.profile} --mode closed_loop --out DIR\n"
        )
        storage.write_text_atomic(header + text, storage.reproducer_file(self.out, job.job_id))

    # -- what every executor does with a finished job
    def record(
        self,
        job: Job,
        outcome: str,
        message: str,
        wall: float,
        payload: worker.JobResult | None,
        ledger: storage.Ledger,
        result: RunResult,
        pid: int,
        host: str,
        worker_name: str,
    ) -> None:
        """Write a finished job's parts (atomically; none unless done), then its ledger
        row; count it, log it and move the progress bar. ``wall`` in s. Executors call it
        through ``_recorder`` (``bench.run.executors.Record``)."""
        counts: dict[str, int] = {}
        if payload is not None:
            counts = storage.write_job_parts(
                self.out,
                job.job_id,
                {
                    storage.STEPS: payload.steps,
                    storage.PROBLEMS: payload.problems,
                    storage.TRAJECTORIES: payload.trajectories,
                    storage.RUNS: payload.runs,
                },
            )
        else:
            storage.drop_parts(self.out, job.job_id)
        self._write_reproducer(job, outcome, payload)
        info = payload.info if payload is not None else {}
        if "thread_pools" in info and not self._worker_seen:
            self._worker_seen = {
                "thread_pools": info["thread_pools"],
                "numba_threading_layer": info.get("numba_threading_layer"),
            }
        row = job_row(
            job,
            outcome,
            message,
            wall,
            repeats=payload.repeats if payload is not None else 0,
            worker_pid=pid,
            timing=self.executor.timing(),
            finished=meta.utc_now(),
            host=host,
            worker=worker_name,
            load_before=info.get("load_before", float("nan")),
            load_after=info.get("load_after", float("nan")),
        )
        row["parts"] = json.dumps(counts, sort_keys=True)
        ledger.add(row)
        self._recorded += 1
        result.outcomes[outcome] = result.outcomes.get(outcome, 0) + 1
        first = message.strip().splitlines()[-1] if message.strip() else ""
        if outcome != "done":
            result.failed.append((job.job_id, outcome, first))
        line = f"{job.job_id}: {outcome} ({wall:.1f} s)" + (
            f": {first}" if outcome != "done" else ""
        )
        if self.opts.quiet or outcome != "done":
            self.log(line)
        if self._bar is not None:
            self._bar.update(1)

    def _recorder(self, ledger: storage.Ledger, result: RunResult) -> Record:
        """``record`` into ``ledger`` and ``result``: the ``bench.run.executors.Record`` an
        executor is given."""

        def record(
            job: Job,
            outcome: str,
            message: str,
            wall: float,
            payload: worker.JobResult | None,
            pid: int,
            host: str,
            worker_name: str,
        ) -> None:
            self.record(
                job, outcome, message, wall, payload, ledger, result, pid, host, worker_name
            )

        return record

    def run(self) -> RunResult:
        """Run the pending jobs into the results folder; see the module docstring.

        Creates (or, on resume, checks) ``self.out``, writes ``meta.json``, makes or loads
        each scenario's replay sequence, then runs every job without a ledger row in a
        forked worker, writing its parts and ledger row as it finishes. Ctrl-C or SIGTERM
        stops the run; the finished jobs are kept and ``meta.json`` says it was
        interrupted.

        Returns
        -------
        RunResult
            The folder, the counts of planned / already-done jobs, the outcome counts, the
            failed jobs as (job id, outcome, last line of the message), the wall time (s)
            and whether the run was interrupted.

        Raises
        ------
        RunError
            When the folder cannot be used: not empty without resume, no meta.json on
            resume, not writable, or a plan or scenario that differs from the stored one;
            when the executor cannot run (a cluster that cannot be reached or used).
        """
        try:
            self.executor.open()  # a cluster is started (or reached) first, closed last
            with lock.FolderLock(self.out):  # one writer per folder (RunError if taken)
                return self._run()
        finally:
            self.executor.close()

    def _repair(self, ledger: storage.Ledger) -> None:
        """``--resume``: forget the finished jobs whose parts are missing or damaged (and
        drop their parts, and a damaged replay source), naming each, so they run again."""
        try:
            damage = results_folder.verify(self.out, ledger)
        except storage.StorageError as exc:
            raise RunError(f"--resume: {exc}") from None
        for key in dict.fromkeys(d.key for d in damage):
            what = "; ".join(str(d) for d in damage if d.key == key)
            self.log(f"--resume: redoing {what}")
            storage.drop_parts(self.out, key)
            if any(d.source for d in damage if d.key == key):
                # rebuilt below (the reference's closed loop is deterministic: the same QPs)
                self._rebuild.update(
                    j.scenario for j in self.jobs if storage.source_key(j.scenario) == key
                )
            else:
                ledger.remove(key)

    def source_names(self, pending: list[Job]) -> list[str]:
        """The scenarios whose replay source the run needs: those of ``pending`` in planned
        order, then those ``--resume`` found damaged."""
        return list(dict.fromkeys([j.scenario for j in pending] + sorted(self._rebuild)))

    def pending_work(self, pending: list[Job]) -> Pending:
        """``pending`` and the replay sources still to make: the stored ones (resume) are
        read back into ``self.sequences``, so every executor replays the same QPs."""
        to_make = []
        for name in self.source_names(pending):
            if name not in self.sequences:
                seq = load_source(self.out, name)
                if seq is None:
                    to_make.append(name)
                    continue
                self.sequences[name] = seq
        return Pending(pending, to_make)

    def _run(self) -> RunResult:
        t0 = time.monotonic()
        prepare_out_dir(self.out, self.resume)
        self._keep_scenario_files()
        m = self._write_meta_start()
        try:
            ledger = storage.Ledger(self.out)
        except storage.StorageError as exc:
            raise RunError(str(exc)) from None
        if self.resume:
            self._repair(ledger)
        done = ledger.done_ids()
        pending = [j for j in self.jobs if j.job_id not in done]
        result = RunResult(self.out, planned=len(self.jobs), skipped=len(self.jobs) - len(pending))
        old_term = signal.signal(signal.SIGTERM, _raise_interrupt)
        try:
            work = self.pending_work(pending)
            self._open_bar(len(self.jobs), result.skipped)
            self.executor.execute(work, self._recorder(ledger, result))
        except KeyboardInterrupt:
            result.interrupted = True
            self.executor.abort()
            self.log(
                f"interrupted: {len(ledger.rows)} of {len(self.jobs)} jobs kept in {self.out}; "
                f"finish with: python -m bench run --resume --out {self.out}"
            )
        finally:
            signal.signal(signal.SIGTERM, old_term)
            if self._bar is not None:
                self._bar.close()
                self._bar = None
            result.wall_time = time.monotonic() - t0
            self._write_meta_end(m, ledger, result.interrupted)
        return result


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _short(v: Any) -> str:
    s = repr(v)
    return s if len(s) < 80 else s[:77] + "..."
