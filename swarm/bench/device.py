"""The device benchmark: the engine on one device (CUDA or CPU) from 10^3 to 10^6 swimmers,
and the same swimmers on a second run side by side.

1. A seeded, prefix-stable population (`runner.make_population`, or the paper's box with
   ``designs="box"``) under the optimum's triangle field, float64 throughout.
2. Warm-up on a few swimmers on every device used (Warp kernel compilation or the load
   from its kernel cache), excluded from the timings.
3. For every size, smallest first: wall time (best of ``repeat``), time per swimmer,
   swimmer-cycles per second, steps per cycle, and the device memory Warp allocated
   during the run (peak of Warp's allocation tracker, and on CUDA the rise of the
   memory pool's high-water mark), per swimmer. On the CPU the per-swimmer memory is
   reported as n/a: CPU launches read and write numpy arrays in place (Warp allocates
   nothing), and their memory follows the shards in flight, not the population.
4. Side by side on the first ``compare`` swimmers: on CUDA the same swimmers on the CPU
   (all cores); on the CPU the same swimmers on one thread (a run that shares no launch
   with the first). Largest velocity difference over the swimmers both runs call ok,
   status and cycle-count mismatches, and both per-swimmer times with their ratio.

The CUDA block size is Warp's launch default (the engine passes none); it is reported.
`run_device_benchmark` returns a JSON-ready dict; `report.format_device_report` prints it.
"""

from __future__ import annotations

import os
import time

import numpy as np

from .. import engine
from ..engine import steady_state
from ..engine.memory import MemoryProbe, device_info
from ..status import Status, status_counts
from .runner import OPTIMUM_FIELD, quiet, log_stderr, timed, machine_info, make_box_population, make_population, \
    optimum_field

#: sizes of the device table when none are given
DEVICE_SIZES = {"cuda": (1_000, 10_000, 100_000, 1_000_000), "cpu": (1_000, 10_000)}
#: Warp's default CUDA block size (threads per block) when a launch does not set one
WARP_CUDA_BLOCK_DIM = 256

def block_size(device: str) -> dict:
    """The CUDA block size the launches use (None on the CPU, which has no blocks)."""
    if not device.startswith("cuda"):
        return {"block_dim": None, "source": "CPU launches loop over swimmers; no blocks"}
    return {"block_dim": WARP_CUDA_BLOCK_DIM, "source": "Warp's launch default; the engine passes no block_dim"}


def _steps_per_cycle(res, headstart: float) -> float:
    return float(np.mean(res.steps / (headstart + res.cycles)))


def per_cycle(res, name: str, headstart: float) -> float | None:
    """Mean of a per-swimmer counter (rhs_evals, jac_evals) per cycle, if the engine reports it."""
    v = getattr(res, name, None)
    return None if v is None else float(np.mean(np.asarray(v, float) / (headstart + res.cycles)))


def size_row(n: int, seconds: float, cpu: float, res, headstart: float, memory: dict) -> dict:
    cyc = float(np.sum(headstart + np.asarray(res.cycles, float)))
    return {"swimmers": int(n), "seconds": float(seconds), "cpu_seconds": float(cpu),
            "per_swimmer_s": float(seconds / n), "swimmer_cycles": cyc,
            "swimmer_cycles_per_s": float(cyc / seconds) if seconds > 0 else float("inf"),
            "mean_cycles": float(np.mean(res.cycles)), "steps_per_cycle": _steps_per_cycle(res, headstart),
            "rhs_evals_per_cycle": per_cycle(res, "rhs_evals", headstart),
            "jac_evals_per_cycle": per_cycle(res, "jac_evals", headstart),
            "status": status_counts(res.status), **memory}


def side_by_side(a, b) -> dict:
    """Velocity differences and status / cycle mismatches of two runs on the same swimmers."""
    sa, sb = np.asarray(a.status), np.asarray(b.status)
    both = (sa == Status.OK) & (sb == Status.OK)
    diff = np.abs(np.asarray(a.velocity) - np.asarray(b.velocity))
    worst = int(np.argmax(np.where(both, diff, -1.0))) if both.any() else -1
    mism = np.flatnonzero(sa != sb)
    return {"swimmers": int(sa.size), "compared": int(both.sum()),
            "max_abs_velocity_diff": float(diff[worst]) if worst >= 0 else None, "worst_swimmer": worst,
            "status_mismatches": int(mism.size), "first_status_mismatches": mism[:10].tolist(),
            "cycle_mismatches": int(np.sum(np.asarray(a.cycles) != np.asarray(b.cycles)))}


def _cpu_label(threads: int) -> str:
    return f"cpu, {threads} thread" + ("s" if threads != 1 else "")


def run_device_benchmark(device: str = "auto", sizes=None, compare: int = 10_000, repeat: int = 1,
                         designs: str = "optimum", spread: float = 0.02, seed: int = 0, tol: float = 1e-6,
                         hydro_order: int = 6, headstart: float = 0.3, max_cycles: int = 20, threads: int | None = None,
                         log=log_stderr) -> dict:
    """The device benchmark (see the module docstring); ``compare = 0`` skips the side-by-side run."""
    log = log or quiet
    dev = engine.resolve_device(device)
    kind = "cuda" if dev.startswith("cuda") else "cpu"
    sizes = sorted({int(s) for s in (sizes or DEVICE_SIZES[kind])})
    if repeat < 1:
        raise ValueError(f"repeat: must be at least 1, got {repeat}")
    if compare < 0:
        raise ValueError(f"compare: must be 0 or more, got {compare}")
    threads_all = int(threads or engine.default_threads())
    opts = {"tol": tol, "hydro_order": hydro_order, "headstart": headstart, "max_cycles": max_cycles}
    field = optimum_field()
    n_max = max(sizes + [compare])
    pop = make_box_population(n_max, seed) if designs == "box" else make_population(n_max, spread, seed)
    other = {"device": "cpu", "threads": threads_all} if kind == "cuda" else {"device": "cpu", "threads": 1}
    info = machine_info(threads_all)
    if kind == "cuda":
        info.update(device_info(dev))
    report = {"benchmark": f"steady-state velocity on {dev}, sizes {sizes}",
              "config": {"device": dev, "requested_device": device, "sizes": sizes, "compare": int(compare),
                         "repeat": int(repeat), "designs": designs, "spread": float(spread), "seed": int(seed),
                         "tol": float(tol), "order": int(hydro_order), "headstart": float(headstart),
                         "max_cycles": int(max_cycles), "threads": threads_all if kind == "cpu" else None,
                         "dtype": "float64", "max_registers": engine.register_cap() if kind == "cuda" else None,
                         "max_registers_source": engine.register_cap_source() if kind == "cuda" else None,
                         "field": {"kind": "triangle", **OPTIMUM_FIELD,
                                                       "period": float(field.period)}},
              "machine": info, "block": block_size(dev)}

    log(f"warm-up on {dev}" + (" and cpu" if compare and kind == "cuda" else "")
        + " (Warp kernel compile/load; excluded from the timings)")
    start = time.perf_counter()
    steady_state(pop[:64], field, device=dev, threads=threads_all, progress=False, **opts)
    if compare and kind == "cuda":
        steady_state(pop[:64], field, progress=False, **other, **opts)
    report["warmup_s"] = float(time.perf_counter() - start)

    rows, kept = [], None
    for m in sizes:
        log(f"{m} swimmers on {dev}" + (f", best of {repeat}" if repeat > 1 else ""))
        with MemoryProbe(dev) as probe:
            wall, cpu, res = timed(lambda: steady_state(pop[:m], field, device=dev, threads=threads_all,
                                                         progress=False, **opts), repeat)
        rows.append(size_row(m, wall, cpu, res, headstart, probe.result(m)))
        log(f"  {wall:.3f} s, {1e6 * wall / m:.3f} us per swimmer")
        if m == compare:
            kept = (wall, res)  # the side-by-side run reuses this one
        del res
    report["sizes"] = rows

    if compare:
        what = _cpu_label(other["threads"])
        label = dev if kind == "cuda" else _cpu_label(threads_all)
        log(f"side by side: the first {compare} swimmers on {what}")
        if kept is None:
            wall, _, res = timed(lambda: steady_state(pop[:compare], field, device=dev, threads=threads_all,
                                                       progress=False, **opts), 1)
        else:
            wall, res = kept
        wall_o, _, res_o = timed(lambda: steady_state(pop[:compare], field, progress=False, **other, **opts), 1)
        sbs = side_by_side(res, res_o)
        sbs.update(device=dev, label=label, other=what, per_swimmer_s=float(wall / compare),
                   other_per_swimmer_s=float(wall_o / compare), ratio=float(wall_o / wall))
        report["side_by_side"] = sbs
    report["machine"]["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    return report

