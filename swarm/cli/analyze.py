"""`swarm analyze`: the paper's analyses as commands that write data, figures and recordings.

    swarm analyze bifurcation --eps 0.75 [--json] [--png FILE] [--csv FILE]
    swarm analyze phase-diagram [SCENARIO] [--resolution N|NC,NL] [--json] [--png FILE] [--csv FILE] [--rrd FILE]
    swarm analyze curvature [SCENARIO] [--swimmer l1,l2,c1,c2 ...] [--json] [--png FILE] [--rrd FILE]
    swarm analyze sweep SCENARIO KEY=START:STOP:N [--json] [--png FILE] [--csv FILE]

The work is in swarm.workflows.analyze; results go to stdout (one JSON object with --json),
progress to stderr."""

from __future__ import annotations

import sys

from ..scenario import load
from ..scenario.ranges import count, counts, interval, numbers
from ..workflows import analyze as wf
from . import sweep
from .options import DEVICES, NO_PROGRESS, add_cluster, add_set, add_threads, emit, execution_of


def _common(p, scenario: bool, rrd: bool = True):
    if scenario:
        add_set(p, "--set analysis.resolution=32")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.add_argument("--no-progress", action="store_true", help=NO_PROGRESS)
    p.add_argument("--out", metavar="DIR", help="directory for the default output names (default: out)")
    p.add_argument("--png", metavar="FILE", help="figure path ('-' for none)")
    p.add_argument("--csv", metavar="FILE", help="table path ('-' for none)")
    if rrd:
        p.add_argument("--rrd", metavar="FILE", help="rerun recording path ('-' for none)")


def register(sub):
    p = sub.add_parser("analyze", help="bifurcations, phase diagrams, configuration-space curvature, sweeps",
                       description="The paper's analyses: two-sphere bifurcations (Figs. 2, 3), the phase diagram "
                       "of the displacement per cycle and the configuration-space curvature (Fig. 3b).")
    asub = p.add_subparsers(dest="analysis", metavar="ANALYSIS")
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])

    b = asub.add_parser("bifurcation", help="two-sphere equilibria and saddle-node bifurcations",
                        description="Equilibria of the two-sphere potential U2 with stability, the collapse and "
                        "detach bifurcations for --eps, and their locations against eps.")
    b.add_argument("--eps", type=float, required=True, help="extensibility lmax/l of the spring, in (0, 1)")
    b.add_argument("--beta", default="0.15,0.25,0.3", metavar="B,B,...",
                   help="fields beta whose equilibria are listed and whose potentials are drawn")
    b.add_argument("--stiffness", type=float, metavar="C",
                   help="also give the swimmer fields h = beta sqrt(C) of a spring with c = C")
    _common(b, scenario=False, rrd=False)
    b.set_defaults(func=bifurcation_main)

    ph = asub.add_parser("phase-diagram", help="displacement per cycle over (c1/c2, l1/l2)",
                         description="Displacement per cycle of a grid of swimmers (one batch) under the quasi-"
                         "static triangle(1, 0, 1e-3), the dynamical regime of each, and the extrema.")
    ph.add_argument("scenario", nargs="?", help="scenario: its field, solver, [analysis] grid or swimmer grid "
                    "(default: the shipped phase-diagram, which --set overrides)")
    ph.add_argument("--resolution", metavar="N|NC,NL", help="grid points per axis (default 64)")
    ph.add_argument("--c-ratio", metavar="LO,HI", help="range of c1/c2 (default 0.1,2)")
    ph.add_argument("--l-ratio", metavar="LO,HI", help="range of l1/l2 (default 0.2,1)")
    ph.add_argument("--l2", type=float, help="rest length of spring 2 (default 25)")
    ph.add_argument("--c2", type=float, help="stiffness parameter of spring 2 (default 10)")
    ph.add_argument("--samples", type=int, help="samples per period to order the collapse events (default 2001)")
    ph.add_argument("--device", choices=DEVICES, help="where to integrate (default: solver.device, else $SWARM_DEVICE, else cpu)")
    add_threads(ph)
    _common(ph, scenario=True)
    add_cluster(ph)
    ph.set_defaults(func=phase_main)

    cu = asub.add_parser("curvature", help="configuration-space curvature f with swimmer loops",
                         description="f(x12, x23) = -d(alpha2/alpha3)/dx12 + d(alpha1/alpha3)/dx23 from the "
                         "mobility matrix (jax autodiff), the periodic loops of chosen swimmers over it, and the "
                         "check that the area integral of f over each loop equals its displacement per cycle.")
    cu.add_argument("scenario", nargs="?", help="scenario: its swimmers (loops), field and solver")
    cu.add_argument("--swimmer", action="append", default=[], metavar="L1,L2,C1,C2[,LMAX1,LMAX2]",
                    help="a swimmer design whose loop is drawn (repeatable; default: the paper's three regimes)")
    cu.add_argument("--points", type=int, help="grid points per axis of the map (default 200)")
    cu.add_argument("--x12", metavar="LO,HI", help="x12 range of the map (default: around the loops)")
    cu.add_argument("--x23", metavar="LO,HI", help="x23 range of the map")
    cu.add_argument("--max-loops", type=int, help="draw at most this many swimmers of a scenario (default 8)")
    cu.add_argument("--order", type=int, choices=(1, 3, 4, 6), help="mobility order (default: scenario or 6)")
    _common(cu, scenario=True)
    add_cluster(cu)
    cu.set_defaults(func=curvature_main)
    sweep.register(asub, _common)


def _stem(sc, default: str) -> str:
    return wf.output_stem(sc, default)[1]


def _quiet(msg: str):
    pass


def _log(args):
    return _quiet if args.no_progress else wf.say


BUILT_IN = {"phase-diagram": "phase-diagram"}  # the shipped scenario an analysis runs without one


def _scenario(args, analysis: str):
    """The scenario given, else (with --set) the analysis's built-in one, overridden: a key it
    does not have is refused like any unknown key."""
    if args.scenario:
        return load(args.scenario, args.overrides)
    if args.overrides:
        if analysis not in BUILT_IN:
            from ..errors import ScenarioError

            raise ScenarioError(f"--set: swarm analyze {analysis} has no built-in scenario to override; "
                                "give a SCENARIO file")
        return load(BUILT_IN[analysis], args.overrides)
    return None


def bifurcation_main(args) -> int:
    a = wf.bifurcation(args.eps, numbers(args.beta, tuple(range(1, 9)), "--beta"), args.stiffness)
    a.write(args.out, png=args.png, csv=args.csv)
    return emit(args, a)


def phase_main(args) -> int:
    sc = _scenario(args, "phase-diagram")
    with execution_of(args, sc, name=_stem(sc, "phase-diagram")) as ex:
        a = wf.phase_diagram(sc, resolution=counts(args.resolution, "--resolution"),
                             c_ratio=interval(args.c_ratio, "--c-ratio"), l_ratio=interval(args.l_ratio, "--l-ratio"),
                             l2=args.l2, c2=args.c2, samples=count(args.samples, "--samples", 3),
                             device=args.device, threads=args.threads,
                             progress=False if args.no_progress else None, log=_log(args), executor=ex)
        a.write(args.out, png=args.png, csv=args.csv, rrd=args.rrd, log=_log(args))
    return emit(args, a)


def curvature_main(args) -> int:
    sc = _scenario(args, "curvature")
    swimmers = [("swimmer " + text, numbers(text, (4, 6), f"--swimmer[{k}]")) for k, text in enumerate(args.swimmer)]
    with execution_of(args, sc, name=_stem(sc, "curvature")) as ex:
        a = wf.curvature(sc, swimmers=swimmers, points=count(args.points, "--points"),
                         x12=interval(args.x12, "--x12", 2.0), x23=interval(args.x23, "--x23", 2.0),
                         max_loops=count(args.max_loops, "--max-loops", 1), hydro_order=args.order, log=_log(args),
                         executor=ex)
        a.write(args.out, png=args.png, csv=args.csv, rrd=args.rrd)
    return emit(args, a)
