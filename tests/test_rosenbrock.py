"""Rosenbrock methods (Rodas4, Rodas5P) read from their tableaux: order, agreement with the
ESDIRK methods, the FENE-domain guard and the evaluation counters."""

import numpy as np
import pytest

import swarm
from swarm.solve import METHODS, RODAS4, RODAS5P, RosenbrockTableau

ROSENBROCK = [m for m in METHODS.values() if isinstance(m, RosenbrockTableau)]


def test_registered_as_methods():
    assert {RODAS4.name, RODAS5P.name} <= set(METHODS)
    assert swarm.Settings(method="rodas5p").method is RODAS5P
    from swarm.scenario.sections import parse_solver
    assert parse_solver({"method": "rodas4"}).method is RODAS4


@pytest.mark.parametrize("tab", ROSENBROCK, ids=lambda t: t.name)
def test_tableau_conditions(tab):
    # order 1 and 2 conditions of a Rosenbrock method in transformed form, rebuilt from
    # (a, C, gamma): Gamma = diag(gamma) + strictly lower (C / gamma ...) is recovered via
    # beta = (diag(1/gamma) - C)^-1, alpha = a beta; then b^T = m^T beta (HW IV.7).
    s, g = tab.stages, tab.gamma
    Ginv = np.eye(s) / g - tab.C  # = Gamma^-1
    G = np.linalg.inv(Ginv)
    A = tab.a @ G  # alpha_ij
    b = tab.b @ G  # the untransformed weights
    beta = G - np.diag(np.diag(G))  # gamma_ij below the diagonal
    assert np.allclose(np.diag(G), g)
    assert np.isclose(b.sum(), 1.0, atol=1e-10)  # order 1
    assert np.isclose(b @ (A + beta).sum(axis=1), 0.5 - g, atol=1e-10)  # order 2
    assert np.allclose(A.sum(axis=1), tab.c, atol=1e-10)  # stage times


def fixed_step_error(method, dt, pop, field, x0, t1, ref):
    """Constant steps of size dt: a huge tolerance accepts every step, dt_max caps it."""
    r = swarm.simulate(pop, field, 0.0, t1, samples=2, x0=x0, method=method, atol=1e6, dt0=dt, dt_max=dt)
    assert r.ok[0]
    return np.abs(r.final_x[0] - ref).max()


@pytest.mark.parametrize("tab", ROSENBROCK, ids=lambda t: t.name)
def test_convergence_order(tab):
    # a time-dependent field: the dh/dt term of the step enters the order
    pop = swarm.Population(13.2, 17.0, 8.1, 9.8)
    field = swarm.fields.Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5)
    x0, t1 = np.array([0.0, 12.0, 29.5]), 1.0
    ref = swarm.simulate(pop, field, 0.0, t1, samples=2, x0=x0, method="kvaerno5", tol=1e-13).final_x[0]
    errs = [fixed_step_error(tab.name, t1 / n, pop, field, x0, t1, ref) for n in (16, 32, 64)]
    observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert observed[-1] > tab.order - 0.35, (tab.name, errs, observed)


def test_agrees_with_kvaerno5_on_the_reference_designs(triangle_field, paper_schedule):
    pair = swarm.Population([13.2, 13.0], [17.0, 17.0], [8.1, 6.0], [9.8, 6.9])
    cosine = swarm.fields.Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5)
    for field in (triangle_field, cosine):
        ref = swarm.steady_state(pair, field, method="kvaerno5", tol=1e-9, cycle_tol=1e-9)
        for m in ("rodas4", "rodas5p"):
            r = swarm.steady_state(pair, field, method=m)
            assert np.all(r.ok)
            assert np.max(np.abs(r.velocity - ref.velocity)) < 2e-6, m
    tr5 = swarm.simulate(pair, paper_schedule, 0.0, 20.0, samples=41, method="kvaerno5", tol=1e-9)
    trr = swarm.simulate(pair, paper_schedule, 0.0, 20.0, samples=41, method="rodas5p", tol=1e-8)
    assert np.max(np.abs(trr.x - tr5.x)) < 1e-5


def test_fene_guard_rejects_steps_and_keeps_statuses(triangle_optimum, triangle_field):
    # huge first steps would leave the FENE domain in the collapse: they are rejected, the
    # run still ends ok and inside the domain
    r = swarm.steady_state(triangle_optimum, triangle_field, method="rodas5p", dt0=10.0)
    assert r.ok[0]
    x12, x23 = np.diff(r.final_x[0])
    assert abs(x12 - 13.2) < 9.2 and abs(x23 - 17.0) < 13.0
    r = swarm.steady_state(triangle_optimum, triangle_field, method="rodas5p", max_steps=20)
    assert r.status[0] == swarm.Status.MAX_STEPS


def test_evaluation_counters(triangle_optimum, triangle_field):
    rb = swarm.steady_state(triangle_optimum, triangle_field, method="rodas5p")
    ek = swarm.steady_state(triangle_optimum, triangle_field, method="kvaerno5")
    # Rosenbrock: one Jacobian and one rate evaluation per stage per step (plus the start);
    # the accelerated steady state evaluates one more Jacobian per cycle (its monodromy)
    assert rb.jac_evals[0] == rb.steps[0] + rb.cycles[0]
    plain = swarm.steady_state(triangle_optimum, triangle_field, method="rodas5p", accelerate=False)
    assert plain.jac_evals[0] == plain.steps[0]
    assert rb.rhs_evals[0] <= RODAS5P.stages * rb.steps[0] + 1 + rb.cycles[0]
    # ESDIRK: Newton iterations make rate evaluations several per implicit stage
    assert ek.rhs_evals[0] > ek.steps[0] * (swarm.KVAERNO5.stages - 1)
    tr = swarm.simulate(triangle_optimum, triangle_field, 0.0, 2.0, samples=3, method="rodas4")
    assert tr.jac_evals[0] == tr.steps[0] and tr.rhs_evals[0] > 0
