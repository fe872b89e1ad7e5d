"""bench.results.storage: schemas, atomic parts, reading folders back, the ledger."""

from __future__ import annotations

import math
import os

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.results import storage
from tests.bench.report_runs import step_row


def _job_row(job_id="s/a/mid/replay", outcome="done"):
    sc, so, pr, md = job_id.split("/")
    return {
        "job_id": job_id,
        "scenario": sc,
        "solver": so,
        "profile": pr,
        "mode": md,
        "outcome": outcome,
        "message": "",
        "wall_time": 1.5,
        "repeats": 5,
        "worker_pid": 123,
        "timing": True,
        "finished": "2025-01-01T00:00:00+00:00",
    }


def test_ledger_roundtrip_replaces_not_duplicates(tmp_path):
    led = storage.Ledger(tmp_path)
    led.add(_job_row())
    led.add(_job_row("s/b/mid/replay", "crashed"))
    led.add(_job_row())  # the same job again replaces its row
    again = storage.Ledger(tmp_path)
    assert sorted(again.done_ids()) == ["s/a/mid/replay", "s/b/mid/replay"]
    table = pq.read_table(tmp_path / "jobs.parquet")
    assert table.schema.equals(storage.SCHEMAS["jobs"])
    with pytest.raises(ValueError, match="outcome"):
        led.add(_job_row(outcome="fine"))


def test_parts_are_atomic_and_read_back_as_one_table(tmp_path):
    steps = pd.DataFrame(
        [
            step_row(step=k, iterations=math.nan, u=[0.1, 0.2], raw_status="solved")
            for k in range(3)
        ]
    )
    storage.write_part(tmp_path, "steps", "s/a/mid/replay", steps)
    storage.write_part(
        tmp_path, "steps", "s/b/mid/replay", steps.assign(solver="b", u=[[], [1.0], [2.0]])
    )
    storage.write_part(tmp_path, "steps", "s/a/mid/replay", steps)  # rewrite: replaces
    folder = tmp_path / "steps.parquet"
    assert sorted(p.name for p in folder.iterdir()) == [
        storage.part_name("s/a/mid/replay"),
        storage.part_name("s/b/mid/replay"),
    ]
    via_pandas = pd.read_parquet(folder)
    via_storage = storage.read_table(tmp_path, "steps")
    assert len(via_pandas) == len(via_storage) == 6
    assert list(via_storage.columns) == storage.SCHEMAS["steps"].names
    # a leftover hidden temp file (a writer killed mid-write) is ignored by both readers
    (folder / ".s__c.parquet.xyz.tmp").write_bytes(b"partial")
    assert len(pd.read_parquet(folder)) == len(storage.read_table(tmp_path, "steps")) == 6


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_atomic_writes_create_files_as_open_does_and_leave_no_temp_file(tmp_path, umask):
    table = pa.table({"x": [1.0]})
    old = os.umask(umask)
    try:
        storage.write_text_atomic("a", tmp_path / "a.txt")
        storage.write_json_atomic({"a": 1}, tmp_path / "a.json")
        storage.write_atomic(table, tmp_path / "a.parquet")
    finally:
        os.umask(old)
    for name in ("a.txt", "a.json", "a.parquet"):
        mode = (tmp_path / name).stat().st_mode & 0o777
        assert mode == 0o666 & ~umask, (name, oct(mode))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "a.parquet", "a.txt"]


def test_schema_is_enforced(tmp_path):
    bad = pd.DataFrame([{"scenario": "s", "solver": "a"}])
    with pytest.raises(ValueError, match="missing column"):
        storage.write_part(tmp_path, "steps", "k", bad)
    with pytest.raises(ValueError, match="unknown part table"):
        storage.write_part(tmp_path, "jobs", "k", bad)


def test_trajectory_parts_with_different_columns_are_unified(tmp_path):
    keys = {"scenario": "s", "solver": "a", "profile": "mid", "mode": "closed_loop"}
    storage.write_part(
        tmp_path, "trajectories", "p1", pd.DataFrame([{**keys, "step": 0, "q_0": 1.0, "q_1": 2.0}])
    )
    storage.write_part(
        tmp_path,
        "trajectories",
        "p2",
        pd.DataFrame([{**keys, "step": 0, "q_0": 1.0, "q_1": 2.0, "q_2": 3.0}]),
    )
    df = storage.read_table(tmp_path, "trajectories")
    assert len(df) == 2 and "q_2" in df and df["q_2"].isna().sum() == 1


def test_trajectory_parts_of_pandas_2_and_3_string_types_read_as_one(tmp_path):
    # pandas 3 hands pyarrow its str columns as large_string, pandas 2 as string
    keys = {"scenario": "s", "solver": "a", "profile": "mid", "mode": "closed_loop"}
    frame = pd.DataFrame([{**keys, "step": 0, "status": "optimal"}])
    table = pa.Table.from_pandas(frame, preserve_index=False)

    def strings_as(kind):
        fields = [
            f.with_type(kind)
            if pa.types.is_string(f.type) or pa.types.is_large_string(f.type)
            else f
            for f in table.schema
        ]
        return table.cast(pa.schema(fields))

    large, plain = strings_as(pa.large_string()), strings_as(pa.string())
    # a folder an earlier version wrote: one part of each kind, as they land on disk
    folder = tmp_path / "trajectories.parquet"
    folder.mkdir()
    pq.write_table(large, folder / storage.part_name("p1"))
    pq.write_table(plain, folder / storage.part_name("p2"))
    df = storage.read_table(tmp_path, "trajectories")
    assert len(df) == 2 and list(df["status"]) == ["optimal", "optimal"]
    # what is written now has one string type whatever pandas made of the frame
    written = storage.to_table("trajectories", frame)
    assert all(not pa.types.is_large_string(f.type) for f in written.schema)
    assert written.schema.field("status").type == pa.string()


def test_unwritten_table_reads_empty_with_schema(tmp_path):
    df = storage.read_table(tmp_path, "runs")
    assert df.empty and list(df.columns) == storage.SCHEMAS["runs"].names


def test_part_names_are_safe():
    assert (
        storage.part_name("case_i/qpsolvers-daqp/mid/replay")
        == "case_i~2Fqpsolvers-daqp~2Fmid~2Freplay.parquet"
    )
    assert "/" not in storage.part_name("a b/c:d/e/f")
    # issue 10: names that collapsed to one part, or that pyarrow would skip
    names = ["my case/x/mid/replay", "my_case/x/mid/replay", "my~20case/x/mid/replay"]
    assert len({storage.part_name(k) for k in names}) == 3
    for key in ("_hidden/x/mid/replay", ".dot/x/mid/replay", "../up/x/mid/replay"):
        name = storage.part_name(key)
        assert not name.startswith(("_", ".")) and "/" not in name and ".." not in name[:-8]


@given(st.text(min_size=1, max_size=300), st.text(min_size=1, max_size=300))
@settings(max_examples=200, deadline=None)
def test_part_names_are_injective_and_fit_a_file_system(a, b):
    na, nb = storage.part_name(a), storage.part_name(b)
    assert (na == nb) == (a == b)
    assert len(na.encode()) <= 255 and "/" not in na and "\x00" not in na
    assert not na.startswith(("_", ".")) and na.endswith(".parquet")
