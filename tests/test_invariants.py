"""SPEC section 8, with property-based tests over random valid designs."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import swarm

FIELD = swarm.fields.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
designs = st.tuples(st.floats(10, 25), st.floats(10, 25), st.floats(3, 15), st.floats(3, 15))
SETTINGS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(st.lists(designs, min_size=2, max_size=6))
def test_mirror_swap_reverses_velocity(ds):
    l1, l2, c1, c2 = map(np.array, zip(*ds))
    pop = swarm.Population(l1, l2, c1, c2)
    pair = swarm.Population.concat([pop, pop.swapped()])
    r = swarm.steady_state(pair, FIELD)
    ok = (r.status[: pop.size] == 0) & (r.status[pop.size:] == 0)
    v, vs = r.velocity[: pop.size], r.velocity[pop.size:]
    np.testing.assert_allclose(vs[ok], -v[ok], atol=2e-5)


@SETTINGS
@given(st.lists(st.tuples(st.floats(8, 30), st.floats(2, 15)), min_size=1, max_size=6))
def test_symmetric_design_does_not_swim(ds):
    l, c = map(np.array, zip(*ds))
    r = swarm.steady_state(swarm.Population(l, l, c, c), FIELD)
    assert np.all(r.status == 0)
    assert np.max(np.abs(r.velocity)) < 1e-6


@SETTINGS
@given(st.lists(designs, min_size=1, max_size=6))
def test_order_zero_does_not_swim(ds):
    l1, l2, c1, c2 = map(np.array, zip(*ds))
    r = swarm.steady_state(swarm.Population(l1, l2, c1, c2), FIELD, hydro_order=0)
    assert np.all(r.status == 0)
    assert np.max(np.abs(r.displacement)) < 1e-9


def test_translation_changes_nothing_else(triangle_optimum, triangle_field):
    x0 = swarm.model.collapsed_state(1.0, **swarm.model.design_of(triangle_optimum, 0))
    # on a grid of 2^-40 the shift by 123.25 is exact, so both runs start from the same shape
    # (otherwise the roundoff of x2 - x1 perturbs it by 1e-14, and an accept / reject decision
    # near the tolerance can turn on that)
    x0 = np.round(np.asarray(x0) * 2.0**40) / 2.0**40
    a = swarm.simulate(triangle_optimum, triangle_field, 0.0, 2 * triangle_field.period, samples=101, x0=x0)
    b = swarm.simulate(triangle_optimum, triangle_field, 0.0, 2 * triangle_field.period, samples=101,
                       x0=x0 + 123.25)
    np.testing.assert_allclose(b.x - 123.25, a.x, rtol=0, atol=1e-8)  # roundoff of |x| ~ 100
    np.testing.assert_array_equal(a.steps, b.steps)


def test_heterogeneous_population_equals_each_alone(triangle_field):
    rng = np.random.default_rng(3)
    n = 12
    pop = swarm.Population(13.2 * rng.uniform(0.8, 1.2, n), 17.0 * rng.uniform(0.8, 1.2, n),
                           8.1 * rng.uniform(0.6, 1.4, n), 9.8 * rng.uniform(0.6, 1.4, n))
    together = swarm.steady_state(pop, triangle_field, threads=2)
    for i in range(n):
        alone = swarm.steady_state(pop[i:i + 1], triangle_field, threads=1)
        assert alone.velocity[0] == together.velocity[i]
        assert alone.cycles[0] == together.cycles[i]
        np.testing.assert_array_equal(alone.final_x[0], together.final_x[i])


def test_samples_stay_in_fene_domain(triangle_field):
    rng = np.random.default_rng(5)
    pop = swarm.Population(rng.uniform(8, 30, 20), rng.uniform(8, 30, 20), rng.uniform(1, 20, 20),
                           rng.uniform(1, 20, 20))
    tr = swarm.simulate(pop, triangle_field, 0.0, 3 * triangle_field.period, samples=600)
    x12 = tr.x[:, :, 1] - tr.x[:, :, 0]
    x23 = tr.x[:, :, 2] - tr.x[:, :, 1]
    assert np.all(tr.status == 0)
    assert np.all(np.abs(x12 - pop.l1) < pop.lmax1)
    assert np.all(np.abs(x23 - pop.l2) < pop.lmax2)
