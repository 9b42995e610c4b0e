"""The execution seam: a batch is cut into picklable chunks run by an executor; results come
back in swimmer order and are bit-identical whatever the chunking or the executor."""

import pickle
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
import multiprocessing

import numpy as np
import pytest

import swarm
from swarm import engine


@pytest.fixture(scope="module")
def batch(mixed_batch):
    return mixed_batch(11, 23)


class Sized:
    """A concurrent.futures executor with a chunk size: the whole executor interface."""

    def __init__(self, pool, chunk_size):
        self.pool, self.chunk_size = pool, chunk_size

    def map(self, fn, chunks):
        return self.pool.map(fn, chunks)


def assert_same(a, b, names):
    for k in names:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)


STEADY = ("velocity", "displacement", "cycles", "status", "final_t", "final_x", "steps")
SIM = ("x", "status", "final_x", "steps")


@pytest.mark.parametrize("chunk_size", [1, 5, 100])
def test_results_do_not_depend_on_chunking(batch, chunk_size):
    pop, fields, fidx = batch
    ref = swarm.steady_state(pop, fields, field_index=fidx, threads=1)
    sim_ref = swarm.simulate(pop, fields, 0.0, 7.0, samples=31, field_index=fidx, threads=1)
    seen = []
    with ThreadPoolExecutor(3) as pool:
        ex = Sized(pool, chunk_size)
        r = swarm.steady_state(pop, fields, field_index=fidx, executor=ex, progress=seen.append)
        s = swarm.simulate(pop, fields, 0.0, 7.0, samples=31, field_index=fidx, executor=ex)
    assert_same(r, ref, STEADY)
    assert_same(s, sim_ref, SIM)
    assert sum(seen) == pop.size and len(seen) == -(-pop.size // chunk_size)


def test_chunks_carry_only_numpy_and_their_own_fields(batch):
    pop, fields, fidx = batch
    fidx = np.zeros(pop.size, np.int32)
    fidx[10:] = 2
    params = {"headstart": 0.3, "max_cycles": 20, "cycle_tol": 1e-6, "accelerate": 1}
    chunks = engine.make_chunks("steady", pop, fields, swarm.Settings(), "cpu", params, {"field_index": fidx},
                                [(0, 10), (10, 23)])
    assert [c.bank.n.size for c in chunks] == [1, 1]  # each chunk holds only the field it uses
    np.testing.assert_array_equal(chunks[1].bank.coef, fields[2].table.coef)
    copy = pickle.loads(pickle.dumps(chunks[1]))
    a, b = engine.run_chunk(chunks[1]), engine.run_chunk(copy)
    assert set(a) == {"velocity", "displacement", "cycles", "final_t", "final_x", "status", "steps",
                      "rhs_evals", "jac_evals", "accelerated", "refined", "multiplier"}
    for k in a:
        assert isinstance(a[k], np.ndarray)
        np.testing.assert_array_equal(a[k], b[k])


def test_process_pool_gives_the_local_result(batch):
    """Chunks run in other processes (spawned: nothing inherited but the pickled chunk)."""
    pop, fields, fidx = batch
    ref = swarm.steady_state(pop, fields, field_index=fidx)
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        r = swarm.steady_state(pop, fields, field_index=fidx, executor=Sized(pool, 8))
    assert_same(r, ref, STEADY)


class Reversed:
    """An executor that hands results back as they finish, here last chunk first."""

    chunk_size = 4

    def map_unordered(self, fn, chunks):
        chunks = list(chunks)
        for i in reversed(range(len(chunks))):
            yield i, fn(chunks[i])


def test_results_finished_out_of_order_are_placed_in_swimmer_order(batch):
    pop, fields, fidx = batch
    ref = swarm.simulate(pop, fields, 0.0, 3.0, samples=7, field_index=fidx)
    seen = []
    r = swarm.simulate(pop, fields, 0.0, 3.0, samples=7, field_index=fidx, executor=Reversed(), progress=seen.append)
    assert_same(r, ref, SIM)
    assert seen[0] == pop.size % 4 and sum(seen) == pop.size
