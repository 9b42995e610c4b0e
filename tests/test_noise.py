"""Thermal noise (kernels/langevin.py, swarm.engine.noise) against statistical mechanics: the
Boltzmann distribution of the shape with the field off and under a static field (and that it
needs the thermal drift kT div M), Kirkwood's short-time diffusion of a rigid three-bead rod,
and the engine's invariants (results independent of threads and chunks, the deterministic
limit)."""

import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import swarm
from swarm.engine.noise import (NEWTON_FLOOR, NEWTON_TOL, STEPS_PER_PERIOD, newton_tol, noise_step, noisy_simulate,
                                noisy_steady_state)
from swarm.fields import ConstantFieldWarning
from swarm.units import DEFAULT_UNITS

L, C = 8.0, 1.0  # soft springs: at kT below the FENE domain is explored and the mobility varies across it
K, LMAX = C / L**5, L - 4.0
KT = K * LMAX**2 / 4


def static(h):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConstantFieldWarning)
        return swarm.fields.Samples([0.0, 1.0], [h, h])


def boltzmann_moments(h):
    """<x12> and <x12^2> under exp(-U/kT), U the FENE springs and the three dipole pairs at the
    static field h (SPEC section 1), by quadrature on a grid of (x12, x23)."""
    e = np.linspace(-1, 1, 1201)[1:-1]
    x12, x23 = np.meshgrid(L + LMAX * e, L + LMAX * e, indexing="ij")
    fene = lambda x: -0.5 * K * LMAX**2 * np.log(1 - ((x - L) / LMAX) ** 2)  # noqa: E731
    U = fene(x12) + fene(x23) - h**2 / 3 * (x12**-3.0 + x23**-3.0 + (x12 + x23) ** -3.0)
    w = np.exp(-(U - U.min()) / KT)
    return np.sum(w * x12) / np.sum(w), np.sum(w * x12**2) / np.sum(w)


def sampled_x12(h, drift, n=192, seed=3):
    pop = swarm.Population(l1=[L] * n, l2=[L] * n, c1=[C] * n, c2=[C] * n)
    r = noisy_simulate(pop, static(h), 0.0, 20.0, kT=KT, seed=seed, dt=1e-3, samples=401,
                       x0=np.array([0.0, L, 2 * L]), progress=False, thermal_drift=drift)
    assert np.all(r.status == 0)
    return r.x[40:, :, 1] - r.x[40:, :, 0]  # after the first 2 tau (relaxed), samples every 0.05 tau


@pytest.mark.parametrize("h", [0.0, 0.3])
def test_the_shape_is_boltzmann_distributed_and_needs_the_thermal_drift(h):
    mean, second = boltzmann_moments(h)
    for drift in (True, False):
        x12 = sampled_x12(h, drift)
        per_swimmer = x12.mean(axis=0)  # independent swimmers: their time averages give the error
        se = per_swimmer.std(ddof=1) / np.sqrt(per_swimmer.size)
        m2 = (x12**2).mean(axis=0)
        se2 = m2.std(ddof=1) / np.sqrt(m2.size)
        ok = abs(per_swimmer.mean() - mean) < 4 * se and abs(m2.mean() - second) < 4 * se2
        assert ok == drift, (f"h = {h}, drift {drift}: <x12> {per_swimmer.mean():.4f} +- {se:.4f} against "
                             f"{mean:.4f}, <x12^2> {m2.mean():.3f} +- {se2:.3f} against {second:.3f}")


def test_short_time_diffusion_of_a_rigid_rod_is_kirkwoods():
    """D = kT/(18 pi eta a) [1 + 5a/(2b) - 17a^3/(12b^3)]: the mean of the 3x3 mobility at order 3
    (Kirkwood), here D / (kT mu0) = (1 + 5/(2b) - 17/(12 b^3)) / 3 for stiff springs at b."""
    n, b = 256, 8.0
    pop = swarm.Population(l1=[b] * n, l2=[b] * n, c1=[20.0] * n, c2=[20.0] * n)
    kT = DEFAULT_UNITS.kT(300)
    dt, lag = 1e-3, 0.05
    r = noisy_simulate(pop, static(0.0), 0.0, 5.0, kT=kT, seed=9, dt=dt, samples=101, x0=np.array([0.0, b, 2 * b]),
                       progress=False, order=3)
    steps = np.diff(r.centre, axis=0)  # (100, n) displacements over lags of 0.05 tau
    D = np.mean(steps**2) / (2 * lag) / (kT * 1e6)
    kirkwood = (1 + 5 / (2 * b) - 17 / (12 * b**3)) / 3
    assert D == pytest.approx(kirkwood, rel=0.03)
    assert abs(D - 1 / 3) > 0.2 / 3  # without the hydrodynamic coupling it would be 1/3


class FiveAChunk:
    """An executor of chunks of five swimmers on a thread pool."""

    chunk_size = 5

    def __init__(self, pool):
        self.pool = pool

    def map(self, fn, chunks):
        return self.pool.map(fn, chunks)


@pytest.mark.parametrize("max_motion", [0.0, 0.005])  # fixed steps; steps refined at the collapses
def test_results_do_not_depend_on_threads_or_chunks(max_motion):
    rng = np.random.default_rng(2)
    n = 24
    pop = swarm.Population(l1=rng.uniform(10, 18, n), l2=rng.uniform(12, 20, n), c1=rng.uniform(4, 12, n),
                           c2=rng.uniform(4, 12, n))
    f = swarm.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    kT = DEFAULT_UNITS.kT(310)
    run = dict(kT=kT, seed=5, samples=5, progress=False, max_motion=max_motion)
    a = noisy_simulate(pop, f, 0.0, 2 * f.period, threads=1, **run)
    two = noisy_simulate(pop, f, 0.0, 2 * f.period, threads=2, **run)
    with ThreadPoolExecutor(3) as pool:
        b = noisy_simulate(pop, f, 0.0, 2 * f.period, executor=FiveAChunk(pool), **run)
    np.testing.assert_array_equal(a.x, two.x)
    c = noisy_simulate(pop[7:12], f, 0.0, 2 * f.period, **run)
    np.testing.assert_array_equal(a.x, b.x)
    steps = 2 * 800  # per swimmer: refined steps count their substeps
    assert (a.steps > steps).mean() > 0.5 if max_motion else (a.steps < steps * 1.01).all()
    assert not np.array_equal(a.x[:, 7:12], c.x)  # a swimmer's noise is keyed by its index in the batch
    other = noisy_simulate(pop, f, 0.0, 2 * f.period, kT=kT, seed=6, samples=5, progress=False)
    assert not np.array_equal(a.x, other.x)


def test_without_noise_the_scheme_converges_to_the_deterministic_run():
    pop = swarm.Population(l1=[13.2], l2=[17.0], c1=[8.1], c2=[9.8])
    f = swarm.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    P = f.period
    exact = swarm.simulate(pop, f, t0=0.0, t1=2 * P, samples=3, progress=False, atol=1e-10).x
    errors = [np.max(np.abs(noisy_simulate(pop, f, 0.0, 2 * P, kT=0.0, dt=P / spp, samples=3, progress=False).x - exact))
              for spp in (1600, 6400)]
    assert errors[1] < errors[0] / 8 and errors[1] < 1e-4  # second order in dt without noise


def test_a_noisy_steady_state_reports_mean_velocity_error_and_diffusion():
    n = 64
    pop = swarm.Population(l1=[13.2] * n, l2=[17.0] * n, c1=[8.1] * n, c2=[9.8] * n)
    f = swarm.Triangle(hi=1.02, lo=0.55, dbdt=0.59, phi0=0.3)
    r = noisy_steady_state(pop, f, kT=DEFAULT_UNITS.kT(300), cycles=12, seed=1, progress=False)
    assert np.all(r.status == 0) and r.displacements.shape == (12, n)
    det = swarm.steady_state(pop[:1], f).velocity[0]
    # the swimmers' spread of mean velocities is what their standard errors say
    assert np.std(r.velocity) == pytest.approx(np.mean(r.velocity_error), rel=0.35)
    assert abs(np.mean(r.velocity) - det) < 0.02 * det
    # a lone bead diffuses at kT mu0; three beads' centre, coupled, at about a third of it
    assert 0.2 * DEFAULT_UNITS.diffusion(300) < np.mean(r.diffusion) < 0.8 * DEFAULT_UNITS.diffusion(300)


def test_the_normal_numbers_are_standard_normal_and_independent():
    """The kernels' counter-based normals (pairs by Marsaglia's polar method, a fresh key per
    rejected attempt): each number of a pair passes a Kolmogorov-Smirnov test against N(0, 1) and
    has unit variance; no correlation between the two numbers of a pair, between neighbouring
    counters (whose rejected attempts must not reuse each other's numbers), nor between two
    swimmers' keys; the three beads' whole-step increments are the pairs' numbers."""
    import warp as wp
    from scipy import stats

    from swarm.kernels import langevin

    @wp.kernel
    def draw(key0: wp.uint64, out: wp.array2d(dtype=wp.float64), steps: wp.array2d(dtype=wp.float64)):
        i = wp.tid()
        p = langevin.normal_pair(langevin.swimmer_key(key0, wp.uint64(0)), wp.uint64(i))
        q = langevin.normal_pair(langevin.swimmer_key(key0, wp.uint64(1)), wp.uint64(i))
        out[0, i] = p[0]
        out[1, i] = p[1]
        out[2, i] = q[0]
        k = langevin.swimmer_key(key0, wp.uint64(2))
        w = langevin.increments(k, i)
        for b in range(3):
            steps[b, i] = w[b] - langevin.node_normal(k, i, b, 0, 0)

    n = 200_000
    out = wp.zeros((3, n), dtype=wp.float64, device="cpu")
    steps = wp.zeros((3, n), dtype=wp.float64, device="cpu")
    wp.launch(draw, dim=n, inputs=[wp.uint64(7)], outputs=[out, steps], device="cpu")
    z = out.numpy()
    se = 1 / np.sqrt(n)
    for row in z:
        assert stats.kstest(row, "norm").pvalue > 1e-3
        assert abs(row.mean()) < 4 * se and abs(row.var() - 1) < 4 * np.sqrt(2) * se
        assert abs(np.corrcoef(row[:-1], row[1:])[0, 1]) < 4 * se
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert abs(np.corrcoef(z[a], z[b])[0, 1]) < 4 * se
    assert np.all(steps.numpy() == 0.0)


def test_newtons_tolerance_shrinks_with_the_step_as_its_error_down_to_float64s_rounding():
    f = swarm.Triangle(hi=1.02, lo=0.55, dbdt=0.59)
    d0 = noise_step([f], f.period, STEPS_PER_PERIOD)
    assert newton_tol([f], f.period, d0) == NEWTON_TOL
    assert newton_tol([f], f.period, 4 * d0) == NEWTON_TOL
    assert newton_tol([f], f.period, d0 / 10) == pytest.approx(NEWTON_TOL / 1000)
    # at 10^6 times finer steps dt^3 would ask for 1e-26 of the state, far below what float64 resolves
    assert newton_tol([f], f.period, d0 / 1e6) == NEWTON_FLOOR > 40 * np.finfo(float).eps


def test_the_brownian_bridge_is_one_path_at_every_depth_with_brownian_covariance():
    """wiener3 (the refined substeps' Wiener values): W at k / 2^3 is W at 2k / 2^4 exactly (one path
    however finely a step is cut), W(1) is the whole step's increments, and over many keys
    Cov(W(s), W(t)) = min(s, t) and the beads' paths are independent."""
    import warp as wp

    from swarm.kernels import langevin

    @wp.kernel
    def paths(key0: wp.uint64, coarse: wp.array3d(dtype=wp.float64), fine: wp.array3d(dtype=wp.float64)):
        i = wp.tid()
        key = langevin.swimmer_key(key0, wp.uint64(i))
        for k in range(9):
            w = langevin.wiener3(key, 5, 3, k)
            for b in range(3):
                coarse[i, k, b] = w[b]
        for k in range(17):
            w = langevin.wiener3(key, 5, 4, k)
            for b in range(3):
                fine[i, k, b] = w[b]
        whole = langevin.increments(key, 5)
        for b in range(3):
            fine[i, 16, b] = fine[i, 16, b] - whole[b]

    n = 40_000
    coarse = wp.zeros((n, 9, 3), dtype=wp.float64, device="cpu")
    fine = wp.zeros((n, 17, 3), dtype=wp.float64, device="cpu")
    wp.launch(paths, dim=n, inputs=[wp.uint64(11)], outputs=[coarse, fine], device="cpu")
    c, f = coarse.numpy(), fine.numpy()
    assert np.all(f[:, 16] == 0.0)  # W(1): the step's own increments
    np.testing.assert_array_equal(c[:, :8], f[:, 0:16:2])
    assert np.all(c[:, 0] == 0.0)
    t = np.arange(1, 9) / 8
    se = 4 * np.sqrt(2 / n)
    for b in range(3):
        cov = c[:, 1:, b].T @ c[:, 1:, b] / n
        assert np.abs(cov - np.minimum.outer(t, t)).max() < se
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert abs(np.mean(c[:, 4, a] * c[:, 4, b])) < se  # bead paths independent
    # the increments over the eighths are independent with variance 1/8 (what a substep adds)
    dw = np.diff(c[:, :, 0], axis=1)
    assert np.abs(dw.var(axis=0) * 8 - 1).max() < 4 * np.sqrt(2 / n) * 8 / 8 * 1.5
    assert np.abs(np.corrcoef(dw.T) - np.eye(8)).max() < 4 / np.sqrt(n) * 1.5
