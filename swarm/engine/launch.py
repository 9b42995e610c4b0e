"""Thin host side of the kernels: device choice and batches run as chunks by an executor.

A batch (all swimmers of one steady_state or simulate call) is cut into chunks
(swarm.engine.chunk.Chunk: numpy arrays and plain values only, picklable);
`run_chunk(chunk) -> dict[str, np.ndarray]` is a pure function that integrates one chunk
in the process that calls it. `launch_sharded` makes the chunks, hands them to an
executor and assembles the results in swimmer order. Results are bit-identical whatever
the chunking, the executor or the number of workers: every swimmer is independent.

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
population as one chunk. Progress counts finished swimmers as the results come back (as
they finish, with map_unordered).
"""

from __future__ import annotations

import contextlib
import contextvars
import inspect
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import warp as wp

from ..errors import DeviceError
from ..fields import Field
from ..kernels.runs import CUDA_REGISTERS
from ..population import Population
from ..progress import Progress  # the one progress bar (counts swimmers here)
from ..solve import Settings
from .chunk import SWIMMER_AXIS, Chunk, FieldBank, run_chunk

wp.config.log_level = wp.LOG_WARNING
_initialized = False
_announced: set = set()
_NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"
MAX_REGISTERS = "SWARM_CUDA_MAX_REGISTERS"  # environment: the CUDA register cap per thread of the run kernels
_REGISTER_RANGE = (24, 255)  # a thread has at most 255; below 24 not even the field kernel fits
CAP_SUPPORTED = "cuda_max_registers" in inspect.signature(wp.kernel).parameters  # Warp 1.20 has it, 1.14 not


def register_cap(environ=None) -> int | None:
    """The register cap per thread of the CUDA run kernels: SWARM_CUDA_MAX_REGISTERS, a whole
    number from 24 to 255, or where it is unset or empty the kernels' own (CUDA_REGISTERS of
    kernels/runs.py, 128: within it they spill nothing on sm_90). The compiler keeps to the cap
    and spills what does not fit to local memory (docs/pages/explanation/gpu.md); at 255 it uses
    as many as it likes. The CPU code is the same whatever the cap. None with a Warp release that
    cannot cap registers (init says so once when the variable is set)."""
    text = _requested(environ)
    if not text:
        return CUDA_REGISTERS if CAP_SUPPORTED else None
    lo, hi = _REGISTER_RANGE
    try:
        cap = int(text)
    except ValueError:
        cap = None
    if cap is None or not lo <= cap <= hi:
        raise DeviceError(f"{MAX_REGISTERS}={text!r}: expected a whole number of registers per thread from {lo} "
                          f"to {hi} (or unset: the kernels' own, {CUDA_REGISTERS})")
    return cap if CAP_SUPPORTED else None


def register_cap_source(environ=None) -> str:
    """Where the register cap comes from, as reports name it."""
    if _requested(environ):
        return MAX_REGISTERS
    return f"the run kernels' own; {MAX_REGISTERS} sets another"


def _requested(environ=None) -> str:
    return (os.environ if environ is None else environ).get(MAX_REGISTERS, "").strip()


def init():
    """Initialize Warp once, with the register cap of SWARM_CUDA_MAX_REGISTERS on the run
    kernels' module where it is set (register_cap; DeviceError when it is not a valid cap). On
    machines without a CUDA driver Warp's native library prints a warning on stderr; that one line is
    dropped (CPU is the default device), every other line is passed through."""
    global _initialized
    if _initialized:
        return
    import tempfile

    cap = register_cap()
    if cap is not None and cap != CUDA_REGISTERS:  # the module's own cap is set where the module is defined
        from ..kernels import runs

        wp.set_module_options({"cuda_max_registers": cap}, module=runs)
    elif cap is None and _requested():
        print(f"{MAX_REGISTERS} is ignored: Warp {wp.config.version} cannot cap the registers of a kernel "
              "(Warp 1.20 can)", file=sys.stderr, flush=True)

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        tmp.seek(0)
        for line in tmp.read().decode(errors="replace").splitlines():
            if _NO_DRIVER not in line:
                print(line, file=sys.stderr)
    _initialized = True


def announce_compile(kernel, device: str = "cpu") -> bool:
    """Say once, on stderr, why the first launch waits: Warp compiles a kernel module whose
    binary is not in its cache yet (after installing or changing swarm). True if it said so."""
    try:
        block = 1 if str(device).startswith("cpu") else kernel.module.options.get("block_dim")  # as wp.launch
        ident = kernel.module.get_module_identifier(block)
    except Exception:  # an unknown Warp version: say nothing rather than fail
        return False
    if ident in _announced:
        return False
    _announced.add(ident)
    if os.path.isdir(os.path.join(wp.config.kernel_cache_dir, ident)):
        return False
    print("compiling kernels (first run only; later runs load them from Warp's cache)", file=sys.stderr, flush=True)
    return True


_LOAD = threading.Lock()


def preload(kernel, device: str = "cpu"):
    """Load (compile or read from the cache) the module of `kernel` for `device`, one thread at
    a time: shards launch it from several threads, and a first load in two threads at once is
    not safe in every Warp release (Warp 1.14 then fails with "Failed to find forward kernel")."""
    block = 1 if str(device).startswith("cpu") else kernel.module.options.get("block_dim")  # as wp.launch
    with _LOAD:
        kernel.module.load(wp.get_device(device), block)


def resolve_device(device: str | None = None) -> str:
    """'cpu' (default), 'cuda' / 'cuda:N' (error if absent) or 'auto' (CUDA when present).
    The environment variable SWARM_DEVICE sets the default."""
    init()
    where = "device"
    if not device and os.environ.get("SWARM_DEVICE"):
        device, where = os.environ["SWARM_DEVICE"], "SWARM_DEVICE"  # the messages name where it came from
    device = device or "cpu"
    if device == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if device.startswith("cuda"):
        if not wp.is_cuda_available():
            raise DeviceError(f"{where} {device!r}: no CUDA device is available here (use 'cpu' or 'auto')")
        if device != "cuda" and device not in {d.alias for d in wp.get_cuda_devices()}:
            raise DeviceError(f"{where} {device!r}: no such CUDA device (have: "
                              + ", ".join(d.alias for d in wp.get_cuda_devices()) + ")")
        return "cuda:0" if device == "cuda" else device
    if device != "cpu":
        raise DeviceError(f"{where}: must be 'cpu', 'cuda', 'cuda:N' or 'auto', got {device!r}")
    return device


def default_threads() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def shards(n: int, device: str, threads: int | None, shard_size: int | None = None) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) index ranges; several per thread so the pool balances load."""
    if n == 0:
        return [(0, 0)]
    if device != "cpu" and shard_size is None:
        return [(0, n)]
    threads = threads or default_threads()
    size = shard_size or max(1, min(256, -(-n // (4 * threads))))
    return [(lo, min(n, lo + size)) for lo in range(0, n, size)]


class LocalExecutor:
    """Runs chunks in this process: on a pool of `threads` threads when there are several
    (CPU), inline otherwise (one chunk, e.g. a CUDA launch of the whole population)."""

    chunk_size = None  # no preference: shards() decides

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
    chunks), assemble the results in swimmer order. `progress`: True / False / None (a bar
    on stderr when it is a terminal) or a callable given the number of swimmers of each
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
