"""Local threads against a Dask LocalCluster on the same machine, in one process.

    python -m swarm.cluster.bench [--swimmers 100000] [--workers 2] [--chunk 2000] [--repeat 2]

1. A seeded heterogeneous population (swarm.bench.runner.make_population: l1, l2, c1, c2
   of the triangle optimum each times 1 + U(-spread, spread)) under the optimum's field.
2. A LocalCluster of `workers` single-threaded worker processes is started (timed on its
   own) and both ways are warmed up (kernels loaded in this process and in every worker).
3. The steady state of all swimmers on `workers` local threads and on the cluster,
   interleaved run by run (a burst of load on a shared machine hits both), best of
   `repeat`; the results must be bit-identical.
4. Per-task overhead: `tasks` one-swimmer chunks sent one at a time (submit, wait for the
   result) against the same chunks run inline here: overhead = (wall_cluster -
   wall_inline) / tasks, the latency a task adds (pickling, scheduling, two localhost
   hops); with many tasks in flight most of it overlaps with work.

Prints one JSON object (stdout); progress on stderr."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def _say(msg):
    print(f"cluster bench: {msg}", file=sys.stderr, flush=True)


def run(swimmers: int = 100_000, workers: int = 2, chunk: int = 2000, repeat: int = 2, spread: float = 0.3,
        tasks: int = 400, seed: int = 0) -> dict:
    import swarm
    from swarm.bench.runner import make_population, optimum_field
    from swarm.engine import make_chunks, run_chunk, resolve_device
    from swarm.solve import Settings

    from .executor import executor

    pop, field = make_population(swimmers, spread=spread, seed=seed), optimum_field()
    t0 = time.perf_counter()
    ex = executor(f"local:{workers}", chunk=chunk)
    startup = time.perf_counter() - t0
    try:
        swarm.steady_state(pop[:4 * workers], field, threads=workers, progress=False)
        t0 = time.perf_counter()
        swarm.steady_state(pop[:4 * workers], field, executor=ex, progress=False)
        warm = time.perf_counter() - t0
        _say(f"{workers} workers started in {startup:.1f} s, kernels loaded in {warm:.1f} s")
        best = {"local": np.inf, "cluster": np.inf}
        res = {}
        for k in range(repeat):
            for name, kw in (("local", {"threads": workers}), ("cluster", {"executor": ex})):
                c0 = time.perf_counter()
                res[name] = swarm.steady_state(pop, field, progress=False, **kw)
                wall = time.perf_counter() - c0
                best[name] = min(best[name], wall)
                _say(f"run {k + 1}/{repeat}: {name} {wall:.2f} s")
        identical = all(np.array_equal(getattr(res["local"], a), getattr(res["cluster"], a))
                        for a in ("velocity", "displacement", "cycles", "status", "final_t", "final_x", "steps"))
        # per-task overhead: one-swimmer chunks, inline here against through the cluster
        sub = pop[:tasks]
        s = Settings()
        params = {"headstart": float(s.headstart), "max_cycles": int(s.max_cycles), "cycle_tol": float(s.periodic_tol),
                  "dt0": float(min(s.controller.dt0, field.period / 10))}
        chunks = make_chunks("steady", sub, [field], s, resolve_device("cpu"), params,
                             {"field_index": np.zeros(tasks, np.int32)}, [(i, i + 1) for i in range(tasks)])
        c0 = time.perf_counter()
        for c in chunks:
            run_chunk(c)
        inline = time.perf_counter() - c0
        c0 = time.perf_counter()
        for c in chunks:
            ex.client.submit(run_chunk, c, pure=False).result()
        through = time.perf_counter() - c0
        overhead = (through - inline) / tasks
    finally:
        ex.close()
    n_chunks = -(-swimmers // ex.chunk_size(swimmers))
    return {"swimmers": swimmers, "workers": workers, "chunk": ex.chunk_size(swimmers), "chunks": n_chunks,
            "spread": spread, "local_threads_s": best["local"], "cluster_s": best["cluster"],
            "speed_ratio": best["local"] / best["cluster"], "identical": bool(identical),
            "per_swimmer_ms_one_core": 1e3 * best["local"] * workers / swimmers,
            "cluster_startup_s": startup, "kernel_load_s": warm,
            "overhead_per_task_ms": 1e3 * overhead, "overhead_tasks": tasks,
            "mean_cycles": float(np.mean(res["local"].cycles)),
            "status": res["local"].status_counts()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarm.cluster.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--swimmers", type=int, default=100_000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--chunk", type=int, default=2000)
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--spread", type=float, default=0.3)
    p.add_argument("--tasks", type=int, default=400)
    a = p.parse_args(argv)
    out = run(a.swimmers, a.workers, a.chunk, a.repeat, a.spread, a.tasks)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
