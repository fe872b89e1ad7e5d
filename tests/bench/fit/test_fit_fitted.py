"""The shipped fitted scenarios reproduce the claims recorded when they were fitted."""

from __future__ import annotations

import pytest

import scenarios
import solvers
from bench.fit.fitted import judge, load_fitted
from bench.fit.search import lean_frame
from bench.results.claims import load_claims

FITTED = load_fitted()


@pytest.mark.parametrize("fit", FITTED, ids=[f.case for f in FITTED])
def test_fitted_scenarios_reproduce_their_recorded_claims(fit):
    frames = {
        name: lean_frame(scenarios.simulate(scenarios.load(name), solvers.make("reference")))
        for name in (fit.scenario, fit.free)
    }
    verdicts = judge(load_claims(), frames.get, [fit])
    held = tuple(v.claim.id for v in verdicts if v.match is True)
    assert held == fit.held
    assert sum(v.match is not None for v in verdicts) == fit.judged


def test_every_fitted_value_names_its_search():
    for fit in FITTED:
        text = (scenarios.config.DATA_DIR / f"{fit.scenario}.toml").read_text()
        assert "fitted" in text and "bench fit" in fit.search
        assert scenarios.load(fit.scenario).name == fit.scenario
