"""The one reader of the claims files (bench/results/claims_file.py), through both loaders:
the paper's claims (claims.py) and the literature's (literature.py) refuse the same bad
input with the same words."""

from __future__ import annotations

import pytest

from bench.errors import DataFileError
from bench.report.sections import literature
from bench.results import claims

PAPER = '[[claim]]\nid = "a"\nscenario = "s"\ntext = "t"\nkind = "tracking"\nmax_error_mm = 1\n'
LIT = (
    '[[claim]]\nid = "a"\nscenario = "s"\npaper = "P"\ntext = "t"\nkind = "tracking"\n'
    "max_error_mm = 1\n"
)
LOADERS = [(claims.load_claims, PAPER), (literature.load_claims, LIT)]


@pytest.mark.parametrize("load, good", LOADERS)
def test_a_good_entry_loads(tmp_path, load, good):
    p = tmp_path / "c.toml"
    p.write_text(good)
    [c] = load(p)
    assert (c.id, c.scenario, c.kind, c.params) == ("a", "s", "tracking", {"max_error_mm": 1})


@pytest.mark.parametrize("load, good", LOADERS)
@pytest.mark.parametrize(
    "change, words",
    [
        (lambda g: g + g, ["c.toml", "claim[1] (a)", "used twice"]),
        (lambda g: g.replace('text = "t"', 'text = ""'), ["c.toml", "claim[0]", "text = ''"]),
        (lambda g: g.replace('id = "a"', "id = 3"), ["c.toml", "claim[0]", "id = 3"]),
        (lambda g: g + "[oops]\nx = 1\n", ["c.toml", "oops", "the file holds [[claim]]"]),
        (lambda g: g.replace("[[claim]]", "[[claim"), ["c.toml", "not valid TOML"]),
        (lambda g: g.replace("kind =", "sort ="), ["c.toml", "claim[0]", "lacks 'kind'"]),
    ],
)
def test_both_loaders_refuse_bad_input_naming_file_entry_and_value(
    tmp_path, load, good, change, words
):
    p = tmp_path / "c.toml"
    p.write_text(change(good))
    with pytest.raises(DataFileError) as err:
        load(p)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


@pytest.mark.parametrize("load, good", LOADERS)
def test_a_missing_file_is_a_data_file_error(tmp_path, load, good):
    with pytest.raises(DataFileError, match="nope.toml: unreadable"):
        load(tmp_path / "nope.toml")
