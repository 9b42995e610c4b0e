"""The Dask executor of the engine's chunks: `map_unordered(fn, chunks)` submits one task
per chunk, writes each finished chunk as a part (when a part store is set) the moment it
arrives and hands it back at once, so the engine's progress counts finished swimmers from
any worker; the engine puts the results in swimmer order. A chunk whose part is already
on disk (resume) is not submitted. A worker that dies loses nothing: the scheduler reruns
its chunks elsewhere (each swimmer is independent, so the result is the same)."""

from __future__ import annotations

import threading
import uuid

from ..errors import ClusterError


class SchedulerLost(ClusterError):
    """The connection to the scheduler broke mid-run; `done` chunks had finished (and, with
    a part store, were written)."""

    def __init__(self, where: str, done: int, total: int, why: str):
        self.where, self.done, self.total = where, done, total
        super().__init__(f"cluster: lost the Dask scheduler at {where} after {done} of {total} chunk(s) ({why})")
from .connect import Connection, connect
from .parts import PartStore, chunk_key
from .spec import DEFAULT_CHUNK

MIN_TASKS = 16  # a batch is cut into at least this many tasks when it has that many swimmers


class DaskExecutor:
    """Runs chunks as Dask tasks on `client`. chunk: swimmers per task; parts: a PartStore
    (checkpoints) or None; retries: extra attempts of a chunk that raised on a worker."""

    kind = "dask"

    def __init__(self, client, chunk: int = DEFAULT_CHUNK, parts: PartStore | None = None, retries: int = 2,
                 connection: Connection | None = None):
        self.client = client
        self.chunk = int(chunk)
        self.parts = parts
        self.retries = int(retries)
        self.connection = connection
        self.submitted = 0  # chunks sent to workers by this executor (not counting reused parts)
        self._count = threading.Lock()  # batches run at once (engine.concurrently) count from their own threads

    def chunk_size(self, n: int) -> int:
        """Swimmers per chunk for a batch of n: `chunk`, smaller for a small batch so that it
        still makes MIN_TASKS tasks. It depends on n and `chunk` only (not on the workers),
        so a resumed run cuts the batch the same way."""
        return max(1, min(self.chunk, -(-n // MIN_TASKS)))

    def map_unordered(self, fn, chunks):
        """(index, fn(chunk)) for every chunk, as chunks finish on any worker (reused parts
        first); each finished chunk is written as a part before it is handed back."""
        from concurrent.futures import CancelledError

        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        chunks = list(chunks)
        keys = [chunk_key((fn, c)) for c in chunks] if self.parts is not None else [None] * len(chunks)
        if self.parts is not None:
            self.parts.check(keys)
        pending, reused = {}, []
        token = uuid.uuid4().hex[:12]
        for i, c in enumerate(chunks):
            r = self.parts.get(keys[i]) if self.parts is not None else None
            if r is not None:
                reused.append((i, r))
                continue
            pending[self.client.submit(fn, c, key=f"swarm-chunk-{token}-{i}", pure=False, retries=self.retries)] = i
        with self._count:
            self.submitted += len(pending)
        try:
            yield from reused
            done, total = len(reused), len(chunks)
            stream = iter(as_completed(list(pending), loop=self.client.loop))
            while True:
                try:
                    fut = next(stream)
                except StopIteration:
                    break
                except (OSError, TimeoutError, CancelledError) as e:
                    raise self._lost(done, total, e) from None
                i = pending.pop(fut)
                try:
                    r = fut.result()
                except KilledWorker as e:
                    raise ClusterError(f"cluster: chunk {i} killed the workers that ran it ({e}); "
                                       "too little memory per worker?") from None
                except (OSError, TimeoutError, CancelledError) as e:
                    if fut.status == "error":  # raised by the chunk itself on a worker
                        raise
                    raise self._lost(done, total, e) from None
                done += 1
                fut.release()
                if self.parts is not None:
                    self.parts.put(keys[i], r, i)
                yield i, r
        finally:
            for fut in pending:
                fut.cancel()

    def _lost(self, done: int, total: int, e: BaseException) -> SchedulerLost:
        why = (str(e).splitlines() or [""])[0][:120] or type(e).__name__
        return SchedulerLost(str(self.client.scheduler.address), done, total, why)

    def map(self, fn, chunks):
        """fn(chunk) for every chunk, in chunk order."""
        chunks = list(chunks)
        out = dict(self.map_unordered(fn, chunks))
        return [out[i] for i in range(len(chunks))]

    def workers(self) -> int:
        """Worker threads the scheduler has now."""
        return int(sum(self.client.nthreads().values()))

    def close(self):
        if self.connection is not None:
            self.connection.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return f"DaskExecutor({self.client.scheduler.address}, chunk={self.chunk}, parts={self.parts})"


def executor(target, chunk: int | None = None, parts=None, resume: bool = False) -> DaskExecutor:
    """A Dask executor for the engine from a distributed.Client, a scheduler address
    ("tcp://host:8786"), "local:N" (a LocalCluster of N single-threaded worker processes,
    closed with the executor) or a ClusterSpec. parts: a folder for checkpoints (one
    Parquet file per finished chunk); resume: reuse the parts whose inputs match.

        with swarm.cluster.executor("local:2") as ex:
            res = swarm.steady_state(pop, field, executor=ex)
    """
    from .spec import ClusterSpec

    conn = connect(target)
    size = chunk if chunk is not None else (target.chunk if isinstance(target, ClusterSpec) else DEFAULT_CHUNK)
    store = None
    if parts is not None:
        store = parts if isinstance(parts, PartStore) else PartStore(parts, resume=resume)
    return DaskExecutor(conn.client, chunk=size, parts=store, connection=conn)
