"""Phase diagram over (c1/c2, l1/l2) (paper Fig. 3a) and the dynamical regimes."""

import numpy as np
import pytest

import swarm
from swarm.analysis import phase
from swarm.analysis.loops import DEFAULT_LOOP_SWIMMERS, cycle_events, periodic_cycles, quasi_static_field
from swarm.status import Status


def test_grid_population_and_grid_of_round_trip():
    cr, lr = np.linspace(0.2, 1.5, 5), np.linspace(0.3, 1.0, 4)
    pop = phase.grid_population(cr, lr, l2=20.0, c2=8.0, lmin=4.0)
    assert pop.size == 20
    assert pop.l1[5 * 2 + 3] == pytest.approx(lr[2] * 20.0) and pop.c1[5 * 2 + 3] == pytest.approx(cr[3] * 8.0)
    assert np.allclose(pop.lmax1, pop.l1 - 4.0)
    perm = np.random.default_rng(0).permutation(pop.size)
    c2, l2, index = phase.grid_of(pop[perm])
    assert np.allclose(c2, cr) and np.allclose(l2, lr)
    assert np.allclose(pop[perm].c1[index] / 8.0, cr[None, :]) and np.allclose(pop[perm].l1[index] / 20.0, lr[:, None])
    with pytest.raises(ValueError, match="grid"):
        phase.grid_of(pop[:7])


def test_classify_the_order_of_events():
    def ev(s12, s23, c12, c23, r12=10.0, r23=10.0):
        return {"t_separate12": np.array([s12]), "t_separate23": np.array([s23]), "t_collapse12": np.array([c12]),
                "t_collapse23": np.array([c23]), "range12": np.array([r12]), "range23": np.array([r23])}

    lmax = np.array([10.0])
    assert phase.classify(ev(1, 2, 5, 6), lmax, lmax)[0] == phase.FULL_LOOP
    assert phase.classify(ev(2, 1, 5, 6), lmax, lmax)[0] == phase.LATE_DETACHMENT
    assert phase.classify(ev(1, 2, 6, 5), lmax, lmax)[0] == phase.EARLY_COLLAPSE
    assert phase.classify(ev(2, 1, 6, 5), lmax, lmax)[0] == phase.REVERSED_LOOP
    assert phase.classify(ev(1, 2, 5, 6, r12=3.0), lmax, lmax)[0] == phase.INCOMPLETE
    assert phase.classify(ev(1, np.nan, 5, 6), lmax, lmax)[0] == phase.INCOMPLETE


def test_representative_swimmers_follow_the_paper_regimes():
    pop = swarm.Population(**{k: [d[k] for d in DEFAULT_LOOP_SWIMMERS.values()] for k in ("l1", "l2", "c1", "c2")})
    field = quasi_static_field()
    c = periodic_cycles(pop, field, samples=2001, progress=False)
    ev = cycle_events(c)
    regimes = [phase.REGIMES[k] for k in phase.classify(ev, pop.lmax1, pop.lmax2)]
    assert regimes == list(DEFAULT_LOOP_SWIMMERS)
    # the desired order of the paper: h_sep23 < h_sep12 <= h_col12 < h_col23 for the full loop
    assert ev["h_separate23"][0] < ev["h_separate12"][0] <= ev["h_collapse12"][0] < ev["h_collapse23"][0]
    # separations happen while the field falls, collapses while it rises
    assert np.all(ev["t_separate12"] < field.period / 2) and np.all(ev["t_collapse23"] > field.period / 2)
    # the full loop swims much farther than the two others
    assert c.displacement[0] > 3 * max(abs(c.displacement[1]), abs(c.displacement[2]))


@pytest.fixture(scope="module")
def coarse():
    return phase.phase_diagram(16, progress=False)


def test_phase_diagram_grid_and_extrema(coarse):
    pd = coarse
    assert pd.displacement.shape == (16, 16) and pd.regime.shape == (16, 16)
    assert np.count_nonzero(pd.status == Status.OK) >= 250
    ok = pd.status == Status.OK
    mx, mn = pd.extremum("max"), pd.extremum("min")
    assert mx["displacement"] == pytest.approx(np.max(pd.displacement[ok]))
    assert mn["displacement"] == pytest.approx(np.min(pd.displacement[ok]))
    # the largest displacement comes from the full sequence of collapses (paper, Sec. III)
    assert mx["regime"] == "full loop"
    reps = pd.representatives()
    assert list(reps)[:1] == ["full loop"] and {"late detachment", "early collapse"} <= set(reps)
    assert reps["late detachment"]["l_ratio"] == mx["l_ratio"] and reps["late detachment"]["c_ratio"] < mx["c_ratio"]
    assert reps["early collapse"]["c_ratio"] == mx["c_ratio"] and reps["early collapse"]["l_ratio"] < mx["l_ratio"]
    for r in reps.values():
        assert r["displacement"] <= mx["displacement"]
    # the designs are those of the grid: l2 = 25, c2 = 10, lmax = l - 4
    p = pd.population
    assert np.all(p.l2 == 25.0) and np.all(p.c2 == 10.0) and np.allclose(p.lmax1, p.l1 - 4.0)


def test_csv_rows_match_the_grid(coarse):
    rows = list(coarse.rows())
    assert len(rows) == 256 and all(len(r) == len(coarse.header) for r in rows)
    i = coarse.header.index("displacement")
    assert [r[i] for r in rows] == pytest.approx(coarse.displacement.ravel().tolist())


def test_mirror_symmetric_design_does_not_swim():
    pd = phase.phase_diagram(3, c_range=(0.5, 1.0), l_range=(0.5, 1.0), progress=False)
    assert pd.c_ratio[-1] == 1.0 and pd.l_ratio[-1] == 1.0
    assert abs(pd.displacement[-1, -1]) < 1e-4  # l1 = l2, c1 = c2
    assert np.max(np.abs(pd.displacement)) > 0.05


def test_phase_figure_is_written_atomically(coarse, tmp_path):
    from swarm.analysis.figures import phase_figure

    path = tmp_path / "pd.png"
    phase_figure(coarse, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pd.png"]


def test_invalid_grids():
    with pytest.raises(ValueError, match="resolution"):
        phase.phase_diagram(1)
    with pytest.raises(swarm.DesignError):
        phase.phase_diagram(4, l_range=(0.1, 1.0))  # l1 = 2.5 < lmin


@pytest.mark.slow
def test_default_resolution_paper_grid():
    pd = phase.phase_diagram(progress=False)
    assert pd.displacement.shape == (64, 64)
    assert pd.extremum("max")["regime"] == "full loop"
    assert set(pd.representatives()) == {"full loop", "late detachment", "early collapse"}


def test_events_reduced_where_integrated_equal_those_of_the_kept_cycles():
    # the default path reduces each sampled cycle to its events inside the chunk that
    # integrates it; keeping the cycles computes them on the host: the same numbers
    a = phase.phase_diagram(5, samples=801, progress=False)
    b = phase.phase_diagram(5, samples=801, progress=False, keep_cycles=True)
    assert b.cycles is not None and a.cycles is None
    for k in a.events:
        np.testing.assert_array_equal(a.events[k], b.events[k], err_msg=k)
    np.testing.assert_array_equal(a.regime, b.regime)
    np.testing.assert_array_equal(a.status, b.status)
    with pytest.raises(ValueError, match="reduce"):
        swarm.engine.simulate_reduced(a.population, a.field, 0.0, 1.0, 3, None, None, {})
