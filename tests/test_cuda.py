"""CPU and CUDA give the same answers (runs only where a CUDA device is present)."""

import numpy as np
import pytest
import warp as wp

import swarm
from swarm import engine

engine.init()
pytestmark = pytest.mark.skipif(not wp.is_cuda_available(), reason="no CUDA device on this machine")


def test_steady_state_cpu_equals_cuda(triangle_field):
    rng = np.random.default_rng(2)
    n = 257
    pop = swarm.Population(rng.uniform(11, 15, n), rng.uniform(15, 19, n), rng.uniform(6, 10, n), rng.uniform(8, 12, n))
    second = swarm.fields.Cosine(0.52, 0.884, dbdt=0.59, phi0=1.5)
    idx = (np.arange(n) % 2).astype(np.int32)
    cpu = swarm.steady_state(pop, [triangle_field, second], field_index=idx, device="cpu")
    gpu = swarm.steady_state(pop, [triangle_field, second], field_index=idx, device="cuda")
    np.testing.assert_array_equal(cpu.status, gpu.status)
    np.testing.assert_allclose(gpu.velocity, cpu.velocity, rtol=0, atol=1e-9)


def test_simulate_cpu_equals_cuda(paper_schedule, triangle_optimum, swimmer_b):
    pair = swarm.Population.concat([triangle_optimum, swimmer_b])
    cpu = swarm.simulate(pair, paper_schedule, 0.0, paper_schedule.period, samples=501, device="cpu")
    gpu = swarm.simulate(pair, paper_schedule, 0.0, paper_schedule.period, samples=501, device="cuda")
    np.testing.assert_allclose(gpu.x, cpu.x, rtol=0, atol=1e-8)
    assert abs(gpu.x[-1, 0, 1] - 7.536) < 2e-3
