"""The results folder on disk: table schemas, atomic writes, the job ledger, reading back.

Layout (see docs/RESULTS.md): ``jobs.parquet`` is one file, rewritten atomically after
each finished job (it is the ledger ``--resume`` reads). ``steps.parquet``,
``problems.parquet``, ``trajectories.parquet`` and ``runs.parquet`` are folders of part
files, one part per job (pyarrow's dataset layout), each written atomically; rewriting one
growing file after every job would cost time quadratic in the suite's size. A part's name
is derived from its job, so rerunning a job replaces its part and never duplicates it.
``pandas.read_parquet(folder)`` reads a folder as one table; ``read_table`` also unifies
column sets that differ between parts (trajectories of robots with different joint counts).
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
from pathlib import Path
from typing import Any, Callable

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from bench.errors import BenchError, SchemaError, SelectionError


class StorageError(BenchError, ValueError):
    """A results folder (or one of its files) that cannot be read as written."""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:200] if text else ""


JOBS = "jobs"
STEPS = "steps"
PROBLEMS = "problems"
TRAJECTORIES = "trajectories"
RUNS = "runs"
PART_TABLES = (STEPS, PROBLEMS, TRAJECTORIES, RUNS)
#: the Parquet key-value metadata entry of a part naming its job key (checked on read, so a
#: part copied over another job's is told apart even with the same row count)
PART_KEY = b"bench.part_key"

OUTCOMES = ("done", "crashed", "timed_out", "error")

_f64 = pa.float64()
_str = pa.string()
_list = pa.list_(pa.float64())

SCHEMAS: dict[str, pa.Schema] = {
    JOBS: pa.schema(
        [
            ("job_id", _str),
            ("scenario", _str),
            ("solver", _str),
            ("profile", _str),
            ("mode", _str),
            ("outcome", _str),
            ("message", _str),
            ("wall_time", _f64),
            ("repeats", pa.int64()),
            ("worker_pid", pa.int64()),
            ("timing", pa.bool_()),
            ("finished", _str),
            ("parts", _str),
            ("host", _str),
            ("worker", _str),
            ("load_before", _f64),
            ("load_after", _f64),
        ]
    ),
    STEPS: pa.schema(
        [
            ("scenario", _str),
            ("solver", _str),
            ("profile", _str),
            ("mode", _str),
            ("step", pa.int64()),
            ("repeat", pa.int64()),
            ("status", _str),
            ("setup_time", _f64),
            ("solve_time", _f64),
            ("call_time", _f64),
            ("native_time", _f64),
            ("iterations", _f64),
            ("u", _list),
            ("err_u", _f64),
            ("obj_gap", _f64),
            ("eq_residual", _f64),
            ("bound_violation", _f64),
            ("stationarity", _f64),
            ("ineq_violation", _f64),
            ("complementarity", _f64),
            # the solver's multipliers (null: none) and qpbenchmark's measures
            ("dual_residual", _f64),
            ("duality_gap", _f64),
            ("dual_eq", _list),
            ("dual_lower", _list),
            ("dual_upper", _list),
            ("dual_rows", _list),
            ("qpb_success", pa.bool_()),
            ("passed", pa.bool_()),
            ("fallback", pa.bool_()),
            ("network_time", _f64),
            ("raw_status", _str),
            ("info_times", _str),
        ]
    ),
    PROBLEMS: pa.schema(
        [
            ("scenario", _str),
            ("source", _str),
            ("profile", _str),
            ("mode", _str),
            ("step", pa.int64()),
            ("n", pa.int64()),
            ("m", pa.int64()),
            ("p", pa.int64()),
            ("G", _list),
            ("uhat", _list),
            ("A", _list),
            ("b", _list),
            ("lb", _list),
            ("ub", _list),
            ("C", _list),
            ("d", _list),
            ("u_ref", _list),
            ("ref_status", _str),
            ("f_ref", _f64),
        ]
    ),
    RUNS: pa.schema(
        [
            ("scenario", _str),
            ("solver", _str),
            ("profile", _str),
            ("mode", _str),
            ("steps", pa.int64()),
            ("max_path_error", _f64),
            ("rms_path_error", _f64),
            ("min_clearance", _f64),
            ("min_clearance_per_link", _list),
            ("collisions", pa.int64()),
            ("fallbacks", pa.int64()),
            ("model_collisions", pa.int64()),
            ("possible_collisions", pa.int64()),
            ("min_clearance_swept", _f64),
            ("judge_disagreements", pa.int64()),
            ("fallback_kinds", _str),
        ]
    ),
}
#: Columns every trajectories part starts with; the rest are Trajectory.frame()'s.
TRAJECTORY_KEYS = ["scenario", "solver", "profile", "mode"]


#: The solver whose closed loop makes each scenario's replay sequence (the yardstick of
#: every error), and the profile it is made with (it has no tolerance parameters).
REFERENCE = "reference"
REFERENCE_PROFILE = "default"


#: characters a part name keeps as they are; every other character (``~`` included) is
#: written as ``~XX`` per UTF-8 byte, so distinct keys never share a name
_KEEP = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_=+")
#: longest encoded stem kept whole; a longer one is cut and ends in a hash of the key
_MAX_STEM = 180


def part_name(key: str) -> str:
    """File name of the part for ``key`` (a job id such as ``case_i/osqp/mid/replay``).

    Injective and safe: ``/``, ``.``, spaces, ``~`` and every non-ASCII character are
    escaped as ``~XX`` (UTF-8 bytes), so ``my case`` and ``my_case`` get different parts; a
    leading ``_`` is escaped too (pyarrow skips names beginning with ``_`` or ``.``), and a
    name longer than the file system allows is cut and suffixed with a SHA-256 of the key.
    """
    stem = "".join(
        ch if ch in _KEEP else "".join(f"~{b:02X}" for b in ch.encode("utf-8")) for ch in key
    )
    if stem.startswith("_"):
        stem = "~5F" + stem[1:]
    if len(stem) > _MAX_STEM:
        digest = hashlib.sha256(key.encode("utf-8")).hexdigest()[:24]
        stem = f"{stem[:_MAX_STEM]}~h{digest}"
    return f"{stem}.parquet"


def part_path(results_dir: Path | str, name: str, key: str) -> Path:
    """Path of the part of table ``name`` for ``key`` inside ``results_dir``."""
    return Path(results_dir) / f"{name}.parquet" / part_name(key)


#: folders of a results folder holding scenario files (TOML): every scenario the run ran
#: (generated ones included, so a run can be replayed and resumed), and the reproducers of
#: closed-loop jobs that collided, fell back, stopped short or failed
SCENARIO_FILES = "scenarios"
REPRODUCERS = "reproducers"


def scenario_file(results_dir: Path | str, scenario: str) -> Path:
    """Where a results folder keeps the file of ``scenario``."""
    return Path(results_dir) / SCENARIO_FILES / part_name(scenario).replace(".parquet", ".toml")


def reproducer_file(results_dir: Path | str, job_id: str) -> Path:
    """Where a results folder keeps the reproducer of closed-loop job ``job_id``."""
    return Path(results_dir) / REPRODUCERS / part_name(job_id).replace(".parquet", ".toml")


def write_text_atomic(text: str, path: Path) -> None:
    """Write ``text`` to ``path`` atomically (parents created)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomic(path, "w", lambda fh: fh.write(text))


def source_key(scenario: str) -> str:
    """Part key of the replay source of ``scenario``: the reference's closed loop whose QPs
    every solver replays (its problems, trajectories and runs parts)."""
    return f"{scenario}/{REFERENCE}/{REFERENCE_PROFILE}/replay-source"


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_atomic(table: pa.Table, path: Path) -> None:
    """Write ``table`` to ``path`` via a hidden temp file in the same folder and os.replace,
    so a reader (or a killed writer) never sees a partial file. Hidden names ('.' prefix)
    are skipped by pyarrow when a folder is read as a dataset."""
    _write_atomic(path, "wb", lambda fh: pq.write_table(table, fh))
    _fsync_dir(path.parent)


def write_json_atomic(obj: Any, path: Path) -> None:
    def dump(fh: Any) -> None:
        json.dump(obj, fh, indent=2, sort_keys=False, default=str)
        fh.write("\n")

    _write_atomic(path, "w", dump)


def _create_temp_beside(path: Path) -> tuple[int, str]:
    """A new hidden temp file beside ``path``, open for writing: its descriptor and name.

    Created with mode 0666 less the umask, as ``open`` creates a file (``tempfile.mkstemp``
    makes it 0600, which the rename would pass on to ``path``)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            return os.open(tmp, flags, 0o666), str(tmp)
        except FileExistsError:
            continue
    raise FileExistsError(f"{path.parent}: no free temp file name for {path.name}")


def _write_atomic(path: Path, mode: str, write: Callable[[Any], None]) -> None:
    """Write through ``write(fh)`` into a hidden temp file beside ``path``, fsync, rename.

    The file gets the mode of any file the process creates (0666 less the umask, 0644
    usually): ``mkstemp`` makes its temp file 0600, which the rename would keep."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temp_beside(path)
    try:
        with os.fdopen(fd, mode) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def to_table(name: str, df: pd.DataFrame) -> pa.Table:
    """Convert ``df`` to the fixed schema of table ``name`` (columns checked, dtypes cast).

    Trajectories have no fixed schema beyond their key columns: their columns come from
    ``scenarios.Trajectory.frame()``.
    """
    if name == TRAJECTORIES:
        missing = [c for c in TRAJECTORY_KEYS if c not in df.columns]
        if missing:
            raise SchemaError(f"trajectories part lacks key column(s) {missing}")
        return plain_strings(pa.Table.from_pandas(df, preserve_index=False))
    schema = SCHEMAS[name]
    missing = [c for c in schema.names if c not in df.columns]
    extra = [c for c in df.columns if c not in schema.names]
    if missing or extra:
        raise SchemaError(
            f"{name} table: missing column(s) {missing}, unexpected column(s) {extra}"
        )
    return pa.Table.from_pandas(df[schema.names], schema=schema, preserve_index=False)


def plain_strings(table: pa.Table) -> pa.Table:
    """``table`` with its ``large_string`` columns cast to ``string``.

    pandas 3 hands pyarrow its ``str`` columns as ``large_string``, pandas 2 its object
    columns as ``string``: without one type, parts written under the two would not
    concatenate ("Unable to merge"). Applied to every trajectory part written and read.
    """
    fields = [
        f.with_type(pa.string()) if pa.types.is_large_string(f.type) else f for f in table.schema
    ]
    schema = pa.schema(fields, metadata=table.schema.metadata)
    return table if schema.equals(table.schema) else table.cast(schema)


def write_part(results_dir: Path, name: str, key: str, df: pd.DataFrame) -> Path:
    """Write one job's rows of table ``name`` as its part file (atomically); returns the path."""
    if name not in PART_TABLES:
        raise SelectionError.unknown("part table", name, PART_TABLES)
    path = part_path(results_dir, name, key)
    table = to_table(name, df)
    meta = {**(table.schema.metadata or {}), PART_KEY: key.encode("utf-8")}
    write_atomic(table.replace_schema_metadata(meta), path)
    return path


def stored_key(metadata: dict[bytes, bytes] | None) -> str | None:
    """The job key a part's Parquet key-value ``metadata`` names (``PART_KEY``); None for a
    part written before parts named their job."""
    raw = (metadata or {}).get(PART_KEY)
    return None if raw is None else raw.decode("utf-8", "replace")


def check_identity(path: Path, key: str, metadata: dict[bytes, bytes] | None) -> None:
    """Raise StorageError when the part at ``path`` names another job than ``key`` (a part
    copied over another job's, same row count or not)."""
    found = stored_key(metadata)
    if found is not None and found != key:
        raise StorageError(f"{path}: part of job {found!r}, not of {key!r}")


def write_job_parts(
    results_dir: Path, key: str, tables: dict[str, pd.DataFrame | None]
) -> dict[str, int]:
    """Write one job's parts (tables whose frame is None are skipped) and return the row
    count of each written part: what the ledger's ``parts`` column records, so that
    ``bench.results.folder.verify`` can tell a missing or truncated part."""
    counts: dict[str, int] = {}
    for name, df in tables.items():
        if df is not None:
            write_part(results_dir, name, key, df)
            counts[name] = int(len(df))
    return counts


def has_part(results_dir: Path, name: str, key: str) -> bool:
    return part_path(results_dir, name, key).is_file()


def read_part(results_dir: Path | str, name: str, key: str) -> pd.DataFrame:
    """The rows of one part of table ``name`` (it must exist: see ``has_part``); raises
    StorageError when the part names another job."""
    path = part_path(results_dir, name, key)
    table = pq.read_table(path)
    check_identity(path, key, table.schema.metadata)
    return table.to_pandas()


def drop_parts(results_dir: Path | str, key: str) -> None:
    """Remove every part of ``key`` (what a killed earlier attempt of a job may have left)."""
    for name in PART_TABLES:
        path = part_path(results_dir, name, key)
        if path.exists():
            path.unlink()


def read_table(results_dir: Path | str, name: str, keys: list[str] | None = None) -> pd.DataFrame:
    """Read table ``name`` (a single file or a folder of parts) as one DataFrame.

    Parts whose column sets differ are unified (missing columns become null). A table
    that was never written reads as an empty frame with its schema's columns. With
    ``keys``, only those keys' parts are read (absent ones skipped): the ledger's jobs,
    so that a part a killed run left behind is never mixed in.
    """
    path = Path(results_dir) / f"{name}.parquet"
    if path.is_file():
        return pq.read_table(path).to_pandas()
    if path.is_dir():
        if keys is not None:  # each part checked to be its key's
            found = [(path / part_name(k), k) for k in keys]
            tables = []
            for p, k in found:
                if p.is_file():
                    tables.append(plain_strings(pq.read_table(p)))
                    check_identity(p, k, tables[-1].schema.metadata)
        else:
            files = sorted(
                p
                for p in path.iterdir()
                if p.suffix == ".parquet" and not p.name.startswith((".", "_"))
            )
            tables = [plain_strings(pq.read_table(p)) for p in files]
        if tables:
            return pa.concat_tables(tables, promote_options="default").to_pandas()
    schema = SCHEMAS.get(name)
    return (
        schema.empty_table().to_pandas()
        if schema is not None
        else pd.DataFrame(columns=TRAJECTORY_KEYS)
    )


class Ledger:
    """``jobs.parquet``: one row per finished job (any outcome), rewritten atomically."""

    def __init__(self, results_dir: Path) -> None:
        self.path = Path(results_dir) / f"{JOBS}.parquet"
        self.rows: list[dict[str, Any]] = []
        #: job id -> rows of that job the file holds, for every job held more than once
        self.duplicates: dict[str, int] = {}
        if self.path.exists():
            try:
                df = pq.read_table(self.path).to_pandas()
            except Exception as exc:  # garbage, truncated, not parquet: one line, no traceback
                raise StorageError(
                    f"{self.path}: unreadable ledger ({type(exc).__name__}: {_first_line(exc)})"
                ) from None
            missing = [c for c in ("job_id", "outcome") if c not in df.columns]
            if missing:
                raise StorageError(
                    f"{self.path}: not a ledger of `bench run` (no column(s) {missing})"
                )
            if "parts" not in df.columns:  # written before row counts were recorded
                df["parts"] = None
            # Keep the last row of a job should a file ever hold two (it cannot, by design);
            # ``duplicates`` names them so that readers refuse and --resume redoes the job.
            counts = df["job_id"].astype(str).value_counts()
            self.duplicates = {str(k): int(v) for k, v in counts[counts > 1].items()}
            df = df.drop_duplicates("job_id", keep="last")
            self.rows = df.to_dict("records")

    def done_ids(self) -> set[str]:
        return {r["job_id"] for r in self.rows}

    def remove(self, job_id: str) -> None:
        """Forget a job (its parts are damaged: ``--resume`` redoes it)."""
        self.rows = [r for r in self.rows if r["job_id"] != job_id]
        self.duplicates.pop(job_id, None)
        self.write()

    def add(self, row: dict[str, Any]) -> None:
        if row["outcome"] not in OUTCOMES:
            raise SchemaError(f"outcome {row['outcome']!r}; valid: {OUTCOMES}")
        self.rows = [r for r in self.rows if r["job_id"] != row["job_id"]] + [row]
        self.write()

    def write(self) -> None:
        df = pd.DataFrame(self.rows, columns=SCHEMAS[JOBS].names)
        write_atomic(to_table(JOBS, df), self.path)

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self.rows, columns=SCHEMAS[JOBS].names)
