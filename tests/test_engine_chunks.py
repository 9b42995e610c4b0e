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


def test_batches_run_at_once_share_one_pool_and_give_what_each_gives_alone():
    """engine.concurrently: noisy batches run at once give, bit for bit, what each gives alone, and
    every chunk of every batch runs on the one pool of `threads` threads they share (batches one after
    the other each leave a core idle for their last chunk)."""
    import threading

    from swarm.engine.executors import LocalExecutor, concurrently
    from swarm.engine.noise import noisy_simulate

    pop = swarm.Population(l1=[13.2, 13.0, 12.8] * 3, l2=17.0, c1=8.1, c2=[9.8, 9.6, 9.4] * 3)
    field = swarm.fields.Triangle(1.02, 0.55, 0.59, phi0=0.3)
    runs = [dict(kT=kT, seed=seed) for kT, seed in ((1e-9, 1), (2e-9, 2), (1e-9, 3))]

    def play(r):
        return noisy_simulate(pop, field, 0.0, 2.0, r["kT"], seed=r["seed"], samples=5,
                              progress=False, threads=2)

    alone = [play(r) for r in runs]
    names = set()
    from swarm.engine import launch

    run_chunk = launch.run_chunk

    def recorded(chunk):
        names.add(threading.current_thread().name)
        return run_chunk(chunk)

    launch.run_chunk = recorded
    try:
        together = concurrently([lambda r=r: play(r) for r in runs], threads=2)
    finally:
        launch.run_chunk = run_chunk
    for a, b in zip(alone, together):
        assert_same(a, b, SIM)
    assert len(names) <= 2 and all(n.startswith("swarm-chunk") for n in names), names

    pool = LocalExecutor(2)
    with pool.opened():
        seen = set()
        list(pool.map(lambda i: seen.add(threading.current_thread().name), range(8)))
        assert seen and all(n.startswith("swarm-chunk") for n in seen)


def test_the_first_batch_that_fails_ends_batches_run_at_once_without_waiting_for_the_others():
    import threading

    from swarm.engine.executors import concurrently

    release, finished = threading.Event(), threading.Event()

    def slow():
        release.wait(60)
        finished.set()

    def failing():
        raise ValueError("the second batch's input")

    try:
        with pytest.raises(ValueError, match="second batch"):
            concurrently([slow, failing], threads=2)
        assert not finished.is_set()  # raised while the first was still running
    finally:
        release.set()


def test_an_interrupt_ends_batches_run_at_once_without_running_their_other_chunks():
    """Ctrl-C while batches run at once (a stress certificate under noise): the waiting thread
    gets the interrupt at once, and the chunks not yet started are dropped, not run."""
    import signal
    import threading

    from swarm.engine import launch
    from swarm.engine.executors import concurrently
    from swarm.engine.noise import noisy_simulate

    pop = swarm.Population(l1=[13.2, 13.0, 12.8, 13.1] * 2, l2=17.0, c1=8.1, c2=9.8)
    field = swarm.fields.Triangle(1.02, 0.55, 0.59, phi0=0.3)
    started, done = threading.Event(), []
    run_chunk = launch.run_chunk

    def recorded(chunk):
        started.set()
        out = run_chunk(chunk)
        done.append(1)
        return out

    def interrupt():  # Ctrl-C as a terminal gives it: to the process, which hands it to its main thread
        started.wait(60)
        signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)

    calls = [lambda s=s: noisy_simulate(pop, field, 0.0, 400.0, 1e-9, seed=s, samples=2, progress=False, threads=2)
             for s in range(3)]  # 8 chunks of one swimmer each, 24 in all
    launch.run_chunk = recorded
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)  # as `swarm` installs it (a shell may ignore it)
    threading.Thread(target=interrupt, daemon=True).start()
    try:
        with pytest.raises(KeyboardInterrupt):
            concurrently(calls, threads=2)
        finished = len(done)
    finally:
        launch.run_chunk = run_chunk
        signal.signal(signal.SIGINT, handler)
    assert finished < 24
