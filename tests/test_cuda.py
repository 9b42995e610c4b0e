"""CPU and CUDA give the same answers: 10^4 heterogeneous swimmers, velocities within 1e-9
and the same status for every swimmer (runs only where a CUDA device is present; on a
machine without one every test here is skipped with that reason)."""

import numpy as np
import pytest
import warp as wp

import swarm
from swarm import engine
from swarm.bench import make_box_population, make_population, optimum_field

engine.init()
pytestmark = pytest.mark.skipif(not wp.is_cuda_available(), reason="no CUDA device on this machine "
                                "(warp.is_cuda_available() is False); run benchmarks/gpu.sh on a GPU machine")
N = 10_000


def _explain(cpu, gpu, pop, what: str) -> str:
    """The first swimmers where the two devices differ, with their designs."""
    bad = np.flatnonzero((cpu.status != gpu.status) | (np.abs(cpu.velocity - gpu.velocity) > 1e-9))
    rows = [f"swimmer {i}: l1={pop.l1[i]:.6g} l2={pop.l2[i]:.6g} c1={pop.c1[i]:.6g} c2={pop.c2[i]:.6g}: "
            f"cpu {cpu.status[i]} v={cpu.velocity[i]!r} cycles={cpu.cycles[i]} steps={cpu.steps[i]}, "
            f"cuda {gpu.status[i]} v={gpu.velocity[i]!r} cycles={gpu.cycles[i]} steps={gpu.steps[i]}" for i in bad[:5]]
    return f"{what}: {bad.size} of {pop.size} swimmers differ\n" + "\n".join(rows)


def _same(cpu, gpu, pop, what):
    assert np.array_equal(cpu.status, gpu.status) and np.all(np.abs(cpu.velocity - gpu.velocity) <= 1e-9), \
        _explain(cpu, gpu, pop, what)


def test_ten_thousand_swimmers_around_the_optimum_two_fields():
    """10^4 designs, l1, l2, c1, c2 each within 15 % of the optimum (collapsing and
    non-collapsing swimmers), half under the triangle optimum, half under a cosine."""
    rng = np.random.default_rng(2)
    pop = make_population(N, spread=0.15, seed=2)
    fields = [optimum_field(), swarm.fields.Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5)]
    idx = rng.integers(0, 2, N).astype(np.int32)
    cpu = swarm.steady_state(pop, fields, field_index=idx, device="cpu", progress=False)
    gpu = swarm.steady_state(pop, fields, field_index=idx, device="cuda", progress=False)
    assert len(cpu.status_counts()) >= 1 and np.sum(cpu.ok) > N // 2
    _same(cpu, gpu, pop, "around the optimum")


def test_ten_thousand_swimmers_from_the_paper_box():
    """10^4 designs from the paper's box under one triangle field: fast and slow
    swimmers, some not periodic within max_cycles, in one launch."""
    pop = make_box_population(N, seed=3)
    cpu = swarm.steady_state(pop, optimum_field(), device="cpu", progress=False)
    gpu = swarm.steady_state(pop, optimum_field(), device="cuda", progress=False)
    _same(cpu, gpu, pop, "paper box")


def test_simulate_cpu_equals_cuda(paper_schedule, triangle_optimum, swimmer_b):
    pair = swarm.Population.concat([triangle_optimum, swimmer_b])
    cpu = swarm.simulate(pair, paper_schedule, 0.0, paper_schedule.period, samples=501, device="cpu")
    gpu = swarm.simulate(pair, paper_schedule, 0.0, paper_schedule.period, samples=501, device="cuda")
    np.testing.assert_allclose(gpu.x, cpu.x, rtol=0, atol=1e-8)
    np.testing.assert_array_equal(gpu.status, cpu.status)
    assert abs(gpu.x[-1, 0, 1] - 7.536) < 2e-3
