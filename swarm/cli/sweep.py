"""`swarm analyze sweep SCENARIO KEY=START:STOP:N`: the steady-state speed against one
scenario key (the work is in swarm.workflows.analyze.sweep and swarm.analysis.sweep)."""

from __future__ import annotations


def register(asub, common):
    """Add `sweep` to the `swarm analyze` subcommands; `common` adds the shared options."""
    from .options import DEVICES, add_cluster

    p = asub.add_parser("sweep", help="steady-state speed against one scenario key (e.g. the field's frequency)",
                        description="The steady-state velocity of every group of a scenario at N values of one "
                        "key from START to STOP, as --set KEY=VALUE would set it (a [field] key replaces the "
                        "other members of its group: field.frequency drops dbdt); a table and a figure.")
    p.add_argument("scenario", help="scenario TOML file (its swimmers, field and solver)")
    p.add_argument("sweep", metavar="KEY=START:STOP:N", help="the key and its values, e.g. field.frequency=5:40:8")
    p.add_argument("--device", choices=DEVICES, help="where to integrate (default: solver.device, else "
                   "$SWARM_DEVICE, else cpu)")
    common(p, scenario=True, rrd=False)
    add_cluster(p)
    p.set_defaults(func=main)


def main(args) -> int:
    from ..analysis.sweep import parse_sweep
    from ..scenario import load
    from ..workflows import analyze as wf
    from .options import emit, execution_of

    key, values = parse_sweep(args.sweep, "KEY=START:STOP:N")
    sc = load(args.scenario, args.overrides)
    with execution_of(args, sc, name=wf.output_stem(sc, "sweep")[1]) as ex:
        a = wf.sweep(sc, key, values, device=args.device, progress=False if args.no_progress else None, executor=ex)
        a.write(args.out, png=args.png, csv=args.csv)
    return emit(args, a)
