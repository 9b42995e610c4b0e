"""Every method in METHODS converges at its order (after diffrax's test/test_integrate.py):
fixed steps dt = P / N (a huge atol accepts every step, dt0 = dt_max = dt; the stage
equations are still solved tightly), error at t = P against a tight adaptive run, and the
fitted slope of log(error) against log(dt) is the tableau's order."""

import numpy as np
import pytest

import swarm
from swarm.fields import Cosine
from swarm.solve import METHODS

# springs stiff enough and a field weak enough that the swimmer stays away from the FENE
# walls: the asymptotic range is reached at moderate N
POP = swarm.Population(13.2, 17.0, 20.0, 25.0)
FIELD = Cosine(0.2, 0.6, dbdt=0.3)
FIXED = dict(atol=1e10, newton_tol=1e-20, max_newton=100)  # every step accepted, stages to ~1e-10


@pytest.fixture(scope="module")
def problem():
    P = FIELD.period
    x0 = swarm.steady_state(POP, FIELD, tol=1e-10).final_x[0]  # on the periodic orbit, no start transient
    ref = swarm.simulate(POP, FIELD, 0.0, P, samples=2, x0=x0, tol=1e-13)
    assert ref.status[0] == 0
    return P, x0, ref.final_x[0]


@pytest.mark.parametrize("name", sorted(METHODS))
def test_fixed_step_error_falls_at_the_method_order(problem, name):
    P, x0, ref = problem
    method = METHODS[name]
    Ns = 2 ** np.arange(4, 12)
    errs = []
    for N in Ns:
        dt = P / N
        tr = swarm.simulate(POP, FIELD, 0.0, P, samples=2, x0=x0, method=name, dt0=dt, dt_max=dt, **FIXED)
        assert tr.status[0] == 0
        assert tr.steps[0] <= N + 1  # fixed steps: nothing rejected
        errs.append(np.max(np.abs(tr.final_x[0] - ref)))
    errs = np.array(errs)
    use = (errs > 1e-11) & (errs < 1e-6)  # above the reference's own error, in the asymptotic range
    assert use.sum() >= 3, errs
    slope = np.polyfit(np.log(P / Ns[use]), np.log(errs[use]), 1)[0]
    assert abs(slope - method.order) < 0.5, (slope, errs)
