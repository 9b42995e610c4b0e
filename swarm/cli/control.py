"""`swarm control SCENARIO`: play the [design] section's schedule in rounds, re-planned after
each round from tracked positions ([control] section); the line protocol on stdin and stdout,
or with --simulate the loop against simulated swimmers, open loop beside closed loop (the work
is in swarm.workflows.control)."""

from __future__ import annotations

import sys

from .options import DEVICES, add_set, emit

EXIT_SHORT = 1  # --simulate: in some case where the open loop fails, the closed loop fails too
EXIT_STOPPED = 4  # the protocol: the input ended before the schedule was played


def register(sub):
    p = sub.add_parser("control", help="closed-loop addressing: re-plan the schedule from tracked positions",
                       description="Plays the schedule of the [design] section in rounds of control.round_periods "
                       "field periods. After each round it reads the tracked positions (one JSON line on stdin), "
                       "learns the field gain and re-plans the rest; the next field goes to stdout as one JSON "
                       "line (docs: Closed-loop addressing). --simulate plays the loop against simulated swimmers "
                       "in every stress case of the design and compares open and closed loop. Exit codes: 0 ok, "
                       "1 (--simulate) a case where neither loop holds the requested share, 2 invalid input, "
                       "4 the input ended before the schedule was played.")
    p.add_argument("scenario", help="scenario TOML file with [design] and [control] sections")
    p.add_argument("--simulate", action="store_true", help="play the loop against simulated swimmers")
    p.add_argument("--json", action="store_true", help="--simulate: print exactly one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", default=None, help="write the JSON report into DIR (default: "
                   "control.report, else the current folder)")
    p.add_argument("--device", choices=DEVICES, help="where to integrate; overrides solver.device")
    add_set(p, "--set control.round_periods=4")
    p.set_defaults(func=main)


def main(args) -> int:
    from ..scenario import load

    sc = load(args.scenario, args.overrides)
    if args.simulate:
        from ..workflows.control import run_simulated

        r = run_simulated(sc, device=args.device, out_dir=args.out,
                          log=None if args.no_progress else lambda m: print(f"swarm control: {m}", file=sys.stderr))
        short = any(r.failed_open(c) and not r.held_closed(c) for c in r.cases)
        return emit(args, r, EXIT_SHORT if short else 0)
    from ..workflows.control import run_control

    r = run_control(sc, device=args.device, out_dir=args.out)
    print(r.text(), file=sys.stderr)  # stdout carries the protocol
    return 0 if r.outcome == "done" else EXIT_STOPPED
