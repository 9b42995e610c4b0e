"""`swarm optimize SCENARIO`: run a scenario's [optimize] section, write the best design
and field as a runnable scenario, the history table and a recording of the search."""

from __future__ import annotations

import json
import sys

from ..errors import ScenarioError
from .options import add_scenario_run


def register(sub):
    p = sub.add_parser("optimize", help="optimize swimmer designs and fields (evosax CMA-ES)",
                       description="Search the [optimize] section's parameter space with an evosax strategy, one "
                       "engine launch per generation; write the best design and field as a runnable scenario "
                       "(DIR/NAME-best.toml), the history (DIR/NAME-history.csv) and a recording of the search "
                       "(DIR/NAME-optimize.rrd), then check that the written scenario reproduces the result.")
    p.add_argument("scenario", help="scenario TOML file with an [optimize] section")
    add_scenario_run(p, "output folder (default: out)", "--set optimize.sigma=0.2", out_default="out")
    p.add_argument("--generations", type=int, metavar="N", help="override optimize.generations")
    p.add_argument("--seed", type=int, metavar="S", help="override optimize.seed")
    p.add_argument("--population", type=int, metavar="N", help="override optimize.population")
    p.add_argument("--strategy", metavar="NAME", help="override optimize.strategy (an evosax strategy name)")
    p.add_argument("--no-recording", action="store_true", help="do not write the .rrd recording")
    p.set_defaults(func=main)


def _check(args):
    for name, low in (("generations", 1), ("population", 4), ("seed", 0)):
        v = getattr(args, name)
        if v is not None and v < low:
            raise ScenarioError(f"--{name}: must be >= {low}, got {v}")
    if args.strategy is not None:
        from ..optimize import strategy_names

        if args.strategy not in strategy_names():
            raise ScenarioError(f"--strategy: unknown evosax strategy {args.strategy!r} "
                                f"(known: {', '.join(strategy_names())})")


def summary_text(result, info: dict) -> str:
    sp = result.spec
    lines = [f"optimize {result.scenario.name}: {sp.objective}, {sp.field_class} class, K = {sp.k}, "
             f"{sp.strategy} population {sp.population}, seed {sp.seed}",
             f"{info['generations']} generations ({info['stop']}), {info['evaluations']} candidates, "
             f"{info['elapsed_s']:.1f} s; best in generation {info['best_generation']}"]
    b = info["best"]
    if sp.objective == "velocity":
        same = abs(b["velocity"] - b["search_velocity"]) <= 1e-9
        check = "reproduced by the written scenario" if same else f"the search gave {b['search_velocity']:.6f}"
        lines.append(f"best velocity {b['velocity']:.6f} a/tau ({check})")
        lines.append("  " + ", ".join(f"{k} = {v:.6g}" for k, v in b["params"].items()))
    else:
        same = abs(b["score"] - b["search_score"]) <= 1e-9
        check = "reproduced by the written scenarios" if same else f"the search gave {b['search_score']:.6f}"
        lines.append(f"best contrast score {b['score']:.6f} ({check}; per waveform: "
                     + ", ".join(f"{c:.4f}" for c in b["contrasts"]) + ")")
        for i, row in enumerate(b["matrix"]):
            lines.append(f"  waveform {i + 1}: " + "  ".join(f"S{j + 1} {v:+.5f}" for j, v in enumerate(row)))
        for i, p in enumerate(b["params"]):
            lines.append(f"  pair {i + 1}: " + ", ".join(f"{k} = {v:.6g}" for k, v in p.items()))
    for k in ("scenario_files", "history_file", "recording_file"):
        v = info.get(k)
        if v:
            lines.append(f"wrote {k.replace('_file', '').replace('_files', '')}: "
                         f"{', '.join(v) if isinstance(v, list) else v}")
    return "\n".join(lines)


def main(args) -> int:
    from ..workflows.optimize import optimize, output_paths, write_outputs
    from ..scenario import load

    sc = load(args.scenario, args.overrides)
    if "optimize" not in sc.sections:
        raise ScenarioError(f"{args.scenario}: no [optimize] section (nothing to optimize)")
    _check(args)
    output_paths(sc, args.out, recording=not args.no_recording)  # checked before the search
    result = optimize(sc, generations=args.generations, seed=args.seed, population=args.population,
                      strategy=args.strategy, device=args.device, progress=False if args.no_progress else None)
    write_outputs(result, args.out, recording=not args.no_recording)
    info = result.to_json()
    if args.json:
        json.dump(info, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(summary_text(result, info))
    return 0
