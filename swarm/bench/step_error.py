"""The noisy step's own error on a scenario's field: `python -m swarm.bench.step_error SCENARIO`.

The noisy scheme (kernels/langevin.py) takes `environment.steps_per_period` steps per field period
(refined where they would move the shape more than `environment.max_motion` of it, when that is
above 0), where the deterministic engine controls its error. What the step does to a run is its
deterministic part's error, which noise does not average away: this plays the scenario's swimmers
under its field with the scheme at kT = 0 at several steps per period and compares each swimmer's
displacement with the deterministic engine's at a tight tolerance (tol 1e-10). Per group: the mean
and the largest error, in a and as a share of the group's mean displacement (a swimmer that does
not finish ok in either run is counted, not averaged); per row the substeps taken per period and
the run's wall time (all cores). The span is the scenario's simulate run (one play of a designed
schedule from rest, as `swarm design` writes it); for a steady scenario, --periods periods from
the collapsed start. Noise adds a weak error of its own on top (docs/pages/explanation/laboratory.md,
the weak-convergence study).

Results go to stdout as a table (--json: one object); progress on stderr."""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from ..engine import simulate, steady_state
from ..engine.noise import noisy_simulate
from ..errors import InputError

STEPS = (400, 800, 1600)
REFERENCE_TOL = 1e-10


def span_and_start(sc, periods: float):
    """(t0, t1, x0) of the run measured: the scenario's simulate run, or `periods` periods from
    the collapsed start of a steady one."""
    f, pop, run = sc.field, sc.population, sc.run
    if run.mode != "simulate":
        if f.period is None:
            raise ValueError(f"field: {sc.name} is a steady scenario, whose field has no period to count --periods in")
        return 0.0, periods * f.period, None
    t0 = run.t0
    t1 = t0 + run.span(f.period)
    if run.start == "rest":
        return t0, t1, pop.rest_positions()
    if run.start == "steady":
        return t0, t1, steady_state(pop, f, settings=sc.settings, progress=False, allow_unsafe=sc.allow_unsafe).final_x
    return t0, t1, None


def step_error(sc, steps=STEPS, periods: float = 20.0) -> dict:
    """Per group and steps per period: the mean and largest |displacement error| of the noisy
    scheme at kT = 0 against the deterministic engine at tol 1e-10 (a), and the group's mean
    displacement by the engine."""
    pop, f = sc.population, sc.field
    t0, t1, x0 = span_and_start(sc, periods)
    say = lambda m: print(f"step error: {m}", file=sys.stderr, flush=True)  # noqa: E731
    say(f"the deterministic engine at tol {REFERENCE_TOL:g}, {pop.size} swimmers over {t1 - t0:.4g} tau")
    ref = simulate(pop, f, t0, t1, samples=[t0, t1], x0=x0, settings=sc.settings, progress=False,
                   allow_unsafe=sc.allow_unsafe, tol=REFERENCE_TOL)
    exact = ref.x[-1].mean(axis=1) - ref.x[0].mean(axis=1)
    rows = []
    for spp in steps:
        say(f"the noisy scheme without noise at {spp} steps per period")
        start = time.perf_counter()
        tr = noisy_simulate(pop, f, t0, t1, 0.0, samples=[t0, t1], x0=x0, settings=sc.settings, steps_per_period=spp,
                            max_motion=sc.environment.max_motion, progress=False, allow_unsafe=sc.allow_unsafe)
        elapsed = time.perf_counter() - start
        err = tr.x[-1].mean(axis=1) - tr.x[0].mean(axis=1) - exact
        ok = (tr.status == 0) & (ref.status == 0)
        groups = {}
        for g in sc.groups:
            e = err[g.slice][ok[g.slice]]
            groups[g.name] = {"mean": float(np.mean(e)) if e.size else None,
                              "max": float(np.max(np.abs(e))) if e.size else None,
                              "failed": int(g.count - e.size)}
        rows.append({"steps_per_period": int(spp), "dt": float(tr.dt), "groups": groups,
                     "substeps": float(tr.steps.mean() * tr.dt / (t1 - t0)), "time_s": elapsed})
    displacement = {g.name: float(np.nanmean(exact[g.slice])) if np.isfinite(exact[g.slice]).any() else None
                    for g in sc.groups}
    return {"scenario": sc.name, "t0": float(t0), "t1": float(t1), "swimmers": int(pop.size),
            "max_motion": float(sc.environment.max_motion),
            "displacement": displacement, "rows": rows}


def _num(v) -> str:
    return "-" if v is None else f"{v:+.4g}"


def text(r: dict, units) -> str:
    names = list(r["displacement"])
    lines = [f"{r['scenario']}: the noisy scheme without noise against the deterministic engine (tol "
             f"{REFERENCE_TOL:g}), {r['swimmers']} swimmers over {r['t1'] - r['t0']:.4g} tau "
             f"({float(units.time_s(r['t1'] - r['t0'])):.3g} s); displacement error per group, mean and largest (a; 1 a = "
             f"{float(units.length_um(1.0)):.3g} um), and the mean as a share of the group's displacement; "
             + (f"steps refined where they would move the shape more than {r['max_motion']:g} of it (taken: substeps "
                "per period, on average)" if r["max_motion"] else "fixed steps (environment.max_motion = 0)"),
             "steps/period  taken/period  time (s)  "
             + "  ".join(f"{n} (displacement {_num(r['displacement'][n])} a)".ljust(40) for n in names)]
    for row in r["rows"]:
        cells = []
        for n in names:
            g, d = row["groups"][n], r["displacement"][n]
            if g["mean"] is None:
                cells.append(f"no swimmer finished ok ({g['failed']} failed)".ljust(40))
                continue
            share = f"{100 * g['mean'] / d:+.2f} %" if d else "-"
            failed = f", {g['failed']} failed" if g["failed"] else ""
            cells.append(f"{g['mean']:+.4f} (max {g['max']:.4f}; {share}{failed})".ljust(40))
        taken = row["substeps"] * row["steps_per_period"]
        lines.append(f"{row['steps_per_period']:>12}  {taken:>12.1f}  {row['time_s']:>8.2f}  " + "  ".join(cells))
    return "\n".join(lines)


def main(argv=None) -> int:
    from ..scenario import load

    p = argparse.ArgumentParser(prog="python -m swarm.bench.step_error", description=__doc__.split("\n\n")[0])
    p.add_argument("scenario", help="a scenario file or a shipped scenario's name")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="change a scenario key first (as swarm run --set)")
    p.add_argument("--steps", default=",".join(map(str, STEPS)), help="steps per period, comma separated")
    p.add_argument("--periods", type=float, default=20.0, help="periods from the collapsed start (steady scenarios)")
    p.add_argument("--json", action="store_true")
    a = p.parse_args(argv)
    try:
        steps = tuple(int(s) for s in a.steps.split(","))
    except ValueError:
        p.error(f"--steps: whole numbers separated by commas, got {a.steps!r}")
    if any(s < 1 for s in steps):
        p.error(f"--steps: each at least 1, got {a.steps!r}")
    if not (a.periods > 0 and np.isfinite(a.periods)):
        p.error(f"--periods: a positive number, got {a.periods!r}")
    try:
        sc = load(a.scenario, a.sets)
        sc.require_swimmers()
        sc.require_field()
        r = step_error(sc, steps, a.periods)
    except InputError + (ValueError,) as e:
        print(f"{p.prog}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # nothing written: nothing to roll back
        print(f"{p.prog}: interrupted", file=sys.stderr)
        return 130
    print(json.dumps(r, indent=1) if a.json else text(r, sc.units))
    return 0


if __name__ == "__main__":
    sys.exit(main())
