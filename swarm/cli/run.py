"""`swarm run SCENARIO`: run a scenario, print a per-group summary (or --json), write outputs."""

from __future__ import annotations

import json
import math
import sys

from ..workflows.run import run_scenario
from ..scenario import load
from .options import add_scenario_run


def register(sub):
    p = sub.add_parser("run", help="run a scenario file", description="Run a scenario: steady-state velocities "
                       "or trajectories of every swimmer, then the outputs of its [output] section.")
    p.add_argument("scenario", help="scenario TOML file")
    add_scenario_run(p, "write the outputs into DIR (default names if none are set)")
    p.set_defaults(func=main)


def fmt(x: float, digits: int = 5) -> str:
    return "nan" if not math.isfinite(x) else f"{x:.{digits}g}"


def summary_text(result) -> str:
    sc = result.scenario
    period = sc.field.period
    units = (result.steady or result.trajectory).units
    head = f"scenario {sc.name}: {result.mode}, field {sc.field.kind}"
    if period:
        head += f", period {fmt(period)} ({fmt(float(units.frequency_hz(period)), 4)} Hz)"
    head = [head + f", {sc.population.size} swimmers, {result.elapsed_s:.2f} s"]
    rows = result.group_summary()
    steady = result.steady is not None
    cols = ["group", "count"] + (["velocity", "um/s"] if steady else []) + ["displacement", "um", "statuses"]
    table = []
    for r in rows:
        line = [r["group"], str(r["count"])]
        if steady:
            v, vu = r["velocity"], r["velocity_um_s"]
            line += [fmt(v["mean"]) + (f" ± {fmt(v['std'], 2)}" if r["count"] > 1 else ""), fmt(vu["mean"], 4)]
        d, du = r["displacement"], r["displacement_um"]
        line += [fmt(d["mean"]) + (f" ± {fmt(d['std'], 2)}" if r["count"] > 1 else ""), fmt(du["mean"], 4),
                 ", ".join(f"{k}: {n}" for k, n in r["statuses"].items())]
        table.append(line)
    widths = [max(len(c), *(len(t[i]) for t in table)) for i, c in enumerate(cols)]
    out = head + ["  ".join(c.ljust(w) for c, w in zip(cols, widths))]
    out += ["  ".join(c.ljust(w) for c, w in zip(t, widths)) for t in table]
    if steady:
        out.append("velocity in a/tau and um/s; displacement per cycle in a and um (mean ± sd over ok swimmers)")
    else:
        out.append("displacement over the run in a and um (mean ± sd over ok swimmers)")
    if result.not_recorded_text():
        out.append(result.not_recorded_text())
    for k, v in result.written.items():
        out.append(f"wrote {k}: {v}")
    return "\n".join(out)


def main(args) -> int:
    sc = load(args.scenario, args.overrides)
    result = run_scenario(sc, device=args.device, out_dir=args.out, progress=False if args.no_progress else None)
    if args.json:
        json.dump(result.to_json(), sys.stdout)
        sys.stdout.write("\n")
    else:
        print(summary_text(result))
    return 0
