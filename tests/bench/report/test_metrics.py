"""bench.results.metrics.performance_ratios (the Dolan-More ratios the report's profiles draw)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.results import metrics


def steps_table(times: list[list[float]], passed: list[list[bool]]) -> pd.DataFrame:
    """times[solver][step] (one repeat), one scenario/profile/mode."""
    rows = []
    for s, (ts, ps) in enumerate(zip(times, passed)):
        for k, (t, p) in enumerate(zip(ts, ps)):
            rows.append(
                {
                    "scenario": "a",
                    "solver": f"s{s}",
                    "profile": "mid",
                    "mode": "replay",
                    "step": k,
                    "repeat": 0,
                    "solve_time": t,
                    "setup_time": 0.0,
                    "iterations": 1.0,
                    "passed": p,
                }
            )
    return pd.DataFrame(rows)


def test_ratios_by_hand():
    st_ = steps_table([[1e-6, 4e-6], [2e-6, 2e-6]], [[True, True], [True, False]])
    r = metrics.performance_ratios(st_).set_index(["solver", "step"])["ratio"]
    assert r[("s0", 0)] == 1.0 and r[("s1", 0)] == 2.0
    assert r[("s0", 1)] == 1.0  # s1 failed step 1: s0 is the best that passed
    assert r[("s1", 1)] == math.inf


@settings(max_examples=60, deadline=None)
@given(
    st.integers(2, 4).flatmap(
        lambda n: st.tuples(
            st.lists(
                st.lists(st.floats(1e-7, 1e-2), min_size=5, max_size=5), min_size=n, max_size=n
            ),
            st.lists(st.lists(st.booleans(), min_size=5, max_size=5), min_size=n, max_size=n),
        )
    )
)
def test_ratio_properties(data):
    times, passed = data
    r = metrics.performance_ratios(steps_table(times, passed))
    for step, d in r.groupby("step"):
        ok = d[d["passed"]]
        assert (d.loc[~d["passed"], "ratio"] == math.inf).all()  # failures above every ratio
        if len(ok):
            assert np.isclose(ok["ratio"].min(), 1.0)  # the best passing solver is 1
            assert (ok["ratio"] >= 1.0 - 1e-12).all() and np.isfinite(ok["ratio"]).all()
        else:
            assert (d["ratio"] == math.inf).all()


def test_median_err_u_in_the_summary():
    st_ = steps_table([[1e-6, 1e-6, 1e-6]], [[True, True, True]])
    st_["err_u"] = [1e-9, 3e-9, np.nan]
    for col in ("obj_gap", "eq_residual", "bound_violation", "stationarity"):
        st_[col] = 0.0
    st_["status"] = "optimal"
    row = metrics.summarise_steps(st_).iloc[0]
    assert np.isclose(row["median_err_u"], 2e-9)
