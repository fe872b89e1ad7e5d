import functools

import numpy as np
import pytest

from scenarios.config import DATA_DIR
from scenarios.errors import ScenarioError
from scenarios.fuzzy import centroid, load_rules, triangles

RULES = load_rules(DATA_DIR / "fuzzy_paper.toml")


def skfuzzy_system(rules):
    """The same rule base built independently with scikit-fuzzy's control API."""
    import skfuzzy as fuzz  # test-only dependency (and networkx, which skfuzzy.control needs)
    from skfuzzy import control as ctrl

    class OrderedOnce(ctrl.ControlSystem):
        """skfuzzy's system, its rules' firing order worked out once: ``rules`` hands out
        a new ``RuleOrderGenerator`` on every access, so the order it caches (a networkx
        walk over the rule graph, most of a ``compute``) was redone for every input. The
        generator's own cache still follows the graph (renewed by each ``addrule``)."""

        @functools.cached_property
        def rules(self):
            return super().rules

    # The input universe must contain every triangle vertex so that skfuzzy's linear
    # interpolation of the sampled membership is exact.
    x = np.linspace(-1, 1, 401)
    cd = ctrl.Antecedent(x, "cd")
    scd = ctrl.Antecedent(x, "scd")
    out = ctrl.Consequent(rules.universe, "gamma", defuzzify_method="centroid")
    for var in (cd, scd):
        for lab, abc in zip(rules.input_labels, rules.input_mf):
            var[lab] = fuzz.trimf(var.universe, abc)
    for lab, abc in zip(rules.output_labels, rules.output_mf):
        out[lab] = fuzz.trimf(out.universe, abc)
    rule_list = [
        ctrl.Rule(
            cd[rules.input_labels[r]] & scd[rules.input_labels[c]],
            out[rules.output_labels[rules.table[r, c]]],
        )
        for r in range(len(rules.input_labels))
        for c in range(len(rules.input_labels))
    ]
    return ctrl.ControlSystemSimulation(OrderedOnce(rule_list))


def test_inference_matches_scikit_fuzzy_on_1000_random_inputs():
    sim = skfuzzy_system(RULES)
    rng = np.random.default_rng(20261213)
    x = rng.uniform(-1, 1, size=(1000, 2))
    x[:50] = np.round(x[:50] * 2) / 2  # include label peaks exactly
    ours = RULES.infer(x[:, 0], x[:, 1])
    theirs = np.empty(len(x))
    for k, (a, b) in enumerate(x):
        sim.input["cd"], sim.input["scd"] = a, b
        sim.compute()
        theirs[k] = sim.output["gamma"]
    # scikit-fuzzy inserts the clip points into the output universe (exact centroid of
    # the clipped shape); ours samples the output at the file's 801 points, which moves the
    # centroid by at most a few 1e-4 on a range of 32 (measured max 3.2e-4).
    np.testing.assert_allclose(ours, theirs, atol=1e-3)
    assert np.median(np.abs(ours - theirs)) < 1e-4


def test_triangles_and_shoulders():
    abc = np.array([[-1.0, -1.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
    m = triangles(np.array([-1.0, -0.5, 0.0, 0.5, 1.0]), abc)
    np.testing.assert_allclose(m, [[1, 0, 0], [0.5, 0.5, 0], [0, 1, 0], [0, 0.5, 0.5], [0, 0, 1]])


def test_centroid_of_symmetric_triangle_is_its_peak():
    x = np.linspace(-2, 4, 601)
    mu = triangles(x, np.array([[0.0, 1.0, 2.0]]))[:, 0]
    assert centroid(x, mu) == pytest.approx(1.0, abs=1e-12)
    assert centroid(x, np.zeros_like(x)) == 0.0


def test_table_is_monotone():
    # Reconstruction property (docs/MODEL.md gap 5): the output never increases as either
    # input decreases. Output labels are ordered NL..VPL in the file.
    order = {lab: i for i, lab in enumerate(RULES.output_labels)}
    cols = [RULES.input_labels.index(lab) for lab in ("PL", "PS", "Z", "NS", "NL")]
    rows = cols
    T = RULES.table[np.ix_(rows, cols)]
    assert (np.diff(T, axis=0) <= 0).all() and (np.diff(T, axis=1) <= 0).all()
    assert (
        RULES.output_labels[
            RULES.table[RULES.input_labels.index("PL"), RULES.input_labels.index("PL")]
        ]
        == "VPL"
    )
    assert order["VPL"] > order["Z"]


def test_strongest_inputs_give_largest_capability():
    g = RULES.infer(np.array([1.0, 0.0, -1.0]), np.array([1.0, 0.0, -1.0]))
    assert g[0] > g[1] > g[2]


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda t: t.replace("PL = [0.5, 1.0, 1.0]", "PL = [0.5, 1.0]"), "input.PL"),
        (
            lambda t: t.replace(
                'NL = ["Z", "Z", "Z", "Z", "Z"]', 'NL = ["Z", "Z", "Z", "Z", "HUGE"]'
            ),
            "rules.NL",
        ),
        (
            lambda t: t.replace("universe = [-16.0, 16.0]", "universe = [16.0, -16.0]"),
            "output.universe",
        ),
        (lambda t: t.replace("[rules]", "[rulez]"), "rules"),
        (lambda t: t.replace("Z  = [-0.5, 0.0, 0.5]", "Z  = [0.5, 0.0, -0.5]"), "input.Z"),
    ],
)
def test_malformed_rules_file_names_key(tmp_path, edit, key):
    text = (DATA_DIR / "fuzzy_paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(edit(text))
    with pytest.raises(ScenarioError) as err:
        load_rules(bad)
    assert str(bad) in str(err.value)
    assert err.value.key.startswith(key.split(".")[0])
