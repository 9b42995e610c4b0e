"""Addressing matrix, selectivity metric, waveform library, [design] parsing and the MILP."""

import itertools

import numpy as np
import pytest

import swarm
from swarm.addressing import (DesignSpec, addressing_matrix, cosine, grid, library, margins, parse_design, plan,
                              selectivity, triangle)
from swarm.addressing import matrix as matrix_mod
from swarm.addressing.planner import adjust, solve
from swarm.errors import ScenarioError

W_A = dict(hi=1.02, lo=0.55, dbdt=0.59)  # the paper's waveforms (SPEC section 9)
W_B = dict(hi=0.9, lo=0.45, dbdt=0.59)


@pytest.fixture(scope="module")
def pair():
    return swarm.Population([13.2, 13.0], [17.0, 17.0], [8.1, 6.0], [9.8, 6.9])


@pytest.fixture(scope="module")
def paper_matrix(pair):
    lib = library([triangle(**W_A), triangle(**W_B)])
    return addressing_matrix(pair, [("A", slice(0, 1)), ("B", slice(1, 2))], lib)


def test_paper_pair_matrix_is_selective(paper_matrix):
    v = paper_matrix.group_velocity()
    assert v.shape == (2, 2)
    assert abs(v[0, 0] - 0.48274) < 2e-4  # A under its waveform: the published optimum
    assert v[1, 1] > 0.4  # B swims under the second waveform
    assert abs(v[0, 1]) < 0.02 and abs(v[1, 0]) < 0.02  # and each nearly stops under the other's
    assert np.all(paper_matrix.status == swarm.Status.OK)
    assert np.allclose(paper_matrix.displacement, paper_matrix.velocity * paper_matrix.periods[None, :])


def test_matrix_equals_runs_of_each_pair_alone(pair, paper_matrix):
    for i in range(2):
        for j, w in enumerate((W_A, W_B)):
            alone = swarm.steady_state(pair[i], swarm.Triangle(**w))
            assert alone.velocity[0] == pytest.approx(paper_matrix.velocity[i, j], abs=1e-10)


def test_matrix_is_one_engine_batch(pair, monkeypatch):
    calls = []
    real = matrix_mod.steady_state

    def counting(pop, fields, **kw):
        calls.append((pop.size, len(fields), kw["field_index"].copy()))
        return real(pop, fields, **kw)

    monkeypatch.setattr(matrix_mod, "steady_state", counting)
    lib = library([triangle(**W_A), triangle(**W_B), triangle(1.02, 0.45, 0.59)])
    m = addressing_matrix(pair, [("A", slice(0, 1)), ("B", slice(1, 2))], lib)
    assert len(calls) == 1  # swimmers x waveforms in one call, not a loop of runs
    n, w, idx = calls[0]
    assert (n, w) == (6, 3) and idx.tolist() == [0, 1, 2, 0, 1, 2]
    assert m.velocity.shape == (2, 3)


def test_selectivity_metric(paper_matrix):
    rows = {s.group: s for s in selectivity(paper_matrix)}
    assert rows["A"].waveform == 0 and rows["B"].waveform == 1
    v = np.abs(paper_matrix.group_velocity())
    a = rows["A"]
    assert a.speed == pytest.approx(v[0, 0]) and a.leak == pytest.approx(v[1, 0])
    assert a.margin == pytest.approx(a.speed - a.leak) and a.ratio == pytest.approx(a.leak / a.speed)
    assert a.margin > 0.4 and a.ratio < 0.05
    m, rm = margins(paper_matrix)
    assert np.allclose(m, rm)  # one swimmer per group: worst case equals the mean
    assert m[0, 1] < 0 and m[1, 0] < 0  # the wrong waveform is anti-selective
    js = paper_matrix.to_json()
    assert js["groups"] == ["A", "B"] and len(js["waveforms"]) == 2 and len(js["velocity"][0]) == 2


def test_spread_degrades_the_robust_margin():
    pop = swarm.Population([13.2, 13.2, 13.0, 13.0], 17.0, [8.1, 7.6, 6.0, 6.3], [9.8, 9.3, 6.9, 7.2])
    m = addressing_matrix(pop, [("A", slice(0, 2)), ("B", slice(2, 4))], library([triangle(**W_A), triangle(**W_B)]))
    for s in selectivity(m):
        assert s.robust_margin <= s.margin + 1e-12
        assert s.robust_ratio >= s.ratio - 1e-12
    assert np.all(m.group_spread() >= 0)


def test_grid_library_keeps_safe_points_only():
    lib = grid("triangle", hi=[0.5, 0.9, 1.02], lo=[0.45, 0.55], dbdt=[0.59, 0.8])
    assert all(w.params["hi"] > w.params["lo"] for w in lib)
    assert all(w.field.is_safe for w in lib)
    assert {w.params["dbdt"] for w in lib} == {0.59}
    assert len(lib) == 5  # (0.5, 0.45) and (0.9, 1.02) x (0.45, 0.55), at the safe slew rate only
    assert any("unsafe" in d for d in lib.dropped) and any("below hi" in d for d in lib.dropped)


def test_cosine_waveforms_are_matrix_only(pair):
    lib = library([triangle(**W_A), cosine(0.52, 0.884, dbdt=0.59)])
    assert [w.schedulable for w in lib] == [True, False]
    m = addressing_matrix(pair, None, lib)
    assert m.velocity.shape == (2, 2) and m.groups == ["swimmers"]
    keys = [(w.params["dbdt"], w.params["clip"]) if w.schedulable else None for w in lib]
    p = plan(np.array([[0.1, 10.0]]), np.array([1.0]), np.array([0.05]), lib.periods, keys, ["swimmers"])
    assert p.counts[1] == 0  # the cosine moves it much faster, but cannot join a schedule


def test_parse_design_reads_every_key():
    spec = parse_design({"waveforms": [{"kind": "triangle", **W_A}, {"hi": [0.8, 0.9], "lo": 0.45, "dbdt": 0.59}],
                         "targets": {"A": 10, "B": 20.0}, "tolerance": 0.02, "max_rounds": 4, "criterion": "every",
                         "order": "library", "max_periods": 50})
    assert isinstance(spec, DesignSpec) and len(spec.library) == 3
    assert spec.targets == {"A": 10.0, "B": 20.0} and spec.band("A") == pytest.approx(0.2)
    assert (spec.max_rounds, spec.criterion, spec.order, spec.max_periods) == (4, "every", "library", 50)
    um = parse_design({"waveforms": [W_A], "targets": {"A": 10.0}, "units": "um"})
    assert um.targets["A"] == pytest.approx(10.0 / float(swarm.DEFAULT_UNITS.length_um(1.0)))


@pytest.mark.parametrize("table, path", [
    ({"waveforms": [W_A], "targets": {"A": "ten"}}, "design.targets.A"),
    ({"waveforms": [W_A], "targets": {"A": 1.0}, "tolerence": 0.1}, "design.tolerence"),
    ({"waveforms": [{**W_A, "dbdt": 0.8}], "targets": {"A": 1.0}}, "design.waveforms[0]"),
    ({"waveforms": [{**W_A, "phi0": 0.3}], "targets": {"A": 1.0}}, "design.waveforms[0].phi0"),
    ({"waveforms": [{"hi": 0.5, "lo": 0.6, "dbdt": 0.59}], "targets": {"A": 1.0}}, "design.waveforms[0].lo"),
    ({"waveforms": [W_A]}, "design.targets"),
    ({"targets": {"A": 1.0}}, "design.waveforms"),
    ({"waveforms": [W_A], "targets": {"A": 1.0}, "tolerance": -1}, "design.tolerance"),
    ({"waveforms": [W_A], "targets": {"A": 1.0}, "criterion": "median"}, "design.criterion"),
    ({"waveforms": [{"kind": "cosine", "hmin": 0.5, "hmax": 0.9, "dbdt": 0.59}], "targets": {"A": 1.0}},
     "design.waveforms"),
])
def test_parse_design_errors_name_the_key(table, path):
    with pytest.raises(ScenarioError) as e:
        parse_design(table)
    assert str(e.value).startswith(path)


def test_unknown_target_group_is_named():
    spec = parse_design({"waveforms": [W_A], "targets": {"C": 1.0}})
    with pytest.raises(ScenarioError, match=r"^design\.targets\.C: no swimmer group named 'C'"):
        spec.check_groups(["A", "B"])


def _brute_force(D, T, b, P, nmax, sigma):
    best = None
    for n in itertools.product(range(nmax + 1), repeat=D.shape[1]):
        n = np.array(n)
        if n.sum() == 0 or np.any(np.abs(D @ n - T) > b + 1e-12):
            continue
        cost = P @ n + sigma * np.count_nonzero(n)
        if best is None or cost < best[0] - 1e-9:
            best = (cost, n)
    return best


@pytest.mark.parametrize("seed", range(4))
def test_milp_finds_the_minimum_time(seed):
    rng = np.random.default_rng(seed)
    D = np.abs(rng.normal(0.1, 0.5, (2, 3))) * np.array([[1, 0.2, 0.5], [0.1, 1, 0.5]])
    P = rng.uniform(1.0, 2.0, 3)
    T = D @ rng.integers(1, 7, 3).astype(float)
    b = 0.05 * T
    got = solve(D, T, b, P, np.ones(3, bool), max_periods=12, switch_cost=0.3)
    ref = _brute_force(D, T, b, P, 12, 0.3)
    assert got is not None and ref is not None
    assert np.all(np.abs(D @ got.counts - T) <= b + 1e-9)
    assert P @ got.counts + 0.3 * np.count_nonzero(got.counts) == pytest.approx(ref[0], rel=1e-9)


def test_infeasible_sign_gives_reason_and_closest_point():
    D = np.array([[0.77, 0.006], [-0.02, 0.72]])  # the paper pair, per cycle
    keys = [(0.59, 1.0)] * 2
    p = plan(D, np.array([10.0, -5.0]), np.array([0.5, 0.25]), np.array([1.59, 1.53]), keys, ["A", "B"],
             max_periods=100)
    assert not p.feasible
    assert any(r.startswith("B:") and "max_periods" in r for r in p.reasons)
    assert p.predicted[0] == pytest.approx(10.0, abs=0.5)  # A still reaches its target
    D2 = np.array([[0.77], [0.02]])
    p2 = plan(D2, np.array([10.0, -5.0]), np.array([0.5, 0.25]), np.array([1.59]), keys[:1], ["A", "B"])
    assert any("no waveform moves B backward" in r for r in p2.reasons)
    assert p2.miss[1] > 0.9


def test_adjust_replans_counts_from_measured_rates():
    rates = np.array([[0.8, 0.01], [0.0, 0.7]])
    old = np.array([10, 10])
    achieved = rates @ old - 0.6  # the simulation lost 0.6 to transients
    p = adjust(rates, achieved, old, np.array([10.0, 10.0]), np.array([0.2, 0.2]), np.array([1.6, 1.5]))
    assert p is not None and np.all(p.counts >= 1)
    assert np.all(np.abs(achieved + rates @ (p.counts - old) - 10.0) <= 0.2)
