"""`swarm design SCENARIO`: design a field schedule that moves each swimmer group by its
target ([design] section), verify it by simulation and write it as a runnable scenario
(the work is in swarm.workflows.design)."""

from __future__ import annotations

import sys

from .options import add_scenario_run, emit, execution_of

EXIT_MISSED = 1  # a schedule was found by the model, but simulation missed after every round
EXIT_INFEASIBLE = 3  # no schedule from the library can meet the targets (see the report)
EXIT = {"ok": 0, "missed": EXIT_MISSED, "infeasible": EXIT_INFEASIBLE}


def register(sub):
    p = sub.add_parser("design", help="design a multi-swimmer field schedule (selective addressing)",
                       description="Addressing matrix (steady-state velocity of every group under every waveform), "
                       "selectivity report, minimum-time schedule (MILP) reaching every group's target, verified by "
                       "full simulation and re-planned from the achieved state. Writes a runnable scenario file, "
                       "a recording, the matrix heatmap and table, and a JSON report. Exit codes: 0 ok, 1 missed "
                       "the tolerance after max_rounds, 2 invalid input, 3 infeasible targets.")
    p.add_argument("scenario", help="scenario TOML file with a [design] section")
    add_scenario_run(p, "write the outputs into DIR (default: the paths of [design], or out/)",
                     "--set design.tolerance=0.02")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..scenario import load
    from ..workflows.design import run_design

    sc = load(args.scenario, args.overrides)
    with execution_of(args, sc) as ex:
        d = run_design(sc, device=args.device, out_dir=args.out, progress=False if args.no_progress else None,
                       executor=ex)
    if args.json and d.outcome != "ok":
        print(d.text(), file=sys.stderr)  # why it missed, beside the JSON on stdout
    return emit(args, d, EXIT[d.outcome])
