"""The engine against an independent tight integration (scipy Radau on the host model),
and convergence of the steady-state velocity with the tolerance."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import swarm
from swarm import model


def radau_reference(pop, field, t1, x0):
    """(x12, x23, x2) rates from swarm.model, integrated piece by piece between kinks."""
    design = model.design_of(pop, 0)
    y = np.array([x0[1] - x0[0], x0[2] - x0[1], x0[1]])
    knots = np.concatenate([[0.0], field.kinks(0.0, t1), [t1]])
    knots = np.unique(knots[(knots >= 0) & (knots <= t1)])
    for a, b in zip(knots[:-1], knots[1:]):
        def rhs(t, y):
            return np.array(model.shape_rate(y[0], y[1], float(field(t)), design))
        sol = solve_ivp(rhs, (a, b), y, method="Radau", rtol=1e-11, atol=1e-11)
        assert sol.success
        y = sol.y[:, -1]
    return np.array([y[2] - y[0], y[2], y[2] + y[1]])


@pytest.mark.parametrize("field", [swarm.fields.Triangle(1.02, 0.55, 0.59, phi0=0.3),
                                   swarm.fields.Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5)],
                         ids=["triangle", "cosine"])
def test_simulation_matches_tight_radau(field):
    pop = swarm.Population(13.2, 17.0, 8.1, 9.8)
    x0 = model.collapsed_state(float(field(0.0)), **model.design_of(pop, 0))
    t1 = 2 * field.period
    ref = radau_reference(pop, field, t1, x0)
    loose = swarm.simulate(pop, field, 0.0, t1, samples=2, x0=x0, tol=1e-6).final_x[0]
    tight = swarm.simulate(pop, field, 0.0, t1, samples=2, x0=x0, tol=1e-10).final_x[0]
    assert np.max(np.abs(loose - ref)) < 2e-5
    assert np.max(np.abs(tight - ref)) < 1e-8


def test_velocity_converges_with_tolerance(triangle_optimum, triangle_field):
    v = [swarm.steady_state(triangle_optimum, triangle_field, tol=tol).velocity[0] for tol in (1e-5, 1e-6, 1e-8, 1e-10)]
    errs = np.abs(np.array(v[:3]) - v[3])
    assert errs[0] < 3e-5 and errs[1] < 3e-6 and errs[2] < 1e-7
    assert errs[2] < errs[0]


@pytest.mark.filterwarnings("ignore::swarm.fields.ConstantFieldWarning")  # a clip below lo is a constant
@settings(max_examples=40, deadline=None)
@given(hi=st.floats(0.3, 1.5), lo=st.floats(0.0, 1.0), dbdt=st.floats(0.05, 0.59), phi0=st.floats(-2, 2),
       clip=st.floats(0.5, 1.2))
def test_triangle_table_is_the_spec_formula(hi, lo, dbdt, phi0, clip):
    if abs(hi - lo) < 1e-3:
        return
    f = swarm.fields.Triangle(hi, lo, dbdt, phi0=phi0, clip=clip)
    P = 2 * abs(hi - lo) / dbdt
    t = np.linspace(-2 * P, 3 * P, 997)
    s = np.mod(t + phi0 * P, P)
    h = np.where(s < P / 2, hi + (lo - hi) * s / (P / 2), lo + (hi - lo) * (s - P / 2) / (P / 2))
    np.testing.assert_allclose(f(t), np.clip(h, 0, clip), atol=1e-9)
    k = f.kinks(0, P)
    assert np.all(np.diff(k) > 0) and k.size >= 2
