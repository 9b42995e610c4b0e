"""`swarm run SCENARIO`: run a scenario, print a per-group summary (or --json), write outputs
(the work is in swarm.workflows.run)."""

from __future__ import annotations

from ..scenario import load
from ..workflows.run import run_scenario
from .options import add_scenario_run, emit, execution_of


def register(sub):
    p = sub.add_parser("run", help="run a scenario file", description="Run a scenario: steady-state velocities "
                       "or trajectories of every swimmer, then the outputs of its [output] section.")
    p.add_argument("scenario", help="scenario TOML file")
    add_scenario_run(p, "write every output into DIR: the [output] files by their names, and a recording, "
                     "table and figure NAME.rrd, .csv, .png where [output] names none")
    p.set_defaults(func=main)


def main(args) -> int:
    sc = load(args.scenario, args.overrides)
    with execution_of(args, sc) as ex:
        result = run_scenario(sc, device=args.device, out_dir=args.out, progress=False if args.no_progress else None,
                              executor=ex)
    return emit(args, result)
