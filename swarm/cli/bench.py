"""`swarm bench`: time the engine against scipy's LSODA (see swarm.bench).

The table (or with --json one JSON object) goes to stdout, progress to stderr. The exit
code is 1 when the engine and LSODA disagree (a velocity difference of 1e-4 or more, or a
different status) and 0 otherwise; the speed-up is reported, never enforced."""

from __future__ import annotations

import argparse
import json
import sys


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def _sizes(text: str) -> list[int]:
    return [_positive_int(s.strip()) for s in text.split(",") if s.strip()] or [100]


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return v


def register(sub):
    p = sub.add_parser("bench", help="time the engine against scipy LSODA (steady-state velocities)",
                       description="Steady-state velocities of N heterogeneous swimmers around the triangle "
                       "optimum: the engine on all cores and on one core, scaling with N, against scipy's LSODA "
                       "in a Python loop on a subset of the same swimmers. Kernel compilation is done in a "
                       "warm-up and excluded. Table on stdout, progress on stderr.")
    p.add_argument("--n", type=_positive_int, default=1000, help="swimmers of the headline run (default 1000)")
    p.add_argument("--subset", type=_positive_int, default=None,
                   help="how many of them LSODA integrates (default 50, --quick 10)")
    p.add_argument("--sizes", type=_sizes, default=None,
                   help="comma-separated N of the scaling table (default 100,1000,10000)")
    p.add_argument("--quick", action="store_true",
                   help="a short run: sizes 100,1000, LSODA subset 10, one repeat (explicit options win)")
    p.add_argument("--threads", type=_positive_int, default=None, help="threads of the all-cores runs "
                   "(default: every core)")
    p.add_argument("--repeat", type=_positive_int, default=None, help="timings are the best of this many runs "
                   "(default 3, --quick 1)")
    p.add_argument("--spread", type=float, default=0.02, help="relative spread of the designs (default 0.02)")
    p.add_argument("--seed", type=int, default=0, help="seed of the designs (default 0)")
    p.add_argument("--tol", type=_positive_float, default=1e-6, help="absolute tolerance (default 1e-6)")
    p.add_argument("--order", type=int, choices=(0, 1, 3, 4, 6), default=6, help="hydrodynamic order (default 6)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--save", metavar="PATH", help="also write the JSON report to PATH (atomically)")
    p.add_argument("--no-progress", "--quiet", dest="quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=func)
    return p


def func(args) -> int:
    from ..bench import DEFAULT_SIZES, format_report, run_benchmark
    from ..outputs.io import write_json

    sizes = args.sizes or ([100, 1000] if args.quick else list(DEFAULT_SIZES))
    subset = args.subset or (10 if args.quick else 50)
    repeat = args.repeat or (1 if args.quick else 3)
    if subset > args.n:
        print(f"swarm bench: error: --subset {subset} is larger than --n {args.n}", file=sys.stderr)
        return 2
    if not 0 <= args.spread < 0.5:
        print(f"swarm bench: error: --spread must be in [0, 0.5), got {args.spread}", file=sys.stderr)
        return 2
    report = run_benchmark(n=args.n, subset=subset, sizes=sizes, threads=args.threads, repeat=repeat,
                           spread=args.spread, seed=args.seed, tol=args.tol, order=args.order,
                           log=None if args.quiet else _log)
    if args.save:
        write_json(args.save, report)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_report(report), end="")
    return 0 if report["agreement"]["ok"] else 1


def _log(msg: str):
    print(f"swarm bench: {msg}", file=sys.stderr, flush=True)
