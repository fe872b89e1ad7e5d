"""Checks a results folder against its ledger: every finished job's parts are there, are
readable, and hold the rows the ledger recorded.

``bench report``, ``bench compare`` and ``bench run --resume`` call ``verify`` before they
use a folder: report and compare refuse a damaged folder naming what is wrong; resume
forgets the damaged jobs (and drops their parts) so that it runs them again.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pyarrow.parquet as pq

from bench.results import storage

#: the parts a replay source must have (``bench.run.sources.write_source`` writes all three)
SOURCE_TABLES = (storage.TRAJECTORIES, storage.RUNS, storage.PROBLEMS)


@dataclass(frozen=True)
class Damage:
    """One missing or damaged part: the key (job id or replay source), table, what is wrong."""

    key: str
    table: str
    what: str
    source: bool = False  # a scenario's replay source, not a ledger job

    def __str__(self) -> str:
        kind = "replay source" if self.source else "job"
        return f"{kind} {self.key}: {self.table} part {self.what}"


def _recorded(row: dict) -> dict[str, int | None]:
    """The parts the ledger row says were written, with their row counts (None: not
    recorded by the version of `bench run` that wrote the folder; then steps only)."""
    raw = row.get("parts")
    if isinstance(raw, str) and raw:
        try:
            parsed = json.loads(raw)
        except ValueError:
            return {storage.STEPS: None}
        if isinstance(parsed, dict):
            return {str(k): (int(v) if isinstance(v, int) else None) for k, v in parsed.items()}
    return {storage.STEPS: None}


def _check(out: Path, table: str, key: str, rows: int | None, source: bool) -> Damage | None:
    path = storage.part_path(out, table, key)
    if not path.is_file():
        return Damage(key, table, f"missing ({path.relative_to(out)})", source)
    try:
        md = pq.read_metadata(path)
        n = md.num_rows
        found = storage.stored_key(md.metadata)
    except Exception as exc:  # truncated, garbage, not parquet
        return Damage(key, table, f"unreadable ({type(exc).__name__})", source)
    if found is not None and found != key:  # another job's part copied over this one's
        return Damage(key, table, f"holds the rows of job {found!r}", source)
    if rows is not None and n != rows:
        return Damage(key, table, f"holds {n} rows, the ledger recorded {rows}", source)
    return None


def verify(out: Path | str, ledger: storage.Ledger | None = None) -> list[Damage]:
    """Every missing or damaged part of the folder's finished jobs and replay sources.

    Parameters
    ----------
    out : Path or str
        The results folder.
    ledger : storage.Ledger, optional
        Its ledger, if already read.

    Returns
    -------
    list of Damage
        Empty when the folder is whole.

    Raises
    ------
    storage.StorageError
        When the ledger itself is unreadable.
    """
    out = Path(out)
    ledger = ledger if ledger is not None else storage.Ledger(out)
    damage: list[Damage] = [
        Damage(k, storage.JOBS, f"row held {n} times in jobs.parquet")
        for k, n in sorted(ledger.duplicates.items())
    ]
    replayed: list[str] = []
    for row in ledger.rows:
        if row.get("outcome") != "done":
            continue
        key = str(row["job_id"])
        recorded = _recorded(row)
        if not recorded:  # every finished job writes its steps at least
            recorded = {storage.STEPS: None}
            damage.append(Damage(key, "every", "unrecorded (its ledger row lists no parts)"))
        for table, rows in recorded.items():
            if table not in storage.PART_TABLES:
                damage.append(Damage(key, table, "is not a table of this schema"))
                continue
            d = _check(out, table, key, rows, source=False)
            if d is not None:
                damage.append(d)
        if row.get("mode") == "replay":
            replayed.append(str(row["scenario"]))
    for scenario in dict.fromkeys(replayed):
        key = storage.source_key(scenario)
        for table in SOURCE_TABLES:
            d = _check(out, table, key, None, source=True)
            if d is not None:
                damage.append(d)
    return damage


def describe(damage: list[Damage], limit: int = 3) -> str:
    """One line naming the first ``limit`` damaged parts and how many more there are."""
    head = "; ".join(str(d) for d in damage[:limit])
    more = f" (and {len(damage) - limit} more)" if len(damage) > limit else ""
    return head + more


def done_keys(ledger: storage.Ledger) -> list[str]:
    """The part keys a reader may use: every finished job, and the replay sources of the
    scenarios it replayed."""
    keys = [str(r["job_id"]) for r in ledger.rows if r.get("outcome") == "done"]
    scen = {str(r["scenario"]) for r in ledger.rows if r.get("mode") == "replay"}
    return keys + [storage.source_key(s) for s in sorted(scen)]


def verified_ledger(path: Path, error: type[Exception], hint: str = "") -> storage.Ledger:
    """The ledger of the results folder ``path`` once every recorded part is verified.

    Parameters
    ----------
    path : Path
        The results folder.
    error : exception class
        Raised, with a one-line message, when ``path`` is no results folder, its ledger
        cannot be read, or a part is missing or damaged (the reader's own error class).
    hint : str
        Appended to the damage message (for instance how to finish the run).
    """
    if not (path / "jobs.parquet").is_file():
        raise error(f"{path}: not a results folder (no jobs.parquet)")
    try:
        ledger = storage.Ledger(path)
        damage = verify(path, ledger)
    except storage.StorageError as exc:
        raise error(str(exc)) from None
    if damage:
        raise error(f"{path}: {len(damage)} part(s) missing or damaged: {describe(damage)}{hint}")
    return ledger
