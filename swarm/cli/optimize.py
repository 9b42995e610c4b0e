"""`swarm optimize SCENARIO`: run a scenario's [optimize] section, write the best design
and field as a runnable scenario, the history table and a recording of the search
(the work is in swarm.workflows.optimize)."""

from __future__ import annotations

from .options import add_scenario_run, emit, execution_of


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


def main(args) -> int:
    from ..scenario import load
    from ..workflows.optimize import optimize

    sc = load(args.scenario, args.overrides)
    with execution_of(args, sc) as ex:
        result = optimize(sc, generations=args.generations, seed=args.seed, population=args.population,
                          strategy=args.strategy, device=args.device, progress=False if args.no_progress else None,
                          out_dir=args.out, recording=not args.no_recording, executor=ex)
        result.write(args.out, recording=not args.no_recording)
    return emit(args, result)
