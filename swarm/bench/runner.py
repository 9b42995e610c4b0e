"""The speed benchmark of the engine against scipy's LSODA: one run, one machine.

1. A seeded population of heterogeneous designs around the triangle optimum
   (l1 = 13.2, l2 = 17.0, c1 = 8.1, c2 = 9.8, each multiplied by 1 + U(-spread, spread))
   under the optimum's clipped triangle field.
2. Warm-up: the engine is run once on a few swimmers, on one core and on all, so that
   Warp's kernel compilation (or the load from its kernel cache) is done before any
   timing; the LSODA baseline is run once on one swimmer for the same reason (imports,
   first-call overheads). The warm-up time is reported and excluded.
3. The headline comparison: engine steady-state velocities of ``n`` swimmers on all
   cores and on one core (``threads=1``), and the LSODA baseline (swarm.bench.baseline)
   on the first ``subset`` of the same swimmers; the three are interleaved run by run
   (a burst of load on a shared machine hits them alike), each the best of ``repeat``.
4. Scaling: the engine on all cores for every other size in ``sizes``, best of ``repeat``.
5. Per-swimmer times, their ratio (the speedup), swimmer-cycles per second (cycles =
   headstart + cycles integrated after it), the largest velocity difference between the
   engine and LSODA on the subset, and, for scale, both errors against a tight reference
   (the engine at ``tol * 1e-4``).
6. At equal accuracy: before the timings, the engine's largest velocity error on the
   subset against the tight reference is measured, and LSODA's at tol times each of
   EQUAL_ACCURACY_FACTORS in turn (the periodicity test stays at tol); the first, loosest,
   at which LSODA is at least as accurate as the engine (all swimmers ok) is timed on the
   subset in the interleaved runs of 3, so the engine and LSODA are compared at the same
   measured accuracy as well as at the same tolerance setting.

`run_benchmark` returns the whole report as a plain dict (JSON-ready); `format_report`
renders it as the table that `swarm bench` prints.
"""

from __future__ import annotations

import os
import platform
import sys
import time

import numpy as np

from .. import engine
from ..fields import Triangle
from ..population import Population
from ..engine import steady_state
from ..status import Status, status_counts
from . import baseline

#: the clipped-triangle optimum of the paper (SPEC section 9)
OPTIMUM = {"l1": 13.2, "l2": 17.0, "c1": 8.1, "c2": 9.8}
OPTIMUM_FIELD = {"hi": 1.02, "lo": 0.55, "dbdt": 0.59, "phi0": 0.3}
DEFAULT_SIZES = (100, 1000, 10000)
AGREEMENT_TOL = 1e-4  # engine and LSODA agree when their velocities differ by less (exit code 1 otherwise)
#: the paper's design box: l1, l2 in [5, 50], c1, c2 in [1, 20], lmax = l - 4
BOX = {"l1": (5.0, 50.0), "l2": (5.0, 50.0), "c1": (1.0, 20.0), "c2": (1.0, 20.0)}
REFERENCE_FACTOR = 1e-4  # the tight reference runs at tol * REFERENCE_FACTOR
#: LSODA tolerances tried for the comparison at equal accuracy: tol times these factors
EQUAL_ACCURACY_FACTORS = (1.0, 0.5, 0.2, 0.1, 0.05, 0.02, 0.01)


def make_population(n: int, spread: float = 0.02, seed: int = 0) -> Population:
    """``n`` designs around the triangle optimum: each of l1, l2, c1, c2 times 1 + U(-spread, spread).

    Seeded, and prefix-stable: the first m swimmers of make_population(n) are the same for
    every n >= m, so the sizes of the scaling table and the LSODA subset are nested."""
    if n < 1:
        raise ValueError(f"n: need at least one swimmer, got {n}")
    if not 0 <= spread < 0.5:
        raise ValueError(f"spread: must be in [0, 0.5), got {spread}")
    rng = np.random.default_rng(seed)
    factors = 1.0 + spread * rng.uniform(-1.0, 1.0, size=(n, len(OPTIMUM)))
    return Population(**{k: v * factors[:, j] for j, (k, v) in enumerate(OPTIMUM.items())})


def make_box_population(n: int, seed: int = 0) -> Population:
    """``n`` designs drawn uniformly from the paper's box (BOX), lmax = l - 4; seeded and prefix-stable.

    Far more heterogeneous than `make_population`: some swimmers need many cycles, some
    end "not periodic" at the default max_cycles."""
    if n < 1:
        raise ValueError(f"n: need at least one swimmer, got {n}")
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 1.0, size=(n, len(BOX)))
    return Population(**{k: lo + (hi - lo) * u[:, j] for j, (k, (lo, hi)) in enumerate(BOX.items())})


def optimum_field() -> Triangle:
    """The triangle field of the optimum: hi 1.02, lo 0.55, dbdt 0.59, phi0 0.3 (clip 1)."""
    return Triangle(**OPTIMUM_FIELD)


def log_stderr(msg: str):
    print(f"bench: {msg}", file=sys.stderr, flush=True)


def quiet(msg: str):
    pass


def timed(fn, repeat):
    """Best of ``repeat`` calls of ``fn()``: (wall seconds, process CPU seconds of that call, last result).

    CPU time is summed over the process's threads, so cpu / wall shows how many cores a
    run really got: on a loaded machine it drops below the thread count."""
    best, cpu, res = np.inf, np.nan, None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        res = fn()
        wall, used = time.perf_counter() - w0, time.process_time() - c0
        if wall < best:
            best, cpu = wall, used
    return best, cpu, res


def _engine_run(pop, field, threads, repeat, opts):
    """Best of ``repeat`` engine steady-state runs: (wall, cpu, result)."""
    return timed(lambda: steady_state(pop, field, threads=threads, progress=False, **opts), repeat)


def _row(n, threads, seconds, cycles, headstart, statuses, cpu=float("nan")) -> dict:
    """One line of the tables: per-swimmer time, swimmer-cycles per second, cores used."""
    swimmer_cycles = float(np.sum(headstart + np.asarray(cycles, dtype=float)))
    return {"swimmers": int(n), "threads": int(threads), "seconds": float(seconds), "cpu_seconds": float(cpu),
            "cores_used": float(cpu / seconds) if seconds > 0 else float("nan"),
            "per_swimmer_s": float(seconds / n), "swimmer_cycles": swimmer_cycles,
            "swimmer_cycles_per_s": float(swimmer_cycles / seconds) if seconds > 0 else float("inf"),
            "mean_cycles": float(np.mean(cycles)), "status": statuses}


def _engine_row(n, threads, seconds, cpu, res, headstart) -> dict:
    row = _row(n, threads, seconds, res.cycles, headstart, status_counts(res.status), cpu)
    row["mean_steps"] = float(np.mean(res.steps))
    return row


def _agreement(e_vel, e_status, b, ref) -> dict:
    """Velocity differences engine - LSODA on the subset, and both against the reference."""
    e_ok = np.asarray(e_status) == Status.OK
    b_ok = np.array([s == "ok" for s in b.status])
    both = e_ok & b_ok
    diff = np.abs(e_vel - b.velocity)
    worst = int(np.argmax(np.where(both, diff, -1.0))) if both.any() else -1
    max_diff = float(diff[worst]) if worst >= 0 else float("nan")
    mismatches = int(np.sum(e_ok != b_ok))
    out = {"swimmers": int(diff.size), "compared": int(both.sum()), "status_mismatches": mismatches,
           "max_abs_velocity_diff": max_diff, "worst_swimmer": worst,
           "mean_abs_velocity_diff": float(np.mean(diff[both])) if both.any() else float("nan"),
           "agreement_tol": AGREEMENT_TOL,
           "reference_tol_factor": REFERENCE_FACTOR,
           "engine_max_error": _max_error(e_vel, both, ref), "lsoda_max_error": _max_error(b.velocity, both, ref)}
    out["ok"] = bool(both.any() and mismatches == 0 and max_diff < AGREEMENT_TOL)
    return out


def machine_info(threads_all: int) -> dict:
    """Cores, load, versions: what a reader needs to judge the timings."""
    from ..versions import versions

    return {"cores": int(engine.default_threads()), "threads_all": int(threads_all),
            "cpu": platform.processor() or platform.machine(), "platform": platform.platform(),
            "python": platform.python_version(), "versions": versions(), "loadavg_before": [round(x, 2) for x in os.getloadavg()]}


def run_benchmark(n: int = 1000, subset: int = 50, sizes=DEFAULT_SIZES, threads: int | None = None,
                  repeat: int = 3, spread: float = 0.02, seed: int = 0, tol: float = 1e-6, hydro_order: int = 6,
                  headstart: float = 0.3, max_cycles: int = 20, log=log_stderr) -> dict:
    """Run the whole benchmark and return its report (see the module docstring).

    ``n``: swimmers of the headline engine run (and of the one-core run); ``subset``: how
    many of them the LSODA baseline integrates; ``sizes``: the scaling table; ``threads``:
    the all-cores thread count (default every core); ``log``: progress sink (stderr)."""
    sizes = sorted({int(s) for s in sizes} | {int(n)})
    if subset < 1 or subset > n:
        raise ValueError(f"subset: must be between 1 and n = {n}, got {subset}")
    if repeat < 1:
        raise ValueError(f"repeat: must be at least 1, got {repeat}")
    threads_all = int(threads or engine.default_threads())
    log = log or quiet
    opts = {"tol": tol, "hydro_order": hydro_order, "headstart": headstart, "max_cycles": max_cycles}
    field = optimum_field()
    pop = make_population(max(sizes), spread, seed)
    report = {"benchmark": "steady-state velocity, engine vs scipy LSODA",
              "config": {"n": int(n), "subset": int(subset), "sizes": sizes, "repeat": int(repeat),
                         "spread": float(spread), "seed": int(seed), "tol": float(tol), "order": int(hydro_order),
                         "headstart": float(headstart), "max_cycles": int(max_cycles),
                         "field": {"kind": "triangle", **OPTIMUM_FIELD, "period": float(field.period)},
                         "design_center": OPTIMUM, "lsoda_rtol": float(baseline.RTOL_MIN), "engine_rtol": 0.0},
              "machine": machine_info(threads_all)}

    log(f"warm-up (Warp kernel compile/load, first LSODA call; excluded from the timings), "
        f"{threads_all} thread(s) available")
    start = time.perf_counter()
    for th in sorted({1, threads_all}):
        steady_state(pop[:2 * th], field, threads=th, progress=False, **opts)
    baseline.steady_state(pop[:1], field, **opts)
    report["warmup_s"] = float(time.perf_counter() - start)

    # the tolerance at which the engine is as accurate as LSODA, measured on the subset
    sub = pop[:subset]
    log(f"accuracy: tight reference (engine at tol {tol * REFERENCE_FACTOR:g}), the engine, and LSODA at "
        f"tighter tolerances on the {subset} swimmers")
    ref = steady_state(sub, field, threads=threads_all, progress=False,
                       **{**opts, "tol": tol * REFERENCE_FACTOR, "max_cycles": max(max_cycles, 50)})
    report["equal_accuracy"] = equal = _equal_accuracy(sub, field, ref, threads_all, opts)

    # the headline comparison, interleaved run by run so that a burst of load on a shared
    # machine hits the engine (all cores, one core) and LSODA alike; best of `repeat` each
    best = {"all": (np.inf, np.nan, None), "one": (np.inf, np.nan, None), "lsoda": (np.inf, np.nan, None)}
    runs = {"all": lambda: steady_state(pop[:n], field, threads=threads_all, progress=False, **opts),
            "one": lambda: steady_state(pop[:n], field, threads=1, progress=False, **opts),
            "lsoda": lambda: baseline.steady_state(sub, field, **opts),
            "equal": lambda: baseline.steady_state(sub, field, **{**opts, "tol": equal["lsoda_tol"]}, cycle_tol=tol)}
    what = {"all": f"engine, {n} swimmers, {threads_all} thread(s)", "one": f"engine, {n} swimmers, 1 thread",
            "lsoda": f"LSODA baseline, {subset} swimmers in a Python loop",
            "equal": f"LSODA at tol {equal['lsoda_tol']:g} (as accurate as the engine), {subset} swimmers"}
    best["equal"] = (np.inf, np.nan, None)
    for rep in range(repeat):
        for key, fn in runs.items():
            log(f"{what[key]}, run {rep + 1} of {repeat}")
            wall, cpu, res = timed(fn, 1)
            log(f"  {wall:.3f} s, {1e3 * wall / (subset if key in ('lsoda', 'equal') else n):.4f} ms per swimmer")
            if wall < best[key][0]:
                best[key] = (wall, cpu, res)
    (secs, cpu, main_res), (secs1, cpu1, res1), (b_best, b_cpu, b) = best["all"], best["one"], best["lsoda"]
    report["engine"] = _engine_row(n, threads_all, secs, cpu, main_res, headstart)
    report["engine_one_core"] = _engine_row(n, 1, secs1, cpu1, res1, headstart)
    report["parallel_speedup"] = float(secs1 / secs)
    row = _row(subset, 1, b_best, b.cycles, headstart, label_counts(b.status), b_cpu)
    row.update(mean_nfev=float(np.mean(b.nfev)), swimmer_s_min=float(np.min(b.seconds)),
               swimmer_s_median=float(np.median(b.seconds)), swimmer_s_max=float(np.max(b.seconds)))
    report["lsoda"] = row
    we, ce, be = best["equal"]
    equal["lsoda"] = _row(subset, 1, we, be.cycles, headstart, label_counts(be.status), ce)
    equal["speedup_per_swimmer"] = float(equal["lsoda"]["per_swimmer_s"] / report["engine"]["per_swimmer_s"])

    scaling = []
    for m in sizes:
        if m == n:
            scaling.append(report["engine"])
            continue
        log(f"engine, {m} swimmers, {threads_all} thread(s), best of {repeat}")
        wall, cpu, res = _engine_run(pop[:m], field, threads_all, repeat, opts)
        scaling.append(_engine_row(m, threads_all, wall, cpu, res, headstart))
        log(f"  {wall:.3f} s, {1e3 * wall / m:.4f} ms per swimmer")
    report["scaling"] = scaling

    e_vel, e_status, e_cycles = main_res.velocity[:subset], main_res.status[:subset], main_res.cycles[:subset]
    agree = _agreement(e_vel, e_status, b, ref)
    agree["same_cycles"] = int(np.sum(e_cycles == b.cycles))
    report["agreement"] = agree

    eng, one, ls = report["engine"], report["engine_one_core"], report["lsoda"]
    report["speedup"] = {
        "per_swimmer": float(ls["per_swimmer_s"] / eng["per_swimmer_s"]),
        "per_swimmer_one_core": float(ls["per_swimmer_s"] / one["per_swimmer_s"]),
        "swimmer_cycles_per_s": float(eng["swimmer_cycles_per_s"] / ls["swimmer_cycles_per_s"])}
    report["machine"]["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    return report


def _max_error(velocity, ok, ref) -> float:
    both = np.asarray(ok) & (ref.status == Status.OK)
    return float(np.max(np.abs(np.asarray(velocity) - ref.velocity)[both], initial=0.0))


def _equal_accuracy(sub, field, ref, threads, opts) -> dict:
    """The loosest LSODA tolerance (tol times EQUAL_ACCURACY_FACTORS, in order, cycle test
    unchanged) whose largest velocity error on `sub` is at most the engine's at tol, every
    swimmer ok; both errors against `ref`."""
    e = steady_state(sub, field, threads=threads, progress=False, **opts)
    engine_error = _max_error(e.velocity, e.status == Status.OK, ref)
    tried, chosen = [], None
    for factor in EQUAL_ACCURACY_FACTORS:
        tol = opts["tol"] * factor
        b = baseline.steady_state(sub, field, **{**opts, "tol": tol}, cycle_tol=opts["tol"])
        ok = [s == "ok" for s in b.status]
        err = _max_error(b.velocity, ok, ref)
        tried.append({"tol": float(tol), "max_error": err, "all_ok": bool(all(ok))})
        if all(ok) and err <= engine_error:
            chosen = tried[-1]
            break
    reached = chosen is not None
    chosen = chosen or tried[-1]  # LSODA never got as accurate: compare at the tightest tried
    return {"lsoda_tol": chosen["tol"], "lsoda_max_error": chosen["max_error"], "engine_max_error": engine_error,
            "reached": reached, "tried": tried}


def label_counts(labels) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in labels:
        out[s] = out.get(s, 0) + 1
    return out
