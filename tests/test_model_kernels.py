"""The device model (kernels/model.py) against the host reference (swarm/model.py) and
finite differences: forces, mobility, rates and the analytic Jacobian."""

import numpy as np
import pytest
import warp as wp

import swarm
from swarm import engine, model


def evaluate(pop, x12, x23, h, order, laboratory=False):
    """Forces, mobility, rates and 2x2 Jacobian of the device model (the bulk kernels, or those
    with the laboratory's terms) at the given states."""
    from swarm.engine.chunk import fill
    from swarm.kernels.laboratory import module

    engine.init()
    runs, structs = module("runs", laboratory), module("structs", laboratory)
    n = pop.size
    arr = lambda a: wp.array(np.asarray(a, float), dtype=wp.float64, device="cpu")  # noqa: E731
    outs = [wp.zeros((n, 3), dtype=wp.float64), wp.zeros((n, 3, 3), dtype=wp.float64),
            wp.zeros((n, 3), dtype=wp.float64), wp.zeros((n, 2, 2), dtype=wp.float64)]
    ins = [fill(structs.Designs, pop.arrays(), "cpu"), arr(x12), arr(x23), arr(h), order]
    wp.launch(runs.evaluate_kernel, dim=n, inputs=ins + outs, device="cpu")
    return [o.numpy() for o in outs]


def assert_jacobian_matches_differences(J, x12, x23, h, design, order):
    """The device Jacobian J (n, 2, 2) against central differences of the host's rates."""
    eps = 1e-6
    for col, (d12, d23) in enumerate(((eps, 0.0), (0.0, eps))):
        up = np.stack(model.shape_rate(x12 + d12, x23 + d23, h, design, order)[:2], -1)
        dn = np.stack(model.shape_rate(x12 - d12, x23 - d23, h, design, order)[:2], -1)
        fd = (up - dn) / (2 * eps)
        np.testing.assert_allclose(J[:, :, col], fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(7)
    n = 64
    pop = swarm.Population(l1=rng.uniform(6, 40, n), l2=rng.uniform(6, 40, n), c1=rng.uniform(1, 20, n),
                           c2=rng.uniform(1, 20, n))
    x12 = pop.l1 + pop.lmax1 * rng.uniform(-0.95, 0.95, n)
    x23 = pop.l2 + pop.lmax2 * rng.uniform(-0.95, 0.95, n)
    h = rng.uniform(0, 1, n)
    return pop, x12, x23, h


@pytest.mark.parametrize("order", [0, 1, 3, 4, 6])
def test_device_model_matches_host(states, order):
    pop, x12, x23, h = states
    F, M, rates, J = evaluate(pop, x12, x23, h, order)
    design = {"l1": pop.l1, "l2": pop.l2, "k1": pop.k1, "k2": pop.k2, "lmax1": pop.lmax1, "lmax2": pop.lmax2}
    Fh = np.stack(model.bead_forces(x12, x23, h, **design), -1)
    np.testing.assert_allclose(F, Fh, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(M, model.mobility(x12, x23, order), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=0)  # symmetric
    np.testing.assert_allclose(rates, np.stack(model.shape_rate(x12, x23, h, design, order), -1),
                               rtol=1e-10, atol=1e-12)
    # forces sum to zero at every evaluation
    assert np.max(np.abs(F.sum(axis=1))) <= 1e-15 * np.max(np.abs(F))


@pytest.mark.parametrize("order", [1, 4, 6])
def test_jacobian_matches_finite_differences(states, order):
    pop, x12, x23, h = states
    _, _, _, J = evaluate(pop, x12, x23, h, order)
    design = {"l1": pop.l1, "l2": pop.l2, "k1": pop.k1, "k2": pop.k2, "lmax1": pop.lmax1, "lmax2": pop.lmax2}
    assert_jacobian_matches_differences(J, x12, x23, h, design, order)


def test_order_zero_is_identity(states):
    pop, x12, x23, h = states
    _, M, _, _ = evaluate(pop, x12, x23, h, 0)
    np.testing.assert_array_equal(M, np.broadcast_to(np.eye(3), M.shape))


def test_collapsed_start_inside_domain(states):
    pop = states[0]
    for i in range(pop.size):
        x = model.collapsed_state(1.0, **model.design_of(pop, i))
        assert abs((x[1] - x[0]) - pop.l1[i]) < pop.lmax1[i]
        assert abs((x[2] - x[1]) - pop.l2[i]) < pop.lmax2[i]
        assert x[1] == 0.0
