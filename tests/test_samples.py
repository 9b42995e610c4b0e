"""Samples are as accurate as steps: each sample between steps is integrated to by
controlled steps from the start of the step that holds it. Over a very wide box of designs
(l in [4.5, 40], c in [0.01, 100], lmax up to l - 2.01) and five fields, no sample of an ok
swimmer leaves the FENE domain and every sample agrees with integrating to its time to
within 10 x tol; the trajectory does not depend on the samples asked for."""

import numpy as np
import pytest

import swarm
from swarm.bench.sample_cost import FIELDS, wide_box

TOL = 1e-6


def check_samples(n: int, seed: int, samples: int, checked_times: int):
    pop, fidx, rng = wide_box(n, seed)
    T = 6.0
    tr = swarm.simulate(pop, FIELDS, 0.0, T, samples=samples, field_index=fidx, tol=TOL)
    ok = tr.status == 0
    assert ok.mean() > 0.9
    x12 = tr.x[:, :, 1] - tr.x[:, :, 0]
    x23 = tr.x[:, :, 2] - tr.x[:, :, 1]
    inside = (np.abs(x12 - pop.l1) < pop.lmax1) & (np.abs(x23 - pop.l2) < pop.lmax2)
    assert np.all(inside[:, ok]), f"{np.sum(~inside.all(axis=0) & ok)} ok swimmers with samples outside the domain"
    for k in rng.choice(np.arange(1, samples - 1), checked_times, replace=False):
        ts = tr.t[k]
        to = swarm.simulate(pop, FIELDS, 0.0, ts, samples=[ts], field_index=fidx, tol=TOL)
        both = ok & (to.status == 0)
        err = np.max(np.abs(tr.x[k][both] - to.x[0][both]))
        assert err < 10 * TOL, (k, err)
    return pop, fidx, tr


def test_wide_box_samples_inside_the_domain_and_exact():
    pop, fidx, tr = check_samples(300, seed=1, samples=301, checked_times=3)
    few = swarm.simulate(pop, FIELDS, 0.0, 6.0, samples=2, field_index=fidx, tol=TOL)
    np.testing.assert_array_equal(few.final_x, tr.final_x)  # samples never change the trajectory
    np.testing.assert_array_equal(few.status, tr.status)
    assert np.all(few.steps <= tr.steps)


def test_sample_on_a_fast_collapse_matches_a_tight_run():
    """A soft swimmer that collapses fast when the field returns: samples inside the
    collapse agree with a tight integration, as the step ends do."""
    pop = swarm.Population(30.0, 9.0, 0.05, 40.0, lmax1=27.5, lmax2=6.5)
    f = FIELDS[2]
    t = np.linspace(0.0, 2 * f.period, 801)
    loose = swarm.simulate(pop, f, 0.0, t[-1], samples=t, tol=TOL)
    tight = swarm.simulate(pop, f, 0.0, t[-1], samples=t, tol=1e-11)
    assert loose.status[0] == 0 and tight.status[0] == 0
    sample_err = np.max(np.abs(loose.x - tight.x))
    end_err = np.max(np.abs(loose.final_x - tight.final_x))
    assert sample_err < max(10 * end_err, 10 * TOL)


@pytest.mark.slow
def test_wide_box_20000_simulations():
    check_samples(20_000, seed=2, samples=201, checked_times=3)
