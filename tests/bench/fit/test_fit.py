"""bench.fit: the search space's validation, the readings' skips, the search's determinism."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bench.errors import DataFileError
from bench.fit import build_reading, draw, evaluate_readings, load_space
from bench.fit.reading import ReadingSkipped
from bench.fit.robustness import perturbations, study
from bench.fit.search import run_search
from bench.fit.space import draw_near
from scenarios.config import merged_data

SPACES = Path(__file__).resolve().parents[3] / "bench" / "fit" / "spaces"

# a 1.5 s slice of case (i) (30 steps) keeps each reading's two closed loops cheap
SHORT = 'base = "case_i"\nname = "case_i"\n[path]\nduration_s = 1.5\n'

SPACE = """
case = "{case}"
printed_start_mm = [210.0, 0.0]
readings = 3
seed = 7
[params]
obstacle_x_mm = {{ range = [250.0, 270.0], step = 1.0 }}
obstacle_y_mm = {{ range = [260.0, 280.0] }}
d_min_mm = {{ values = [40.0, 45.0] }}
policy = {{ values = ["inverted_eq13", "paper_literal"] }}
mf_scale = {{ range = [0.8, 1.2], step = 0.1 }}
angles = {{ value = "relative" }}
start = {{ values = ["end_effector", "printed_ik"] }}
{extra}
"""


def space_file(tmp_path, extra: str = "", **params) -> object:
    case = tmp_path / "case.toml"
    case.write_text(SHORT)
    p = tmp_path / "space.toml"
    p.write_text(SPACE.format(case=case, extra=extra))
    return p


@pytest.mark.parametrize(
    "replace, match",
    [
        ("range = [250.0, 270.0]", r"params.obstacle_x_mm.range = \[270.0, 250.0\].*inverted"),
        ("range = [260.0, 280.0]", r"params.obstacle_y_mm.range = \[260.0, 260.0\].*empty"),
        ("values = [40.0, 45.0]", r"params.d_min_mm.values = \[\]"),
        ('value = "relative"', r"params.angles.value = 'diagonal'"),
    ],
)
def test_bad_ranges_and_values_are_refused_naming_file_key_value(tmp_path, replace, match):
    p = space_file(tmp_path)
    bad = {
        "range = [250.0, 270.0]": "range = [270.0, 250.0]",
        "range = [260.0, 280.0]": "range = [260.0, 260.0]",
        "values = [40.0, 45.0]": "values = []",
        'value = "relative"': 'value = "diagonal"',
    }[replace]
    p.write_text(p.read_text().replace(replace, bad))
    with pytest.raises(DataFileError, match=match) as exc:
        load_space(p)
    assert str(p) in str(exc.value)


def test_unknown_parameter_and_key_are_refused(tmp_path):
    p = space_file(tmp_path, extra="obstacle_colour = { value = 1.0 }")
    with pytest.raises(DataFileError, match=r"params.obstacle_colour .*a known parameter"):
        load_space(p)
    p = space_file(tmp_path, extra="[refine]\nrounds = -1\n")
    with pytest.raises(DataFileError, match=r"refine.rounds = -1"):
        load_space(p)


def test_same_seed_and_space_give_the_same_readings(tmp_path):
    sp = load_space(space_file(tmp_path))
    assert draw(sp) == draw(sp) and len(draw(sp)) == 3
    assert draw(sp, seed=8) != draw(sp)
    for r in draw(sp, 50):
        assert 250 <= r["obstacle_x_mm"] <= 270 and r["obstacle_x_mm"] == int(r["obstacle_x_mm"])
        assert r["d_min_mm"] in (40.0, 45.0) and r["angles"] == "relative"


def test_invalid_readings_are_skipped_with_the_reason(tmp_path):
    sp = load_space(space_file(tmp_path))
    data = merged_data(sp.case)
    # the obstacle over the start pose's first link
    with pytest.raises(ReadingSkipped, match="clear of the arm's start pose"):
        build_reading(
            0, {"obstacle_x_mm": 20.0, "obstacle_y_mm": 100.0}, data, (210, 0), tmp_path, "r"
        )
    # a printed start no configuration reaches (2 m from the base)
    with pytest.raises(ReadingSkipped, match="no configuration"):
        build_reading(0, {"start": "printed_ik"}, data, (2000.0, 0.0), tmp_path, "r")
    rows = evaluate_readings(sp, [{"obstacle_x_mm": 20.0, "obstacle_y_mm": 100.0}], tmp_path)
    assert rows[0].skipped and rows[0].verdicts == () and rows[0].judged == 0


def test_search_is_deterministic_and_writes_every_reading(tmp_path):
    sp = load_space(space_file(tmp_path))
    a = run_search(sp, tmp_path / "a", workers=1)
    b = run_search(sp, tmp_path / "b", workers=2)  # the pool gives the same rows
    assert [r.values for r in a.rows] == [r.values for r in b.rows]
    assert [r.verdicts for r in a.rows] == [r.verdicts for r in b.rows]
    ta = pd.read_csv(tmp_path / "a" / "readings.csv").drop(columns="wall_s")
    tb = pd.read_csv(tmp_path / "b" / "readings.csv").drop(columns="wall_s")
    pd.testing.assert_frame_equal(ta, tb)
    assert len(ta) == 3 and set(ta["status"]) <= {"scored", "skipped"}
    # every scored reading judges the case's claims (i.* and t.1, t.2)
    scored = [r for r in a.rows if not r.skipped]
    assert scored and all(r.judged == 9 for r in scored)
    best = a.best()
    assert best is not None and best.held == max(r.held for r in scored)
    assert (tmp_path / "a" / "best.toml").read_text().count("[robot]") == 1


def test_robustness_classifies_each_claim(tmp_path):
    sp = load_space(space_file(tmp_path))
    best_values = {"obstacle_x_mm": 260.0, "obstacle_y_mm": 270.0, "d_min_mm": 40.0}
    labelled = perturbations({**best_values, "policy": "inverted_eq13"}, sp)
    labels = [lab for lab, _ in labelled]
    assert labels == [
        "obstacle x -3 mm",
        "obstacle x +3 mm",
        "obstacle y -3 mm",
        "obstacle y +3 mm",
        "d_min -5 mm",
        "d_min +5 mm",
        "policy paper_literal",
        "membership x0.9",
        "membership x1.1",
    ]
    rows = evaluate_readings(sp, [best_values] + [v for _, v in labelled[:2]], tmp_path)
    table = study(rows, rows[0], [(labels[0], rows[1]), (labels[1], rows[2])])
    by = {t.claim: t for t in table}
    # over 1.5 s nothing comes into danger: the joint claims never hold, for that reason
    assert by["i.2"].verdict == "never" and "on 0 steps" in by["i.2"].reason
    # tracking holds under all three
    assert by["t.2"].verdict == "robust" and by["t.2"].share == 1.0


def test_cli_refuses_a_case_the_space_does_not_search(tmp_path, capsys):
    from bench.cli import main as cli

    rc = cli.main(
        [
            "fit",
            "--case",
            "case_ii",
            "--space",
            str(SPACES / "case_i.toml"),
            "--out",
            str(tmp_path),
        ]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "--case 'case_ii'" in err and "searches 'case_i'" in err
    bad = tmp_path / "bad.toml"
    bad.write_text(SPACE.format(case="case_i", extra="").replace("[250.0, 270.0]", "[9.0, 1.0]"))
    rc = cli.main(["fit", "--case", "case_i", "--space", str(bad), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "params.obstacle_x_mm.range" in err


def test_the_shipped_spaces_load():
    for name in ("case_i", "case_i_phase2", "case_ii"):
        sp = load_space(SPACES / f"{name}.toml")
        assert sp.case in ("case_i", "case_ii") and sp.readings > 0 and sp.refine["rounds"] == 2


def test_dask_client_gives_the_same_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    sp = load_space(space_file(tmp_path))
    readings = draw(sp)
    serial = evaluate_readings(sp, readings, tmp_path / "s")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1) as client:
        rows = evaluate_readings(sp, readings, tmp_path / "d", client=client)
        res = run_search(sp, tmp_path / "run", client=client)
    assert [(r.values, r.verdicts, r.skipped) for r in rows] == [
        (r.values, r.verdicts, r.skipped) for r in serial
    ]
    assert [r.verdicts for r in res.rows] == [r.verdicts for r in serial]
    assert '"engine": "dask' in (tmp_path / "run" / "search.json").read_text()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), width=st.floats(0.01, 1.0))
def test_draws_and_refinements_stay_in_their_ranges(tmp_path_factory, seed, width):
    sp = load_space(space_file(tmp_path_factory.mktemp("s")))
    first = draw(sp, 5, seed)
    for r in first + draw_near(sp, first, 10, width, [seed, 1]):
        assert 250.0 <= r["obstacle_x_mm"] <= 270.0 and r["obstacle_x_mm"] == round(
            r["obstacle_x_mm"]
        )
        assert 260.0 <= r["obstacle_y_mm"] <= 280.0
        assert 0.8 - 1e-9 <= r["mf_scale"] <= 1.2 + 1e-9
        assert r["policy"] in ("inverted_eq13", "paper_literal")
