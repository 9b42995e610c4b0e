"""Thin host side of the kernels: device choice, the structs the kernels read, and
sharded launches from a thread pool (one Warp CPU launch runs on one core and releases
the GIL, so shards in parallel use every core; a CUDA device gets the whole population)."""

from __future__ import annotations

import os
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import warp as wp

from ..errors import DeviceError
from ..fields import Field
from ..population import PARAMS, Population
from ..progress import Progress  # the one progress bar (counts swimmers here)
from ..solve import Settings

wp.config.log_level = wp.LOG_WARNING
_initialized = False
_NO_DRIVER = "Could not find or load the NVIDIA CUDA driver"


def init():
    """Initialize Warp once. On machines without a CUDA driver Warp's native library prints
    a warning on stderr; that one line is dropped (CPU is the default device), every other
    line is passed through."""
    global _initialized
    if _initialized:
        return
    import tempfile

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


def resolve_device(device: str | None = None) -> str:
    """'cpu' (default), 'cuda' / 'cuda:N' (error if absent) or 'auto' (CUDA when present).
    The environment variable SWARM_DEVICE sets the default."""
    init()
    device = device or os.environ.get("SWARM_DEVICE") or "cpu"
    if device == "auto":
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if device.startswith("cuda"):
        if not wp.is_cuda_available():
            raise DeviceError(f"device {device!r}: no CUDA device is available here (use 'cpu' or 'auto')")
        if device != "cuda" and device not in {d.alias for d in wp.get_cuda_devices()}:
            raise DeviceError(f"device {device!r}: no such CUDA device (have: "
                              + ", ".join(d.alias for d in wp.get_cuda_devices()) + ")")
        return "cuda:0" if device == "cuda" else device
    if device != "cpu":
        raise DeviceError(f"device: must be 'cpu', 'cuda', 'cuda:N' or 'auto', got {device!r}")
    return device


def default_threads() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def field_struct(fields: list[Field], device: str):
    """The field bank the kernels read: all fields' piece tables back to back."""
    from ..kernels.field import FieldTable

    tables = [f.table for f in fields]
    s = FieldTable()
    f64 = wp.float64
    s.start = wp.array(np.concatenate([t.knots[:-1] for t in tables]), dtype=f64, device=device)
    s.stop = wp.array(np.concatenate([t.knots[1:] for t in tables]), dtype=f64, device=device)
    s.kind = wp.array(np.concatenate([t.kind for t in tables]).astype(np.int32), dtype=wp.int32, device=device)
    s.coef = wp.array(np.concatenate([t.coef for t in tables]), dtype=wp.vec4d, device=device)
    n = np.array([t.n for t in tables], np.int32)
    s.first = wp.array(np.concatenate([[0], np.cumsum(n)[:-1]]).astype(np.int32), dtype=wp.int32, device=device)
    s.n = wp.array(n, dtype=wp.int32, device=device)
    s.period = wp.array([float(t.period) for t in tables], dtype=f64, device=device)
    s.shift = wp.array([float(t.shift) for t in tables], dtype=f64, device=device)
    return s


def solver_structs(settings: Settings, device: str):
    """The method (Tableau) and the controls (Controls) of a run as the kernels read them."""
    from ..kernels.stepper import Controls, Tableau

    m = settings.method
    tab = Tableau()
    tab.a = wp.array(m.a, dtype=wp.float64, device=device)
    tab.pred = wp.array(m.pred, dtype=wp.float64, device=device)
    tab.b = wp.array(np.asarray(m.b, float), dtype=wp.float64, device=device)
    tab.e = wp.array(m.error_weights, dtype=wp.float64, device=device)
    tab.c = wp.array(np.asarray(m.c, float), dtype=wp.float64, device=device)
    tab.stages = m.stages
    tab.gamma = m.gamma
    tab.exponent = 1.0 / (m.embedded_order + 1)
    c = settings.controller
    ctl = Controls()
    for name in ("atol", "rtol", "safety", "fac_min", "fac_max", "beta1", "beta2"):
        setattr(ctl, name, float(getattr(c, name)))
    ctl.h_min = float(c.dt_min)
    ctl.h_max = float(min(c.dt_max, 1e300))
    ctl.newton_tol = float(settings.newton.tol)
    ctl.max_newton = int(settings.newton.max_iter)
    ctl.max_steps = int(c.max_steps)
    ctl.order = int(settings.order)
    return tab, ctl


def shards(n: int, device: str, threads: int | None, shard_size: int | None = None) -> list[tuple[int, int]]:
    """Contiguous [lo, hi) index ranges; several per thread so the pool balances load."""
    if device != "cpu":
        return [(0, n)]
    threads = threads or default_threads()
    size = shard_size or max(1, min(256, -(-n // (4 * threads))))
    return [(lo, min(n, lo + size)) for lo in range(0, n, size)]


def launch_sharded(kernel, population: Population, fields: list[Field], settings: Settings, scalars: list,
                   per_swimmer_in: dict, outputs: dict, device: str, threads: int | None = None,
                   progress: bool | None = None, desc: str = "swimmers", shard_size: int | None = None):
    """Launch `kernel` over the population shard by shard.

    Inputs are (design arrays, field, tableau, controls, *scalars-and-shared-arrays,
    *per-swimmer inputs sliced per shard, *outputs). Per-swimmer inputs keep their numpy
    dtype (int32 or float64). `outputs` maps a name to
    (dtype, trailing shape, axis of the swimmer index); results come back as numpy arrays.
    """
    init()
    n = population.size
    fstruct = field_struct(fields, device)
    tab, ctl = solver_structs(settings, device)
    shared = [wp.array(v, dtype=wp.float64, device=device) if isinstance(v, np.ndarray) else v for v in scalars]
    results = {}
    for name, (dtype, shape, axis) in outputs.items():
        full = list(shape)
        full.insert(axis, n)
        results[name] = np.zeros(full, dtype=np.int32 if dtype is wp.int32 else np.float64)
    design = population.arrays()

    def run(span):
        lo, hi = span
        m = hi - lo
        ins = [wp.array(design[k][lo:hi], dtype=wp.float64, device=device) for k in PARAMS]
        ins += [fstruct, tab, ctl]
        ins += shared
        ins += [wp.array(np.ascontiguousarray(v[lo:hi]), dtype=wp.int32 if v.dtype == np.int32 else wp.float64,
                         device=device) for v in per_swimmer_in.values()]
        outs = {}
        for name, (dtype, shape, axis) in outputs.items():
            full = list(shape)
            full.insert(axis, m)
            outs[name] = wp.zeros(tuple(full), dtype=dtype, device=device)
        wp.launch(kernel, dim=m, inputs=ins + list(outs.values()), device=device)
        for name, (dtype, shape, axis) in outputs.items():
            idx = [slice(None)] * (len(shape) + 1)
            idx[axis] = slice(lo, hi)
            results[name][tuple(idx)] = outs[name].numpy()
        return m

    spans = shards(n, device, threads, shard_size)
    bar = Progress(n, desc, progress)
    try:
        if len(spans) == 1:
            bar.update(run(spans[0]))
        else:
            with ThreadPoolExecutor(max_workers=threads or default_threads()) as pool:
                for m in pool.map(run, spans):
                    bar.update(m)
    finally:
        bar.close()
    return results
