"""Engine speed: the accelerated steady state and the integration methods, measured.

    python -m swarm.bench.engine_speed acceleration   # the 4,000-design paper box
    python -m swarm.bench.engine_speed methods        # every method at equal accuracy
    python -m swarm.bench.engine_speed compare        # previous default vs the new one
    python -m swarm.bench.engine_speed lsoda          # core for core against LSODA
    python -m swarm.bench.engine_speed all --json out.json

Designs: l1, l2 ~ U(5, 50), c1, c2 ~ U(1, 20), lmax = l - 4 (seed 0), under the cosine field
hmin 0, hmax 1, dbdt 0.59 (P = 5.32 tau). Times are wall-clock seconds of steady_state on all
cores, best of --repeat, runs of one table interleaved (a burst of load on the shared machine
hits them alike); Warp compilation is done in a warm-up. Progress on stderr, tables on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import swarm

FIELD = dict(hmin=0.0, hmax=1.0, dbdt=0.59)
METHODS = ("kvaerno5", "kvaerno3", "rodas4", "rodas5p")
TOLS = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8)


def paper_box(n: int, seed: int = 0) -> swarm.Population:
    rng = np.random.default_rng(seed)
    l1, l2 = rng.uniform(5, 50, n), rng.uniform(5, 50, n)
    c1, c2 = rng.uniform(1, 20, n), rng.uniform(1, 20, n)
    return swarm.Population(l1, l2, c1, c2)


def log(msg: str):
    print(msg, file=sys.stderr, flush=True)


CPU = {}  # best process CPU time of each named run of the last `timed` call (less sensitive to load)


def timed(runs: dict, repeat: int) -> tuple[dict, dict]:
    """Best wall time and last result of each named run, interleaved repeat by repeat."""
    best, out = {k: np.inf for k in runs}, {}
    CPU.clear()
    for _ in range(repeat):
        for k, fn in runs.items():
            t, c = time.perf_counter(), time.process_time()
            out[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t)
            CPU[k] = min(CPU.get(k, np.inf), time.process_time() - c)
    return best, out


def compare(n: int, repeat: int) -> dict:
    """Head to head on n paper-box designs: the previous default, Kvaerno5 with acceleration,
    and Rodas5P (the default) at tol 1e-6 and at the accuracy of Kvaerno5 at tol 1e-6."""
    pop, field = paper_box(n), swarm.fields.Cosine(**FIELD)
    ref = swarm.steady_state(pop, field, method="kvaerno5", tol=1e-10, cycle_tol=1e-9, max_cycles=5000,
                             accelerate=False)
    runs = {"kvaerno5, plain, max_cycles 20 (previous default)":
            lambda: swarm.steady_state(pop, field, method="kvaerno5", accelerate=False, max_cycles=20),
            "kvaerno5, accelerated": lambda: swarm.steady_state(pop, field, method="kvaerno5"),
            "rodas5p, accelerated (default)": lambda: swarm.steady_state(pop, field),
            "rodas5p, accelerated, tol 3e-7": lambda: swarm.steady_state(pop, field, tol=3e-7, cycle_tol=1e-6)}
    t, r = timed(runs, repeat)
    rows = []
    for k, res in r.items():
        ok = res.ok & ref.ok
        err = np.abs(res.velocity - ref.velocity)[ok]
        rows.append({"run": k, "wall_ms": 1e3 * t[k] / n, "cpu_ms": 1e3 * CPU[k] / n, "statuses": res.status_counts(),
                     "max_err": float(err.max()), "p99_err": float(np.quantile(err, 0.99))})
    return {"n": n, "rows": rows}


def lsoda(n: int, repeat: int, subset: int = 20) -> dict:
    """Core for core against the LSODA baseline of `swarm bench` (its swimmers and field): CPU
    time per swimmer of the engine on one thread (default settings and the previous default)
    and of LSODA on the first `subset` swimmers, same tol 1e-6, order 6, headstart 0.3."""
    from swarm.bench import baseline
    from swarm.bench.runner import make_population, optimum_field

    pop, field = make_population(n), optimum_field()
    opts = dict(tol=1e-6, hydro_order=6, headstart=0.3, max_cycles=20)
    sub = pop[:subset]
    baseline.steady_state(sub, field, **opts)  # warm-up
    runs = {"engine (default)": lambda: swarm.steady_state(pop, field, threads=1, **opts),
            "engine (previous default)": lambda: swarm.steady_state(pop, field, threads=1, method="kvaerno5",
                                                                    accelerate=False, **opts),
            "lsoda": lambda: baseline.steady_state(sub, field, **opts)}
    t, r = timed(runs, repeat)
    per = {k: CPU[k] / (subset if k == "lsoda" else n) for k in runs}
    return {"n": n, "subset": subset, "cpu_ms": {k: 1e3 * v for k, v in per.items()},
            "ratio": {k: per["lsoda"] / per[k] for k in runs if k != "lsoda"}}


def print_lsoda(x: dict):
    print(f"\nCore for core against LSODA (swarm bench swimmers; engine on one thread, {x['n']} swimmers; "
          f"LSODA on {x['subset']}): CPU ms per swimmer")
    for k, v in x["cpu_ms"].items():
        extra = f"  ({x['ratio'][k]:.0f}x LSODA)" if k in x["ratio"] else ""
        print(f"  {k:28s} {v:8.3f}{extra}")


def print_compare(c: dict):
    print(f"\nHead to head on {c['n']} paper-box designs (error against kvaerno5 at tol 1e-10)")
    print("| run | wall ms/swimmer | CPU ms/swimmer | statuses | max error | 99 % error |")
    print("|---|---:|---:|---|---:|---:|")
    base = c["rows"][0]
    for r in c["rows"]:
        print(f"| {r['run']} | {r['wall_ms']:.3f} ({base['wall_ms'] / r['wall_ms']:.2f}x) | {r['cpu_ms']:.3f} "
              f"({base['cpu_ms'] / r['cpu_ms']:.2f}x) | {r['statuses']} | {r['max_err']:.1e} | {r['p99_err']:.1e} |")


def acceleration(n: int, repeat: int) -> dict:
    pop, field = paper_box(n), swarm.fields.Cosine(**FIELD)
    swarm.steady_state(paper_box(4), field)  # warm-up (compilation)
    log(f"reference: plain iteration, tol 1e-9, cycle_tol 1e-8, {n} designs ...")
    ref = swarm.steady_state(pop, field, tol=1e-9, cycle_tol=1e-8, max_cycles=5000, accelerate=False)
    default = swarm.Settings()
    plain20 = swarm.steady_state(pop, field, accelerate=False, max_cycles=20)
    mc = raised_cycles(pop, field)  # plain iteration with the cycle limit raised until every swimmer is periodic
    previous = swarm.Settings(method="kvaerno5", accelerate=False, max_cycles=20)  # the default before
    mc_previous = raised_cycles(pop, field, method="kvaerno5")
    log(f"plain iteration needs max_cycles = {mc} (rodas5p), {mc_previous} (kvaerno5); timing ...")
    t, r = timed({"accelerated": lambda: swarm.steady_state(pop, field),
                  "plain": lambda: swarm.steady_state(pop, field, accelerate=False, max_cycles=mc),
                  "previous": lambda: swarm.steady_state(pop, field, previous),
                  "previous_raised": lambda: swarm.steady_state(pop, field, previous.with_(max_cycles=mc_previous))},
                 repeat)
    rows = {}
    for name, res in (("accelerated", r["accelerated"]), ("plain", r["plain"]), ("plain20", plain20),
                      ("previous", r["previous"]), ("previous_raised", r["previous_raised"])):
        ok = res.ok & ref.ok
        err = np.abs(res.velocity - ref.velocity)[ok]
        rows[name] = {"statuses": res.status_counts(), "cycles_mean": float(res.cycles.mean()),
                      "cycles_max": int(res.cycles.max()), "max_err": float(err.max()),
                      "n_err_above_1e-5": int((err > 1e-5).sum()), "seconds": t.get(name),
                      "accelerated": int(getattr(res, "accelerated", np.zeros(1)).sum()),
                      "refined": int((getattr(res, "refined", np.zeros(1)) > 0).sum()),
                      "cpu_seconds": CPU.get(name)}
    return {"n": n, "method": default.method.name, "tol": default.atol, "max_cycles_default": default.max_cycles,
            "bound": {k: cycle_bound(r["plain"], k, default.headstart) for k in (1, 2, 3)},
            "plain_max_cycles": mc, "previous_max_cycles": mc_previous, "reference_statuses": ref.status_counts(),
            "rows": rows, "speedup": t["plain"] / t["accelerated"], "speedup_vs_previous": t["previous"] / t["accelerated"],
            "speedup_vs_previous_raised": t["previous_raised"] / t["accelerated"],
            "cpu_speedup": CPU["plain"] / CPU["accelerated"], "cpu_speedup_vs_previous": CPU["previous"] / CPU["accelerated"],
            "cpu_speedup_vs_previous_raised": CPU["previous_raised"] / CPU["accelerated"]}


def cycle_bound(plain, k: int, headstart: float) -> float:
    """The largest step-count gain over `plain` any acceleration of the same method could
    have if every swimmer that plain iteration needs more than k cycles for took k (at its own
    steps per cycle), the others unchanged: the swimmers periodic within a few cycles bound it."""
    steps, cycles = plain.steps.astype(float), plain.cycles
    slow = cycles > k
    best = steps[~slow].sum() + (steps[slow] / (cycles[slow] + headstart) * (k + headstart)).sum()
    return float(steps.sum() / best)


def raised_cycles(pop, field, **kw) -> int:
    """The cycle limit, doubled from 20, at which plain iteration leaves no swimmer not periodic."""
    mc = 20
    while True:
        res = swarm.steady_state(pop, field, accelerate=False, max_cycles=mc, **kw)
        if np.all(res.status != swarm.Status.NOT_PERIODIC) or mc >= 100_000:
            return mc
        mc *= 2


def methods(n: int, repeat: int) -> dict:
    pop, field = paper_box(n), swarm.fields.Cosine(**FIELD)
    for m in METHODS:
        swarm.steady_state(paper_box(4), field, method=m)
    log("reference: kvaerno5 at tol 1e-10, cycle_tol 1e-9 ...")
    ref = swarm.steady_state(pop, field, method="kvaerno5", tol=1e-10, cycle_tol=1e-9, max_cycles=5000,
                             accelerate=False)
    out = {"n": n, "rows": []}
    base = None
    for tol in TOLS:
        # cycle_tol stays 1e-6 (the default's): only the integration tolerance changes
        runs = {m: (lambda m=m: swarm.steady_state(pop, field, method=m, tol=tol, cycle_tol=1e-6)) for m in METHODS}
        t, r = timed(runs, repeat)
        for m in METHODS:
            res = r[m]
            ok = res.ok & ref.ok
            err = np.abs(res.velocity - ref.velocity)[ok]
            cyc = float(res.cycles.sum() + n * swarm.Settings().headstart)
            row = {"method": m, "tol": tol, "ms_per_swimmer": 1e3 * t[m] / n, "max_err": float(err.max()),
                   "p99_err": float(np.quantile(err, 0.99)), "statuses": res.status_counts(),
                   "steps_per_cycle": float(res.steps.sum() / cyc), "rhs_per_cycle": float(res.rhs_evals.sum() / cyc),
                   "jac_per_cycle": float(res.jac_evals.sum() / cyc)}
            out["rows"].append(row)
            log(f"{m:9s} tol {tol:7.0e}  {row['ms_per_swimmer']:.3f} ms/swimmer  max err {row['max_err']:.1e}")
    base = next(r for r in out["rows"] if r["method"] == "kvaerno5" and r["tol"] == 1e-6)
    out["equal_accuracy"] = []
    for m in METHODS:  # the loosest tolerance at which m is at least as accurate as kvaerno5 at 1e-6
        rows = [r for r in out["rows"] if r["method"] == m and r["max_err"] <= base["max_err"]]
        if rows:
            best = max(rows, key=lambda r: r["tol"])
            out["equal_accuracy"].append(dict(best, speedup=base["ms_per_swimmer"] / best["ms_per_swimmer"]))
    return out


def print_acceleration(a: dict):
    print(f"\nSteady state of {a['n']} paper-box designs under cosine(0, 1, dbdt 0.59), {a['method']}, tol {a['tol']:g}")
    print(f"reference: plain iteration at tol 1e-9, cycle_tol 1e-8: {a['reference_statuses']}")
    print("| run | statuses | cycles mean / max | accelerated | refined | max abs v error | s |")
    print("|---|---|---:|---:|---:|---:|---:|")
    names = {"accelerated": f"accelerated (default, max_cycles {a['max_cycles_default']})",
             "plain": f"plain, max_cycles {a['plain_max_cycles']}", "plain20": "plain, max_cycles 20",
             "previous": "previous default: kvaerno5, plain, max_cycles 20",
             "previous_raised": f"kvaerno5, plain, max_cycles {a['previous_max_cycles']}"}
    for k, r in a["rows"].items():
        s = f"{r['seconds']:.2f}" if r["seconds"] is not None else "-"
        print(f"| {names[k]} | {r['statuses']} | {r['cycles_mean']:.2f} / {r['cycles_max']} | {r['accelerated']} | "
              f"{r['refined']} | {r['max_err']:.1e} | {s} |")
    print(f"accelerated vs plain (all periodic): {a['speedup']:.2f}x wall, {a['cpu_speedup']:.2f}x CPU; "
          f"vs the previous default: {a['speedup_vs_previous']:.2f}x wall, {a['cpu_speedup_vs_previous']:.2f}x CPU; "
          f"vs the previous default's plain iteration with the cycle limit raised until all are periodic: "
          f"{a['speedup_vs_previous_raised']:.2f}x wall, {a['cpu_speedup_vs_previous_raised']:.2f}x CPU")
    print("largest gain in steps over plain iteration of the same method if every slower swimmer took k cycles: "
          + ", ".join(f"k = {k}: {v:.2f}x" for k, v in a["bound"].items()))


def print_methods(m: dict):
    print(f"\nMethods on {m['n']} paper-box designs (cycle_tol 1e-6; error: max |v - v_ref|, "
          "reference kvaerno5 at tol 1e-10)")
    print("| method | tol | ms/swimmer | steps/cycle | RHS/cycle | Jacobians/cycle | max error | 99 % error |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in m["rows"]:
        print(f"| {r['method']} | {r['tol']:.0e} | {r['ms_per_swimmer']:.3f} | {r['steps_per_cycle']:.0f} | "
              f"{r['rhs_per_cycle']:.0f} | {r['jac_per_cycle']:.0f} | {r['max_err']:.1e} | {r['p99_err']:.1e} |")
    print("\nAt the accuracy of kvaerno5 at tol 1e-6 (loosest tolerance at least as accurate):")
    for r in m["equal_accuracy"]:
        print(f"  {r['method']:9s} tol {r['tol']:.0e}: {r['ms_per_swimmer']:.3f} ms/swimmer, {r['speedup']:.2f}x "
              f"kvaerno5, max error {r['max_err']:.1e}")


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m swarm.bench.engine_speed", description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("acceleration", "methods", "compare", "lsoda", "all"))
    p.add_argument("--n", type=int, default=None, help="designs (default 4000 acceleration, 1000 methods)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", default=None, help="also write the numbers to this file")
    a = p.parse_args(argv)
    rep = {}
    parts = {"acceleration": (acceleration, print_acceleration, 4000), "compare": (compare, print_compare, 1000),
             "lsoda": (lsoda, print_lsoda, 1000), "methods": (methods, print_methods, 1000)}
    for what, (measure, show, n) in parts.items():
        if a.what in (what, "all"):
            rep[what] = measure(a.n or n, a.repeat)
            show(rep[what])
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rep, f, indent=1, default=str)


if __name__ == "__main__":
    main()
