"""Replay sources: the reference's closed loop of a scenario, stored once per run.

Every replay job of a scenario solves the same sequence of QPs, the one the reference
solver met in the scenario's closed loop. That loop is driven once per run
(``source_frames``), its rows written as the scenario's source parts (``write_source``,
problems last: its presence marks the source complete), and the sequence the jobs replay
is the one read back from those rows (``load_source`` / ``stored_sequence``), so a
resumed run replays exactly the QPs of the first. Where the loop runs (a forked process,
a Dask task) is the executor's choice (``bench.run.executors``); nothing here runs it bounded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import solvers
from bench.plan.scenario_api import ScenarioAPI
from bench.results import storage
from bench.results.judge import closed_loop_figures
from bench.results.rows import problem_rows, qp_of_row, run_row, trajectory_frame
from bench.run import worker
from solvers import Solution, Status

#: the parts of a replay source, in the order they are written (problems last: its
#: presence marks the source complete, as ``load_source`` checks)
SOURCE_TABLES = (storage.TRAJECTORIES, storage.RUNS, storage.PROBLEMS)


class SourceFailed(Exception):
    """The replay source of a scenario could not be made within the job time limit."""

    def __init__(self, outcome: str, message: str) -> None:
        super().__init__(message)
        self.outcome = outcome


def source_sequence(problems: pd.DataFrame) -> worker.QPSequence:
    """The replay sequence of a source's problems rows (``problem_rows``' inverse): its
    QPs in step order, each with the reference's status and answer."""
    qps, refs = [], []
    r: Any  # one row of the problems table
    for r in problems.sort_values("step").itertuples(index=False):
        qps.append(qp_of_row(r))
        u = np.asarray(r.u_ref, dtype=float) if len(r.u_ref) else None
        refs.append(Solution(Status(r.ref_status), u=u))
    return worker.QPSequence(qps, refs)


def load_source(out: Path, scenario: str) -> worker.QPSequence | None:
    """The stored replay sequence of ``scenario`` (so a resumed run replays the same QPs)."""
    if not storage.has_part(out, storage.PROBLEMS, storage.source_key(scenario)):
        return None
    return source_sequence(storage.read_part(out, storage.PROBLEMS, storage.source_key(scenario)))


def source_frames(api: ScenarioAPI, name: str, scenario: Any) -> dict[str, pd.DataFrame]:
    """Drive the closed loop of ``scenario`` once with the reference solver: the replay
    source's rows of each table in ``SOURCE_TABLES`` (nothing written)."""
    ref = solvers.make(storage.REFERENCE, storage.REFERENCE_PROFILE)
    traj = api.simulate(scenario, ref)
    seq = worker.QPSequence(list(traj.qps), list(traj.solutions))
    args = (name, storage.REFERENCE, storage.REFERENCE_PROFILE, "replay")
    return {
        storage.TRAJECTORIES: trajectory_frame(traj, *args),
        storage.RUNS: run_row(traj.summary(), *args, judged=closed_loop_figures(traj)),
        storage.PROBLEMS: problem_rows(*args, seq),
    }


def write_source(out: Path, name: str, frames: dict[str, pd.DataFrame]) -> None:
    """Write the replay source parts of ``name`` (``source_frames``), problems last."""
    key = storage.source_key(name)
    for table in SOURCE_TABLES:
        storage.write_part(out, table, key, frames[table])


def stored_sequence(frames: dict[str, pd.DataFrame]) -> worker.QPSequence:
    """The replay sequence ``load_source`` reads back once ``frames`` are written: the
    problems rows through the same Arrow conversion as the stored part (float64 is kept
    exactly by Parquet), so jobs replay the QPs that a resume replays."""
    problems = storage.to_table(storage.PROBLEMS, frames[storage.PROBLEMS]).to_pandas()
    return source_sequence(problems)
