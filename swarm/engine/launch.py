"""The sharded launch of a batch: its swimmers cut into chunks, the chunks handed to an
executor, the results assembled in swimmer order.

A batch (all swimmers of one steady_state or simulate call) is cut into chunks
(swarm.engine.chunk.Chunk: numpy arrays and plain values only, picklable);
`run_chunk(chunk) -> dict[str, np.ndarray]` is a pure function that integrates one chunk
in the process that calls it. `launch_sharded` makes the chunks, hands them to an
executor (swarm.engine.executors describes the interface) and assembles the results in
swimmer order. Results are bit-identical whatever the chunking, the executor or the number
of workers: every swimmer is independent. Progress counts finished swimmers as the results
come back (as they finish, with map_unordered).
"""

from __future__ import annotations

import numpy as np

from ..fields import Field
from ..population import Population
from ..progress import Progress  # the one progress bar (counts swimmers here)
from ..solve import Settings
from .chunk import SWIMMER_AXIS, Chunk, FieldBank, run_chunk
from .device import default_threads
from .executors import LocalExecutor, current_executor
from .startup import announce_compile, init


def shards(n: int, device: str, threads: int | None, shard_size: int | None = None) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) index ranges; several per thread so the pool balances load."""
    if n == 0:
        return [(0, 0)]
    if device != "cpu" and shard_size is None:
        return [(0, n)]
    threads = threads or default_threads()
    size = shard_size or max(1, min(256, -(-n // (4 * threads))))
    return [(lo, min(n, lo + size)) for lo in range(0, n, size)]


def make_chunks(kind: str, population: Population, fields: list[Field], settings: Settings, device: str,
                params: dict, inputs: dict, spans: list[tuple[int, int]], reduce=None) -> list[Chunk]:
    """One Chunk per [lo, hi) span. `inputs` are per-swimmer arrays (first axis the
    swimmer); inputs["field_index"] indexes `fields`. Each chunk carries only the fields
    its swimmers use, its field_index renumbered into them, and `reduce` (see Chunk)."""
    tables = [f.table for f in fields]
    design = population.arrays()
    fidx = np.asarray(inputs["field_index"], np.int32)
    chunks = []
    for lo, hi in spans:
        used, local = np.unique(fidx[lo:hi], return_inverse=True) if hi > lo else (np.zeros(1, int), fidx[:0])
        ins = {k: np.ascontiguousarray(v[lo:hi]) for k, v in inputs.items()}
        ins["field_index"] = local.astype(np.int32).reshape(-1)
        chunks.append(Chunk(kind=kind, lo=lo, design={k: v[lo:hi] for k, v in design.items()},
                            bank=FieldBank.of([tables[i] for i in used]), settings=settings, device=device,
                            params=params, inputs=ins, reduce=reduce))
    return chunks


def assemble(chunks: list[Chunk], results, n: int, on_chunk=None) -> dict[str, np.ndarray]:
    """Chunk results, an iterable of (chunk index, result) in any order, placed in swimmer
    order; on_chunk(swimmers) after each."""
    out = {}
    for i, r in results:
        chunk = chunks[i]
        for name, a in r.items():
            axis = SWIMMER_AXIS.get(name, 0)
            if name not in out:
                shape = list(a.shape)
                shape[axis] = n
                out[name] = np.zeros(shape, a.dtype)
            idx = [slice(None)] * a.ndim
            idx[axis] = slice(chunk.lo, chunk.lo + chunk.size)
            out[name][tuple(idx)] = a
        if on_chunk is not None:
            on_chunk(chunk.size)
    return out


def launch_sharded(kind: str, population: Population, fields: list[Field], settings: Settings, params: dict,
                   inputs: dict, device: str, progress=None, desc: str = "swimmers", executor=None,
                   shard_size: int | None = None, reduce=None) -> dict[str, np.ndarray]:
    """Run a batch of kind 'steady' or 'simulate': make chunks, executor.map(run_chunk,
    chunks), assemble the results in swimmer order. `progress`: True / False / None (swarm.progress:
    a bar when stderr is a terminal or in a notebook) or a callable given the number of swimmers of each
    finished chunk. `executor`: None runs locally (LocalExecutor(settings.threads)); see the
    module docstring for the interface. `reduce`: applied to each chunk's outputs where it
    runs (see Chunk); the assembled result is then the reduced outputs."""
    init()
    n = population.size
    if executor is None:
        executor = current_executor() or LocalExecutor(settings.threads)
    size = shard_size or getattr(executor, "chunk_size", None)
    if callable(size):
        size = size(n)
    spans = shards(n, device, settings.threads, size)
    chunks = make_chunks(kind, population, fields, settings, device, params, inputs, spans, reduce)
    if progress is not False:
        from ..kernels import runs

        announce_compile(runs.steady_kernel if kind == "steady" else runs.simulate_kernel, device)
    bar = None if callable(progress) else Progress(n, desc, progress)
    update = progress if bar is None else bar.update
    try:
        if hasattr(executor, "map_unordered"):
            results = executor.map_unordered(run_chunk, chunks)
        else:
            results = enumerate(executor.map(run_chunk, chunks))
        return assemble(chunks, results, n, update)
    finally:
        if bar is not None:
            bar.close()
