"""[optimize] parsing, the search space and its constraint handling, the contrast metric
(no search here; a few tiny engine batches)."""

import numpy as np
import pytest

from swarm.errors import ScenarioError
from swarm.optimize import FAIL, MIN_GAP, Space, contrast_score, contrast_scores, evaluate_candidates, parse_optimize
from swarm.scenario import loads

VARY = {"l1": [5, 50], "l2": [5, 50], "c1": [1, 20], "c2": [1, 20], "hi": [0.5, 1.5], "lo": [0.0, 1.0]}
START = {"l1": 13.0, "l2": 19.8, "c1": 6.5, "c2": 7.6, "hi": 1.2, "lo": 0.5}
PAPER_PAIR = [{"l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8, "hi": 1.02, "lo": 0.55},
              {"l1": 13.0, "l2": 17.0, "c1": 6.0, "c2": 6.9, "hi": 0.9, "lo": 0.45}]


def table(**changes):
    t = {"field_class": "triangle", "vary": dict(VARY), "fixed": {"dbdt": 0.59}, "start": dict(START)}
    t.update(changes)
    return t


def test_parse_defaults_and_loader_section():
    spec = parse_optimize(table())
    assert (spec.objective, spec.k, spec.population, spec.generations, spec.seed, spec.strategy) == (
        "velocity", 1, 32, 150, 0, "CMA_ES")
    assert spec.space.names == ("l1", "l2", "c1", "c2", "hi", "lo")
    assert spec.space.fixed == {"dbdt": 0.59, "lmin": 4.0, "phi0": 0.0, "clip": 1.0}
    start = spec.space.values(spec.space.x0)[0, 0]
    assert np.allclose(start, [START[n] for n in spec.space.names])
    # a scenario with only [optimize] loads (no [[swimmers]] or [field] needed)
    sc = loads('[scenario]\nname = "o"\n[optimize]\nfield_class = "cosine"\n'
               'vary = { l1 = [5, 50], l2 = [5, 50], c1 = [1, 20], c2 = [1, 20], hmin = [0, 1], hmax = [0, 1] }\n')
    sp = sc.sections["optimize"]
    assert sc.population is None and sp.field_class == "cosine" and sp.space.fixed["dbdt"] == 0.59
    assert np.allclose(sp.space.x0, 0.5)  # no start: the middle of every range


@pytest.mark.parametrize("changes, message", [
    ({"vary": {**VARY, "l1": [2, 50]}}, "optimize.vary.l1: bounds [2, 50] leave the allowed domain [5, 50]"),
    ({"vary": {**VARY, "c2": [1, 30]}}, "optimize.vary.c2: bounds"),
    ({"vary": {**VARY, "lo": [0.6, 0.2]}}, "optimize.vary.lo: lower bound must be below upper bound"),
    ({"vary": {**VARY, "hmin": [0, 1]}}, "optimize.vary.hmin: not a parameter of the triangle class"),
    ({"vary": {**VARY, "l1": [5]}}, "optimize.vary.l1: expected [lower, upper]"),
    ({"fixed": {"dbdt": 0.8}}, "optimize.fixed.dbdt: 0.8 is outside the allowed domain (0, 0.59]"),
    ({"fixed": {"dbdt": 0.59, "hi": 1.0}}, "optimize.fixed.hi: also in optimize.vary"),
    ({"start": {**START, "l1": 60.0}}, "optimize.start.l1: 60.0 is outside optimize.vary.l1 = [5, 50]"),
    ({"start": {**START, "dbdt": 0.5}}, "optimize.start.dbdt: not a varied parameter"),
    ({"start": PAPER_PAIR}, "optimize.start: one table for objective = 'velocity'"),
    ({"objective": "contrast", "k": 3, "start": PAPER_PAIR}, "optimize.k: 3 pairs but optimize.start holds 2"),
    ({"objective": "speed"}, "optimize.objective: must be one of"),
    ({"population": 2}, "optimize.population: must be >= 4"),
    ({"strategy": "NoSuchES"}, "optimize.strategy: unknown evosax strategy 'NoSuchES'"),
    ({"sigma": 0.0}, "optimize.sigma: must be in (0, 1]"),
    ({"colour": "red"}, "optimize.colour: unknown key"),
    ({"vary": {k: v for k, v in VARY.items() if k != "lo"}, "start": {}}, "optimize.vary.lo: missing"),
])
def test_parse_errors_name_the_key(changes, message):
    with pytest.raises(ScenarioError) as e:
        parse_optimize(table(**changes))
    assert message in str(e.value)


def test_cosine_needs_one_of_dbdt_and_omega():
    vary = {"l1": [5, 50], "l2": [5, 50], "c1": [1, 20], "c2": [1, 20], "hmin": [0, 1], "hmax": [0, 1]}
    with pytest.raises(ScenarioError, match="give one of dbdt and omega"):
        Space("cosine", {**vary, "omega": [0.5, 5]}, {"dbdt": 0.5})
    s = Space("cosine", {**vary, "omega": [0.5, 5]})
    assert "dbdt" not in s.fixed


def test_unit_cube_round_trip_and_clipping():
    s = parse_optimize(table(objective="contrast", start=PAPER_PAIR)).space
    assert (s.k, s.d, s.dim) == (2, 6, 12) and s.labels()[6] == "l1[1]"
    v = s.values(s.x0)
    assert np.allclose(v[0, 1], [PAPER_PAIR[1][n] for n in s.names])
    assert np.allclose(s.to_unit(v), s.x0)
    u = np.stack([s.x0, s.x0 + 0.0, s.x0])
    u[1, 0], u[2, 3] = -0.5, 1.2
    c, d2 = s.clip(u)
    assert np.all((c >= 0) & (c <= 1)) and np.allclose(d2, [0.0, 0.25, 0.04])


def test_repairs_keep_designs_and_fields_inside_the_limits():
    """Random points, many far outside the box: every built pair is a valid design under a
    safe field; the ones that cannot be built carry a positive violation."""
    rng = np.random.default_rng(1)
    vary = {"l1": [5, 50], "l2": [5, 50], "c1": [1, 20], "c2": [1, 20], "hmin": [0, 1], "hmax": [0, 1],
            "omega": [0.1, 50], "lmax1": [1, 46]}
    s = Space("cosine", vary)
    c, _ = s.clip(rng.normal(0.5, 0.6, (300, s.dim)))
    p, viol = s.parameters(s.values(c))
    assert np.all(p["l1"] - p["lmax1"] >= 4 - 1e-12) and np.all(p["l2"] - p["lmax2"] >= 4 - 1e-12)
    bad = viol[:, 0] > 0
    assert bad.any() and (~bad).any()
    assert np.all(p["hmax"][bad, 0] - p["hmin"][bad, 0] < MIN_GAP)
    for i in np.flatnonzero(~bad)[:60]:
        f = s.field(p, (i, 0))
        assert f.violations() == [], f
        assert f.dbdt <= 0.59 * (1 + 1e-12)


def test_triangle_gap_is_infeasible_and_not_run():
    s = Space("triangle", {"hi": [0.5, 1.0], "lo": [0.5, 1.0]}, {"l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8})
    u = np.array([[0.5, 0.5], [0.9, 0.1]])  # hi == lo; then a proper triangle
    ev = evaluate_candidates(s, u)
    assert not ev.feasible[0] and ev.violation[0] == pytest.approx(MIN_GAP)
    assert ev.fitness[0] == pytest.approx(FAIL - MIN_GAP) and np.isnan(ev.score[0])
    assert ev.feasible[1] and ev.fitness[1] > 0 and ev.runs == 1


def test_contrast_metric():
    V = np.array([[0.4827, -0.0135], [0.0039, 0.4705]])
    assert contrast_score(V) == pytest.approx(min(0.4827 - 0.0135, 0.4705 - 0.0039))
    assert np.allclose(contrast_scores(V), [0.4692, 0.4666])
    V3 = np.array([[0.3, 0.1, -0.2], [0.0, 0.25, 0.05], [0.4, 0.0, 0.5]])
    assert np.allclose(contrast_scores(V3), [0.1, 0.2, 0.1]) and contrast_score(V3) == pytest.approx(0.1)
    assert contrast_score(np.array([[0.3]])) == pytest.approx(0.3)
    stack = np.stack([V, -V])
    assert np.allclose(contrast_score(stack), [0.4666, -0.4827 - 0.0135])
    with pytest.raises(ValueError):
        contrast_scores(np.zeros((2, 3)))


def test_paper_pair_scores_0467_on_the_engine():
    s = parse_optimize(table(objective="contrast", start=PAPER_PAIR)).space
    ev = evaluate_candidates(s, s.x0[None], "contrast")
    assert ev.runs == 4 and ev.feasible[0]
    V = ev.matrix[0]
    assert V[0, 0] == pytest.approx(0.48274, abs=2e-5) and V[0, 1] == pytest.approx(-0.0135, abs=2e-4)
    assert V[1, 1] == pytest.approx(0.4705, abs=2e-4) and V[1, 0] == pytest.approx(0.0039, abs=2e-4)
    assert ev.score[0] == pytest.approx(0.4667, abs=2e-4)


def test_outside_points_are_penalized_relative_to_their_repair():
    s = parse_optimize(table(start={"l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8, "hi": 1.02, "lo": 0.55})).space
    inside = s.x0.copy()
    inside[4] = 1.0  # hi at its upper bound 1.5
    outside = inside.copy()
    outside[4] = 1.3
    ev = evaluate_candidates(s, np.stack([inside, outside]), penalty=2.0)
    assert ev.score[0] == pytest.approx(ev.score[1])  # evaluated at the same repaired point
    assert ev.fitness[0] - ev.fitness[1] == pytest.approx(2.0 * 0.3 ** 2)
