"""`swarm bench`: time the engine (see swarm.bench).

Three tables: the engine against scipy's LSODA (default); with --device, the engine on one
device from 10^3 to 10^6 swimmers, side by side with the CPU; with --method, one row per
integration method against a tight reference. With --device cuda --static, no run at all: the
static GPU report (registers, stack, spills and occupancy of every kernel for A100 and H100,
compiled on this machine, no GPU needed; swarm.bench.static). The table (or with --json one JSON object)
goes to stdout, progress to stderr. The exit code is 1 when two runs that must agree do
not (engine and LSODA differ by 1e-4 or more, or a status differs; with --device, a
status differs between the two devices) and 0 otherwise; timings are reported, never judged."""

from __future__ import annotations

import argparse
import json
import sys

from .options import NO_PROGRESS, add_threads, whole


def _sizes(text: str) -> list[int]:
    size = whole()
    return [size(s.strip()) for s in text.split(",") if s.strip()] or [100]


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return v


def _methods(text: str) -> list[str]:
    from ..solve import METHODS

    names = [s.strip() for s in text.split(",") if s.strip()]
    if names == ["all"]:
        return sorted(METHODS)
    bad = [m for m in names if m not in METHODS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown method {(bad or [text])[0]!r}; choose from {', '.join(sorted(METHODS))}")
    return names


def register(sub):
    p = sub.add_parser("bench", help="time the engine: against scipy LSODA, per device, per method",
                       description="Steady-state velocities of heterogeneous swimmers around the triangle "
                       "optimum. Default: the engine on all cores and on one core, scaling with N, against scipy's "
                       "LSODA in a Python loop on a subset of the same swimmers. --device: the engine on one device "
                       "(cuda, cpu, auto) for sizes 10^3 to 10^6 (--sizes), time and memory per swimmer, and the "
                       "first --compare swimmers side by side with the CPU. --method: one row per integration "
                       "method (and LSODA, and diffrax's Kvaerno5 when installed) against a tight reference. "
                       "Kernel compilation is done in a warm-up and excluded. Table on stdout, progress on stderr.")
    p.add_argument("--device", choices=("cuda", "cpu", "auto"), default=None,
                   help="the device table on this device (auto: CUDA when present, else the CPU)")
    p.add_argument("--static", action="store_true",
                   help="with --device cuda: the static GPU report instead of a run (registers, stack, spills and "
                   "occupancy per kernel for sm_80 / A100 and sm_90 / H100; needs ptxas, not a GPU)")
    p.add_argument("--method", type=_methods, action="append", default=None, metavar="NAME",
                   help="the method table for these methods (repeatable or comma-separated; --method all: every "
                   "method)")
    p.add_argument("--compare", type=int, default=None,
                   help="--device: swimmers run side by side on the CPU (default 10000, at most the largest "
                   "size; 0 skips it)")
    p.add_argument("--designs", choices=("optimum", "box"), default="optimum",
                   help="--device: designs around the optimum (default) or drawn from the paper's box")
    p.add_argument("--reference", choices=("engine", "radau"), default="engine",
                   help="--method: the tight reference, the engine's default method or scipy's Radau at tol 1e-10")
    p.add_argument("--no-lsoda", action="store_true", help="--method: leave out the LSODA row")
    p.add_argument("--n", type=whole(), default=1000, help="swimmers of the headline run (default 1000)")
    p.add_argument("--subset", type=whole(), default=None,
                   help="how many of them LSODA integrates (default 50, --quick 10)")
    p.add_argument("--sizes", type=_sizes, default=None,
                   help="comma-separated N of the scaling table (default 100,1000,10000; with --device "
                   "1000,10000,100000,1000000 on CUDA, 1000,10000 on the CPU)")
    p.add_argument("--quick", action="store_true",
                   help="a short run: sizes 100,1000, LSODA subset 10, one repeat (explicit options win)")
    add_threads(p, "threads of the all-cores runs (default: every core)")
    p.add_argument("--repeat", type=whole(), default=None, help="timings are the best of this many runs "
                   "(default 3, --quick 1)")
    p.add_argument("--spread", type=float, default=0.02, help="relative spread of the designs (default 0.02)")
    p.add_argument("--seed", type=whole(0), default=0, help="seed of the designs (default 0)")
    p.add_argument("--tol", type=_positive_float, default=1e-6, help="absolute tolerance (default 1e-6)")
    p.add_argument("--order", type=int, choices=(0, 1, 3, 4, 6), default=6, help="hydrodynamic order (default 6)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument("--save", metavar="PATH", help="also write the JSON report to PATH (atomically)")
    p.add_argument("--no-progress", "--quiet", dest="quiet", action="store_true", help=NO_PROGRESS)
    p.set_defaults(func=func)
    return p


def func(args) -> int:
    from ..workflows.bench import bench

    result = bench(device=args.device, static=args.static, methods=[m for g in args.method or () for m in g],
                   n=args.n, subset=args.subset, sizes=args.sizes, quick=args.quick, compare=args.compare,
                   designs=args.designs, reference=args.reference, lsoda=not args.no_lsoda, threads=args.threads,
                   repeat=args.repeat, spread=args.spread, seed=args.seed, tol=args.tol, hydro_order=args.order,
                   log=None if args.quiet else _log)
    if args.save:
        result.write(args.save)
    print(json.dumps(result.to_json(), indent=2) if args.json else result.text(), end="\n" if args.json else "")
    return 0 if result.agree else 1


def _log(msg: str):
    print(f"swarm bench: {msg}", file=sys.stderr, flush=True)
