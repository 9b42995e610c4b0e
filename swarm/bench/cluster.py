"""Local threads against a Dask LocalCluster on the same machine, in one process.

    python -m swarm.bench.cluster [--swimmers 100000] [--workers 2] [--chunk 2000] [--repeat 2]

1. A seeded heterogeneous population (swarm.bench.runner.make_population: l1, l2, c1, c2
   of the triangle optimum each times 1 + U(-spread, spread)) under the optimum's field.
2. A LocalCluster of `workers` single-threaded worker processes is started (timed on its
   own) and both ways are warmed up (kernels loaded in this process and in every worker).
3. The steady state of all swimmers on `workers` local threads and on the cluster,
   interleaved run by run in the order local, cluster, cluster, local, ... (a drift in the
   load of a shared machine hits both alike); the totals over `repeat` rounds are compared,
   and the results must be bit-identical. CPU seconds (this process and every worker) are
   counted too: their ratio shows the cost of the cluster path apart from the share of
   the cores a loaded machine gives each run.
4. Per-task overhead: `tasks` one-swimmer chunks sent one at a time (submit, wait for the
   result) against the same chunks run inline here: overhead = (wall_cluster -
   wall_inline) / tasks, the latency a task adds (pickling, scheduling, two localhost
   hops); with many tasks in flight most of it overlaps with work.

Prints one JSON object (stdout); progress on stderr.

    python -m swarm.bench.cluster --phase-check out/phase-diagram.csv [--every 64]

checks a phase diagram table (e.g. of a distributed 512 x 512 run) against a local run of
every `every`-th grid point (row-major): displacement, velocity, status, regime and the
event fields must be identical."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from ..cluster.spec import DEFAULT_CHUNK


def _say(msg):
    print(f"cluster bench: {msg}", file=sys.stderr, flush=True)


def run(swimmers: int = 100_000, workers: int = 2, chunk: int = DEFAULT_CHUNK, repeat: int = 2, spread: float = 0.3,
        tasks: int = 400, seed: int = 0) -> dict:
    import swarm
    from .runner import make_population, optimum_field

    from ..cluster.executor import executor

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
        best = {"local": 0.0, "cluster": 0.0}
        cpu = {"local": 0.0, "cluster": 0.0}

        def cpu_now():  # CPU seconds of this process (threads, client, scheduler) and of the workers
            return time.process_time() + sum(ex.client.run(time.process_time).values())

        res = {}
        ways = [("local", {"threads": workers}), ("cluster", {"executor": ex})]
        for k in range(repeat):  # local, cluster, cluster, local, ...: a drift in load hits both alike
            for name, kw in (ways if k % 2 == 0 else ways[::-1]):
                u0, c0 = cpu_now(), time.perf_counter()
                res[name] = swarm.steady_state(pop, field, progress=False, **kw)
                wall = time.perf_counter() - c0
                best[name] += wall / repeat
                cpu[name] += (cpu_now() - u0) / repeat
                _say(f"run {k + 1}/{repeat}: {name} {wall:.2f} s, load {os.getloadavg()[0]:.1f}")
        identical = all(np.array_equal(getattr(res["local"], a), getattr(res["cluster"], a))
                        for a in ("velocity", "displacement", "cycles", "status", "final_t", "final_x", "steps"))
        # per-task overhead: one-swimmer chunks (made by the engine itself), inline here against
        # through the cluster one at a time
        from swarm.engine import run_chunk

        class Inline:  # runs the engine's chunks here and keeps them
            chunk_size = 1

            def map(self, fn, chunks):
                self.chunks = list(chunks)
                return [fn(c) for c in self.chunks]

        inline_ex = Inline()
        c0 = time.perf_counter()
        swarm.steady_state(pop[:tasks], field, progress=False, executor=inline_ex)
        inline = time.perf_counter() - c0
        c0 = time.perf_counter()
        for c in inline_ex.chunks:
            ex.client.submit(run_chunk, c, pure=False).result()
        through = time.perf_counter() - c0
        overhead = (through - inline) / tasks
    finally:
        ex.close()
    n_chunks = -(-swimmers // ex.chunk_size(swimmers))
    return {"swimmers": swimmers, "workers": workers, "chunk": ex.chunk_size(swimmers), "chunks": n_chunks,
            "spread": spread, "local_threads_s": best["local"], "cluster_s": best["cluster"], "repeat": repeat,
            "local_cpu_s": cpu["local"], "cluster_cpu_s": cpu["cluster"],
            "cpu_ratio": cpu["local"] / cpu["cluster"], "load_average": list(os.getloadavg()),
            "speed_ratio": best["local"] / best["cluster"], "identical": bool(identical),
            "per_swimmer_ms_one_core": 1e3 * best["local"] * workers / swimmers,
            "cluster_startup_s": startup, "kernel_load_s": warm,
            "overhead_per_task_ms": 1e3 * overhead, "overhead_tasks": tasks,
            "mean_cycles": float(np.mean(res["local"].cycles)),
            "status": res["local"].status_counts()}


def phase_check(csv_path, every: int = 64, samples: int = 2001) -> dict:
    """Rerun every `every`-th point of a phase-diagram table here (local threads, default
    settings and the quasi-static field, as `swarm analyze phase-diagram` without a
    scenario) and compare."""
    import csv

    from swarm.analysis.loops import cycle_events, iter_cycles, quasi_static_field
    from swarm.analysis.phase import EVENT_KEYS, REGIMES, classify
    from swarm.population import Population
    from swarm.status import status_labels

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    pick = rows[::every]
    pop = Population(*[np.array([float(r[k]) for r in pick]) for k in ("l1", "l2", "c1", "c2", "lmax1", "lmax2")])
    _say(f"{len(pick)} of {len(rows)} grid points, locally")
    t0 = time.perf_counter()
    ss, parts = iter_cycles(pop, quasi_static_field(), samples, progress=False)
    status, ev = np.array(ss.status), {}
    for sl, cyc in parts:
        status[sl] = cyc.status
        for k, v in cycle_events(cyc).items():
            ev.setdefault(k, np.full(pop.size, np.nan))[sl] = v
    regime = classify(ev, pop.lmax1, pop.lmax2)
    labels = status_labels(status)
    mismatch = {}
    for name, got, want in (("displacement", ss.displacement, [float(r["displacement"]) for r in pick]),
                            ("velocity", ss.velocity, [float(r["velocity"]) for r in pick]),
                            *((k, ev[k], [float(r[k]) for r in pick]) for k in EVENT_KEYS)):
        same = np.array_equal(np.asarray(got), np.asarray(want), equal_nan=True)
        if not same:
            mismatch[name] = int(np.sum(~((np.asarray(got) == want) | (np.isnan(got) & np.isnan(want)))))
    for name, got, want in (("status", labels, [r["status"] for r in pick]),
                            ("regime", [REGIMES[k] for k in regime], [r["regime"] for r in pick])):
        bad = sum(a != b for a, b in zip(got, want))
        if bad:
            mismatch[name] = bad
    return {"table": str(csv_path), "points": len(rows), "checked": len(pick), "every": every,
            "local_s": time.perf_counter() - t0, "identical": not mismatch, "mismatches": mismatch}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m swarm.bench.cluster", description=__doc__.split("\n\n")[0])
    p.add_argument("--swimmers", type=int, default=100_000)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--chunk", type=int, default=DEFAULT_CHUNK)
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--spread", type=float, default=0.3)
    p.add_argument("--tasks", type=int, default=400)
    p.add_argument("--phase-check", metavar="CSV", help="check a phase-diagram table against local runs instead")
    p.add_argument("--every", type=int, default=64, help="with --phase-check: every N-th grid point")
    a = p.parse_args(argv)
    if a.phase_check:
        out = phase_check(a.phase_check, a.every)
    else:
        out = run(a.swimmers, a.workers, a.chunk, a.repeat, a.spread, a.tasks)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
