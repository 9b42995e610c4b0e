"""The method table: every integration method of the engine (swarm.solve.METHODS, or the
ones named) on the same swimmers, next to scipy's LSODA and, when diffrax is installed,
its Kvaerno5 (the project's starting point), all against one tight reference.

Per method: time per swimmer (best of ``repeat``, runs interleaved method by method so a
burst of load hits them alike), steps per cycle, right-hand-side and Jacobian evaluations
per cycle (when the run reports them: the engine's ``rhs_evals`` / ``jac_evals``,
LSODA's nfev / njev), and the largest velocity error against the reference on the first
``subset`` swimmers (the swimmers every row integrates). The reference is the engine's
default method at tol 1e-10 (cycle tolerance 1e-10), or scipy's Radau at tol 1e-10 with
``reference="radau"``. Cycles count the headstart: steps per cycle = steps / (headstart +
cycles integrated after it).
"""

from __future__ import annotations

import os
import time

import numpy as np

from .. import engine
from ..engine import steady_state
from ..solve import DEFAULT_SETTINGS, METHODS
from ..status import Status, status_counts
from . import anchor, baseline
from .device import per_cycle
from .runner import OPTIMUM_FIELD, label_counts, quiet, log_stderr, timed, machine_info, make_population, \
    optimum_field

REFERENCE_TOL = 1e-10
REFERENCES = ("engine", "radau")


def resolve_methods(names) -> list[str]:
    """Method names from a list of names or comma lists; None or empty: every registered method."""
    if not names:
        return sorted(METHODS)
    out = []
    for item in names:
        for name in (s.strip() for s in str(item).split(",")):
            if not name:
                continue
            if name not in METHODS:
                raise ValueError(f"--method: unknown method {name!r}; choose from {', '.join(sorted(METHODS))}")
            if name not in out:
                out.append(name)
    return out or sorted(METHODS)


def _error(vel, status_ok, ref) -> float | None:
    both = status_ok & ref["ok"]
    return float(np.max(np.abs(np.asarray(vel) - ref["velocity"])[both])) if both.any() else None


def _engine_row(name, n, wall, res, headstart, ref, subset) -> dict:
    cyc = headstart + np.asarray(res.cycles, float)
    ok = np.asarray(res.status)[:subset] == Status.OK
    return {"method": name, "kind": "engine", "swimmers": int(n), "seconds": float(wall),
            "per_swimmer_s": float(wall / n), "mean_cycles": float(np.mean(res.cycles)),
            "steps_per_cycle": float(np.mean(res.steps / cyc)),
            "rhs_evals_per_cycle": per_cycle(res, "rhs_evals", headstart),
            "jac_evals_per_cycle": per_cycle(res, "jac_evals", headstart),
            "max_error": _error(res.velocity[:subset], ok, ref), "status": status_counts(res.status)}


def _host_row(name, kind, wall, b, headstart, ref) -> dict:
    n = len(b.status)
    cyc = headstart + np.asarray(b.cycles, float)
    per = lambda v: None if v is None else float(np.mean(np.asarray(v, float) / cyc))  # noqa: E731
    return {"method": name, "kind": kind, "swimmers": n, "seconds": float(wall), "per_swimmer_s": float(wall / n),
            "mean_cycles": float(np.mean(b.cycles)), "steps_per_cycle": per(b.steps),
            "rhs_evals_per_cycle": per(b.nfev), "jac_evals_per_cycle": per(b.njev),
            "max_error": _error(b.velocity, np.array([s == "ok" for s in b.status]), ref),
            "status": label_counts(b.status)}


def run_method_benchmark(methods=None, n: int = 1000, subset: int = 20, repeat: int = 3, reference: str = "engine",
                         lsoda: bool = True, diffrax: bool = True, device: str | None = None,
                         threads: int | None = None, spread: float = 0.02, seed: int = 0, tol: float = 1e-6,
                         hydro_order: int = 6, headstart: float = 0.3, max_cycles: int = 20, log=log_stderr) -> dict:
    """The method table (see the module docstring) as a JSON-ready dict."""
    log = log or quiet
    names = resolve_methods(methods)
    if reference not in REFERENCES:
        raise ValueError(f"reference: must be one of {REFERENCES}, got {reference!r}")
    if not 1 <= subset <= n:
        raise ValueError(f"subset: must be between 1 and n = {n}, got {subset}")
    if repeat < 1:
        raise ValueError(f"repeat: must be at least 1, got {repeat}")
    dev = engine.resolve_device(device)
    threads_all = int(threads or engine.default_threads())
    opts = {"tol": tol, "hydro_order": hydro_order, "headstart": headstart, "max_cycles": max_cycles, "device": dev,
            "threads": threads_all}
    field = optimum_field()
    pop = make_population(n, spread, seed)
    sub = pop[:subset]
    default = DEFAULT_SETTINGS.method.name
    report = {"benchmark": "steady-state velocity per integration method",
              "config": {"methods": names, "n": int(n), "subset": int(subset), "repeat": int(repeat),
                         "reference": reference, "reference_tol": REFERENCE_TOL, "default_method": default,
                         "device": dev, "spread": float(spread), "seed": int(seed), "tol": float(tol),
                         "order": int(hydro_order), "headstart": float(headstart), "max_cycles": int(max_cycles),
                         "field": {"kind": "triangle", **OPTIMUM_FIELD, "period": float(field.period)}},
              "machine": machine_info(threads_all), "notes": []}

    log(f"tight reference: {'engine ' + default if reference == 'engine' else 'scipy Radau'} at tol "
        f"{REFERENCE_TOL:g} on {subset} swimmers")
    if reference == "engine":
        r = steady_state(sub, field, progress=False, **{**opts, "tol": REFERENCE_TOL, "cycle_tol": REFERENCE_TOL,
                                                         "max_cycles": max(200, max_cycles), "method": default})
        ref = {"velocity": r.velocity, "ok": r.status == Status.OK}
    else:
        r = baseline.steady_state(sub, field, tol=REFERENCE_TOL, hydro_order=hydro_order, headstart=headstart,
                                  max_cycles=max(200, max_cycles), method="Radau")
        ref = {"velocity": r.velocity, "ok": np.array([s == "ok" for s in r.status])}
    report["reference_status"] = status_counts(r.status) if reference == "engine" else label_counts(r.status)

    log("warm-up (Warp kernel compile/load per method, first LSODA call, diffrax compile; excluded)")
    start = time.perf_counter()
    for name in names:
        steady_state(pop[:2 * threads_all], field, progress=False, **{**opts, "method": name})
    runs = {name: (lambda name=name: steady_state(pop, field, progress=False, **{**opts, "method": name}))
            for name in names}
    if lsoda:
        baseline.steady_state(pop[:1], field, tol=tol, hydro_order=hydro_order, headstart=headstart, max_cycles=max_cycles)
        runs["LSODA"] = lambda: baseline.steady_state(sub, field, tol=tol, hydro_order=hydro_order, headstart=headstart,
                                                      max_cycles=max_cycles)
    if diffrax and anchor.available():
        a = anchor.Kvaerno5Anchor(sub, field, tol=tol, order=hydro_order, headstart=headstart)
        a.compile()
        runs["diffrax Kvaerno5"] = lambda: a.run(max_cycles)
    elif diffrax:
        report["notes"].append("diffrax is not installed: the diffrax Kvaerno5 row is left out "
                               "(pip install diffrax adds it)")
    report["warmup_s"] = float(time.perf_counter() - start)

    best = {k: (np.inf, None) for k in runs}
    for rep in range(repeat):
        for key, fn in runs.items():
            log(f"{key}, run {rep + 1} of {repeat}")
            wall, _, res = timed(fn, 1)
            if wall < best[key][0]:
                best[key] = (wall, res)
    rows = []
    for key, (wall, res) in best.items():
        if key in names:
            rows.append(_engine_row(key, n, wall, res, headstart, ref, subset))
        else:
            rows.append(_host_row(key, "scipy" if key == "LSODA" else "diffrax", wall, res, headstart, ref))
    base = next((r for r in rows if r["method"] == "LSODA"), None)
    for r in rows:
        r["vs_lsoda"] = float(base["per_swimmer_s"] / r["per_swimmer_s"]) if base else None
    report["rows"] = rows
    report["machine"]["loadavg_after"] = [round(x, 2) for x in os.getloadavg()]
    return report
