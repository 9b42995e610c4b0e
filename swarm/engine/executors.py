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

`concurrent.futures` executors satisfy it as they are. The default, LocalExecutor, runs
the chunks on a pool of `settings.threads` threads (one Warp CPU launch runs on one core
and releases the GIL, so chunks in parallel use every core); a CUDA device gets the whole
population as one chunk.
"""

from __future__ import annotations

import contextlib
import contextvars
from concurrent.futures import ThreadPoolExecutor

from .device import default_threads


class LocalExecutor:
    """Runs chunks in this process: on a pool of `threads` threads when there are several
    (CPU), inline otherwise (one chunk, e.g. a CUDA launch of the whole population)."""

    chunk_size = None  # no preference: the sharding decides

    def __init__(self, threads: int | None = None):
        self.threads = threads or default_threads()

    def map(self, fn, chunks):
        chunks = list(chunks)
        if len(chunks) <= 1 or self.threads == 1:
            yield from map(fn, chunks)
            return
        with ThreadPoolExecutor(max_workers=self.threads) as pool:
            yield from pool.map(fn, chunks)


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
