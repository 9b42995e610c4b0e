"""The accelerated steady state (period-map extrapolation, kernels/periodic.py) against plain
cycle iteration from the same start."""

import numpy as np
import pytest

import swarm

PAPER_BOX_FIELD = dict(hmin=0.0, hmax=1.0, dbdt=0.59)
# paper-box designs (l1, l2, c1, c2) whose plain iteration needs 25 to 45 cycles
SLOW = [(41.713409935468945, 8.64115157050394, 13.99345652541385, 2.637487005571457),
        (6.511350888745896, 45.689839424404695, 14.647088791786253, 18.678798132234974),
        (45.02695254570501, 46.75448742195968, 16.58753841084541, 13.88166392423773),
        (49.86546318826213, 36.39940565146655, 19.46230926532248, 12.08330194431341)]
# designs whose iterates first approach an unstable orbit for 10 to 15 cycles, then escape
# to the stable one: extrapolating during the approach would land on the unstable orbit
GHOST = [(45.35605545, 39.20999704, 14.54421276, 13.41010024),
         (34.60920774, 42.86128737, 7.89418097, 15.6999164)]

# designs whose period map at tol 1e-6 is noisier than the cycle tolerance (fast collapses)
NOISY = [(49.13759024493035, 32.08368982642745, 19.794934774518886, 5.671917320481809),
         (26.99822960750589, 39.99266454777693, 5.800442681857588, 12.987178112070202),
         (19.21745954154651, 47.09297299533276, 8.192605123569336, 18.06540532015858)]


def population(designs):
    return swarm.Population(*np.array(designs).T)


def test_slow_designs_converge_in_fewer_cycles_to_the_plain_result():
    pop, field = population(SLOW), swarm.fields.Cosine(**PAPER_BOX_FIELD)
    plain = swarm.steady_state(pop, field, accelerate=False, max_cycles=1000, tol=1e-8, cycle_tol=1e-8)
    acc = swarm.steady_state(pop, field, tol=1e-8, cycle_tol=1e-8)
    assert np.all(plain.ok) and np.all(acc.ok)
    assert np.all(acc.accelerated) and not np.any(plain.accelerated)
    assert np.all(acc.cycles < plain.cycles)
    assert np.max(np.abs(acc.velocity - plain.velocity)) < 1e-7
    np.testing.assert_allclose(np.diff(acc.final_x, axis=1), np.diff(plain.final_x, axis=1), atol=1e-6)


def test_iterates_passing_an_unstable_orbit_end_on_the_orbit_plain_iteration_reaches():
    pop, field = population(GHOST), swarm.fields.Cosine(**PAPER_BOX_FIELD)
    plain = swarm.steady_state(pop, field, accelerate=False, max_cycles=1000, tol=1e-8, cycle_tol=1e-8)
    acc = swarm.steady_state(pop, field, tol=1e-8, cycle_tol=1e-8)
    assert np.all(plain.ok) and np.all(acc.ok) and np.all(acc.accelerated)
    assert np.all(plain.cycles > 20)  # the passage near the unstable orbit is long
    assert np.max(np.abs(acc.velocity - plain.velocity)) < 1e-7
    np.testing.assert_allclose(np.diff(acc.final_x, axis=1), np.diff(plain.final_x, axis=1), atol=1e-6)


def test_noisy_period_maps_end_periodic_and_accurate():
    pop, field = population(NOISY), swarm.fields.Cosine(**PAPER_BOX_FIELD)
    acc = swarm.steady_state(pop, field)
    ref = swarm.steady_state(pop, field, accelerate=False, max_cycles=1000, tol=1e-9, cycle_tol=1e-8)
    assert np.all(acc.ok) and np.any(acc.refined > 0) and np.all(ref.ok)
    assert np.max(np.abs(acc.velocity - ref.velocity)) < 1e-6


@pytest.mark.parametrize("hmin", [0.6, 0.65])
def test_coexisting_orbits_collapsed_start_stays_on_its_branch(triangle_optimum, hmin):
    # under a slow cosine inside the hysteresis window a collapsed and an extended orbit
    # coexist: the steady state (collapsed start) is the collapsed one with and without
    # acceleration, the extended start reaches the other one
    field = swarm.fields.Cosine(hmin, hmin + 0.2, dbdt=0.05)
    P = field.period
    acc = swarm.steady_state(triangle_optimum, field, tol=1e-9, cycle_tol=1e-10)
    plain = swarm.steady_state(triangle_optimum, field, tol=1e-9, cycle_tol=1e-10, accelerate=False)
    assert acc.ok[0] and plain.ok[0]
    assert acc.velocity[0] == pytest.approx(plain.velocity[0], abs=1e-9)
    x12 = np.diff(acc.final_x[0])[0]
    ext = swarm.simulate(triangle_optimum, field, 0.0, 10 * P, samples=2, x0=[0.0, 13.2, 30.2], tol=1e-9)
    x12_ext = np.diff(ext.final_x[0])[0]
    assert x12 < 6.0 < 9.0 < x12_ext  # collapsed vs extended: two orbits


def test_fast_designs_are_not_extrapolated(triangle_optimum, triangle_field):
    acc = swarm.steady_state(triangle_optimum, triangle_field)
    plain = swarm.steady_state(triangle_optimum, triangle_field, accelerate=False)
    assert not acc.accelerated[0] and acc.refined[0] == 0
    assert acc.velocity[0] == plain.velocity[0] and acc.cycles[0] == plain.cycles[0]


def test_results_do_not_depend_on_what_shares_the_launch():
    designs = SLOW + GHOST + NOISY
    field = swarm.fields.Cosine(**PAPER_BOX_FIELD)
    together = swarm.steady_state(population(designs), field)
    assert np.any(together.refined > 0) and np.any(together.accelerated)
    for i in range(len(designs)):
        alone = swarm.steady_state(population([designs[i]]), field)
        assert alone.velocity[0] == together.velocity[i] and alone.cycles[0] == together.cycles[i]
        assert alone.refined[0] == together.refined[i]


def test_multiplier_is_the_floquet_multiplier_of_the_orbit():
    # the monodromy from the variational equations against central differences of the
    # period map from the periodic state (one period of a tight simulation per column)
    field = swarm.fields.Cosine(**PAPER_BOX_FIELD)
    pop = population([SLOW[0], GHOST[0]])
    r = swarm.steady_state(pop, field, tol=1e-9, cycle_tol=1e-9)
    assert np.all(r.ok) and np.all(r.accelerated)
    eps = 1e-5
    for k in range(pop.size):
        cols = []
        for move in ((0, -1.0), (2, 1.0)):  # x12 up (x1 down), x23 up (x3 up)
            ends = []
            for sign in (1.0, -1.0):
                x0 = r.final_x[k].copy()
                x0[move[0]] += sign * eps * move[1]
                tr = swarm.simulate(pop[[k]], field, r.final_t[k], r.final_t[k] + field.period, samples=2, x0=x0,
                                    tol=1e-11)
                ends.append(np.diff(tr.final_x[0]))
            cols.append((ends[0] - ends[1]) / (2 * eps))
        rho = np.max(np.abs(np.linalg.eigvals(np.array(cols).T)))
        assert 0.3 < rho < 1.0
        assert r.multiplier[k] == pytest.approx(rho, rel=1e-4)
    plain = swarm.steady_state(pop, field, accelerate=False)
    assert np.all(np.isnan(plain.multiplier))


def test_setting_switches_it():
    assert swarm.Settings().accelerate is True
    assert swarm.Settings(accelerate=False).with_(accelerate=True).accelerate is True
    with pytest.raises(ValueError, match="solver.accelerate"):
        swarm.Settings(accelerate="yes")
    from swarm.scenario.sections import parse_solver
    assert parse_solver({"accelerate": False}).accelerate is False


def test_a_random_sample_of_the_paper_box_matches_converged_plain_iteration():
    # 300 designs of the paper's box (another seed than the benchmark's): Newton on the
    # period map at the defaults, against plain iteration at tol 1e-9 run to cycle_tol 1e-8
    rng = np.random.default_rng(11)
    pop = swarm.Population(rng.uniform(5, 50, 300), rng.uniform(5, 50, 300), rng.uniform(1, 20, 300),
                           rng.uniform(1, 20, 300))
    field = swarm.fields.Cosine(**PAPER_BOX_FIELD)
    acc = swarm.steady_state(pop, field)
    ref = swarm.steady_state(pop, field, tol=1e-9, cycle_tol=1e-8, max_cycles=5000, accelerate=False)
    assert np.all(acc.ok) and np.all(ref.ok)
    assert np.max(np.abs(acc.velocity - ref.velocity)) < 1e-5
    assert np.any(acc.accelerated) and np.all(acc.multiplier < 1.0)
    # the same orbit, not only the same speed: the final shapes agree to the tolerances
    np.testing.assert_allclose(np.diff(acc.final_x, axis=1), np.diff(ref.final_x, axis=1), atol=1e-4)
