"""``Results.replay`` / ``Results.closed_loop``: the rows of one mode (and profile) of a
results table, the one filter the report's sections share."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from bench.errors import ReportError
from bench.results.reader import Results


def _results() -> Results:
    """Four jobs' worth of rows: two modes x two profiles, in a mixed order."""
    modes = ["replay", "closed_loop", "replay", "closed_loop", "replay"]
    profiles = ["mid", "mid", "loose", "loose", "mid"]
    rows = pd.DataFrame(
        {
            "scenario": ["a", "a", "b", "b", "c"],
            "solver": ["s"] * 5,
            "mode": modes,
            "profile": profiles,
            "step": range(5),
        },
        index=[10, 11, 12, 13, 14],
    )
    return Results(Path("."), {}, rows.copy(), rows.copy(), rows.iloc[:0].copy(), rows.copy())


def test_replay_keeps_the_replay_rows_of_every_profile_with_their_index() -> None:
    res = _results()
    got = res.replay()
    assert list(got.index) == [10, 12, 14]
    assert set(got["mode"]) == {"replay"}


def test_a_profile_narrows_to_its_rows() -> None:
    res = _results()
    assert list(res.replay("mid")["scenario"]) == ["a", "c"]
    assert list(res.closed_loop("loose")["scenario"]) == ["b"]
    assert res.replay("tight").empty


@pytest.mark.parametrize("table", ["steps", "runs", "jobs"])
def test_each_table_is_filtered_as_the_steps_are(table: str) -> None:
    res = _results()
    df = getattr(res, table)
    want = df[(df["mode"] == "closed_loop") & (df["profile"] == "mid")]
    pd.testing.assert_frame_equal(res.closed_loop("mid", table), want)  # type: ignore[arg-type]


def test_an_unknown_table_is_refused_by_name() -> None:
    with pytest.raises(ReportError, match="table 'problems'"):
        _results().replay(table="problems")  # type: ignore[arg-type]
