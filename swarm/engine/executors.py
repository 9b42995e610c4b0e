"""Who runs the chunks of a batch: the executor interface, the local executor, and the
`executing` block that makes an executor the default of every batch inside it.

The executor interface (what `steady_state(..., executor=...)` and
`simulate(..., executor=...)` accept):

    executor.map(fn, chunks) -> iterable of fn(chunk), in the order of `chunks`
    executor.chunk_size      -> optional: swimmers per chunk (None: the default), or a
                                function of the batch size n giving it
    executor.map_unordered(fn, chunks) -> optional, used instead of map when present:
                                iterable of (index into chunks, fn(chunk)) as they finish

`executing(executor)` makes an executor the default of every batch run inside the `with`
block (how a workflow sends all of its batches to one cluster); an explicit `executor=`
wins.

An executor may be given the maps of several batches at once, from several threads
(`concurrently`); `concurrent.futures` executors satisfy the interface as they are. The
default, LocalExecutor, runs the chunks on a pool of `settings.threads` threads (one Warp CPU
launch runs on one core and releases the GIL, so chunks in parallel use every core); a CUDA
device gets the whole population as one chunk.
"""

from __future__ import annotations

import contextlib
import contextvars
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

from .device import default_threads


class LocalExecutor:
    """Runs chunks in this process: on a pool of `threads` threads when there are several
    (CPU), inline otherwise (one chunk, e.g. a CUDA launch of the whole population). Inside
    `opened()` one pool serves every map, from every thread: batches run at once share it."""

    chunk_size = None  # no preference: the sharding decides

    def __init__(self, threads: int | None = None):
        self.threads = threads or default_threads()
        self._pool = None

    @contextlib.contextmanager
    def opened(self):
        """Keep one pool of `threads` threads over the block: the maps of batches run at once
        (from several threads) queue their chunks on it, so it never holds a core back for one
        batch's last chunk while another batch has chunks left, and never runs more than
        `threads` chunks at a time. Leaving the block drops the chunks not yet started."""
        pool = ThreadPoolExecutor(max_workers=self.threads, thread_name_prefix="swarm-chunk")
        self._pool = pool
        try:
            yield self
        finally:
            self._pool = None
            pool.shutdown(wait=False, cancel_futures=True)

    def map(self, fn, chunks):
        chunks = list(chunks)
        if self._pool is not None:
            yield from self._pool.map(fn, chunks)
            return
        if len(chunks) <= 1 or self.threads == 1:
            yield from map(fn, chunks)
            return
        with ThreadPoolExecutor(max_workers=self.threads) as pool:
            yield from pool.map(fn, chunks)


def concurrently(calls, threads: int | None = None) -> list:
    """Run independent engine calls at once (each a callable without arguments that runs its
    batches) and return their results in order, each what the call alone returns (results never
    depend on how chunks are scheduled). All their chunks go to one executor: the current one
    (`executing`: a cluster gets every call's chunks at once), else one LocalExecutor of `threads`
    threads that they share (`opened`): the cores stay busy until the last call's last chunk,
    where calls one after the other leave a core idle at the end of each. The first call that
    raises ends the others' chunks not yet started and its error is raised; so is an interrupt
    of the waiting thread, at once."""
    calls = list(calls)
    if len(calls) <= 1:
        return [c() for c in calls]
    ex = current_executor()
    with contextlib.ExitStack() as stack:
        if ex is None:
            ex = stack.enter_context(LocalExecutor(threads).opened())
        callers = ThreadPoolExecutor(max_workers=len(calls), thread_name_prefix="swarm-call")
        stack.callback(callers.shutdown, wait=False, cancel_futures=True)

        def on(call):
            with executing(ex):
                return call()

        futures = [callers.submit(contextvars.copy_context().run, on, c) for c in calls]
        wait(futures, return_when=FIRST_EXCEPTION)
        for f in futures:
            if f.done() and f.exception() is not None:
                f.result()  # the first error, raised as it was
        return [f.result() for f in futures]


_EXECUTOR = contextvars.ContextVar("swarm_executor", default=None)


@contextlib.contextmanager
def executing(executor):
    """Run the batches inside the block on `executor` (None: leave the current default)."""
    if executor is None:
        yield _EXECUTOR.get()
        return
    token = _EXECUTOR.set(executor)
    try:
        yield executor
    finally:
        _EXECUTOR.reset(token)


def takes_executor(fn):
    """Decorator: `fn(..., executor=None)` runs every engine batch of its call on `executor`
    (how a workflow passes its execution option beside its Settings)."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args, executor=None, **kwargs):
        with executing(executor):
            return fn(*args, **kwargs)

    return wrapper


def current_executor():
    """The executor set by the innermost `executing` block, or None (local threads)."""
    return _EXECUTOR.get()
