"""`swarm analyze`: the paper's analyses as commands that write data, figures and recordings.

    swarm analyze bifurcation --eps 0.75 [--json] [--png FILE] [--csv FILE]
    swarm analyze phase-diagram [SCENARIO] [--resolution N] [--json] [--png FILE] [--csv FILE] [--rrd FILE]
    swarm analyze curvature [SCENARIO] [--swimmer l1,l2,c1,c2 ...] [--json] [--png FILE] [--rrd FILE]

Results go to stdout (one JSON object with --json), progress to stderr."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..engine import resolve_device
from ..scenario import load
from .options import add_set


def _numbers(text: str, n: int | tuple, option: str, kind=float) -> list:
    try:
        vals = [kind(v) for v in str(text).split(",") if v.strip() != ""]
    except ValueError:
        raise ScenarioError(f"{option}: expected comma-separated numbers, got {text!r}") from None
    allowed = (n,) if isinstance(n, int) else n
    if len(vals) not in allowed or not all(np.isfinite(vals)):
        raise ScenarioError(f"{option}: expected {' or '.join(map(str, allowed))} finite numbers, got {text!r}")
    return vals


def _range(text, option: str, low: float = 0.0):
    if text is None:
        return None
    a, b = _numbers(text, 2, option)
    if not low < a < b:
        raise ScenarioError(f"{option}: need {low:g} < low < high, got {text!r}")
    return a, b


def _positive_int(v, option: str, least: int = 2):
    if v is not None and v < least:
        raise ScenarioError(f"{option}: must be a whole number >= {least}, got {v!r}")
    return v


def _emit(args, obj: dict, text: str):
    if args.json:
        json.dump(obj, sys.stdout, default=float)
        sys.stdout.write("\n")
    else:
        print(text)


def _say(msg: str):
    print(msg, file=sys.stderr, flush=True)


def _out_path(explicit, out_dir, default_dir, name: str):
    """--png / --csv / --rrd if given ('-' or 'none': do not write), else DIR/name."""
    if explicit is not None:
        return None if str(explicit).lower() in ("-", "none") else Path(explicit)
    return Path(out_dir or default_dir or "out") / name


def _analysis_spec(sc):
    from ..analysis.spec import AnalysisSpec

    return AnalysisSpec() if sc is None else sc.sections.get("analysis", AnalysisSpec())


def _headstart(sc) -> float:
    return 0.3 if sc is None else sc.run.headstart


def _solver_of(sc):
    """(tol, order, max_cycles, device, threads) from a scenario's [solver], or the defaults."""
    if sc is None:
        return 1e-6, 6, 20, None, None
    s = sc.settings
    return s.atol, s.order, s.max_cycles, s.device, s.threads


def _common(p, scenario: bool, rrd: bool = True):
    if scenario:
        add_set(p, "--set analysis.resolution=32")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    p.add_argument("--out", metavar="DIR", help="directory for the default output names (default: out)")
    p.add_argument("--png", metavar="FILE", help="figure path ('-' for none)")
    p.add_argument("--csv", metavar="FILE", help="table path ('-' for none)")
    if rrd:
        p.add_argument("--rrd", metavar="FILE", help="rerun recording path ('-' for none)")


def register(sub):
    p = sub.add_parser("analyze", help="bifurcations, phase diagrams and configuration-space curvature",
                       description="The paper's analyses: two-sphere bifurcations (Figs. 2, 3), the phase diagram "
                       "of the displacement per cycle and the configuration-space curvature (Fig. 4).")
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
    ph.add_argument("scenario", nargs="?", help="scenario: its field, solver, [analysis] grid or swimmer grid")
    ph.add_argument("--resolution", metavar="N|NC,NL", help="grid points per axis (default 64)")
    ph.add_argument("--c-ratio", metavar="LO,HI", help="range of c1/c2 (default 0.1,2)")
    ph.add_argument("--l-ratio", metavar="LO,HI", help="range of l1/l2 (default 0.2,1)")
    ph.add_argument("--l2", type=float, help="rest length of spring 2 (default 25)")
    ph.add_argument("--c2", type=float, help="stiffness parameter of spring 2 (default 10)")
    ph.add_argument("--samples", type=int, help="samples per period to order the collapse events (default 2001)")
    ph.add_argument("--device", choices=("cpu", "cuda", "auto"), help="where to integrate (default cpu)")
    ph.add_argument("--threads", type=int, help="CPU threads")
    _common(ph, scenario=True)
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
    cu.set_defaults(func=curvature_main)


# --- bifurcation -----------------------------------------------------------------------

def bifurcation_main(args) -> int:
    from ..analysis import bifurcation as bif
    from ..outputs.io import write_csv

    if not (np.isfinite(args.eps) and 0 < args.eps < 1):
        raise ScenarioError(f"--eps: the extensibility lmax/l must lie in (0, 1), got {args.eps!r}")
    betas = _numbers(args.beta, tuple(range(1, 9)), "--beta")
    if any(b < 0 for b in betas):
        raise ScenarioError(f"--beta: fields must be >= 0, got {args.beta!r}")
    if args.stiffness is not None and not (np.isfinite(args.stiffness) and args.stiffness > 0):
        raise ScenarioError(f"--stiffness: must be a positive number, got {args.stiffness!r}")
    png = _out_path(args.png, args.out, None, f"bifurcation-eps{args.eps:g}.png")
    csv = _out_path(args.csv, args.out, None, "bifurcation-locations.csv")

    result = bif.report(args.eps, betas, args.stiffness)
    b = bif.saddle_nodes(args.eps)
    files = {}
    if csv is not None:
        loc = bif.bifurcation_locations(np.linspace(bif.CUSP_EPS, 0.999, 400)[1:])
        write_csv(csv, loc.header, loc.rows())
        files["table"] = str(csv)
    if png is not None:
        from ..analysis.figures import bifurcation_figure

        bifurcation_figure(args.eps, betas, path=png)
        files["figure"] = str(png)
    result["files"] = files

    lines = [f"two spheres, eps = {args.eps:g}"]
    if b.hysteretic:
        lines += [f"  collapse at r = {b.collapse.r:.6g}, beta = {b.collapse.beta:.6g} (field rising)",
                  f"  detach   at r = {b.detach.r:.6g}, beta = {b.detach.beta:.6g} (field falling)"]
    else:
        lines.append(f"  no bifurcation: eps <= 1/sqrt(3) = {bif.CUSP_EPS:.6g}, no hysteresis")
    for e in result["equilibria"]:
        pts = ", ".join(f"r = {p['r']:.4g} ({'stable' if p['stable'] else 'unstable'})" for p in e["points"])
        lines.append(f"  beta = {e['beta']:g}: {pts}")
    if "field" in result:
        f = result["field"]
        lines.append(f"  spring with c = {f['c']:g}: collapses at h = {f['h_collapse']:.4g}, "
                     f"detaches at h = {f['h_detach']:.4g} (units of Hmax)")
    lines += [f"wrote {k}: {v}" for k, v in files.items()]
    _emit(args, result, "\n".join(lines))
    return 0


# --- phase diagram ---------------------------------------------------------------------

def phase_main(args) -> int:
    from ..analysis import phase
    from ..analysis.loops import quasi_static_field

    t_start = time.perf_counter()
    sc = load(args.scenario, args.overrides) if args.scenario else None
    spec = _analysis_spec(sc)
    res = _numbers(args.resolution, (1, 2), "--resolution", int) if args.resolution else None
    if res is not None:
        res = [_positive_int(n, "--resolution") for n in (res * 2 if len(res) == 1 else res)]
    c_range = _range(args.c_ratio, "--c-ratio") or spec.c_ratio
    l_range = _range(args.l_ratio, "--l-ratio") or spec.l_ratio
    resolution = tuple(res) if res else spec.resolution
    samples = _positive_int(args.samples, "--samples", 3) or spec.samples or 2001
    base = {k: getattr(args, k, None) or getattr(spec, k, None) or phase.PAPER_BASE[k] for k in ("l2", "c2", "lmin")}
    for k in ("l2", "c2"):
        if not base[k] > 0:
            raise ScenarioError(f"--{k}: must be positive, got {base[k]!r}")
    field = getattr(sc, "field", None) or quasi_static_field()
    tol, order, max_cycles, device, threads = _solver_of(sc)
    population = None
    grid_given = any(v is not None for v in (c_range, l_range, resolution, args.l2, args.c2, spec.l2, spec.c2))
    if sc is not None and sc.population is not None and not grid_given:
        try:
            phase.grid_of(sc.population)
            population = sc.population
        except ValueError as e:
            raise ScenarioError(f"{e} (or give the grid with [analysis] / --resolution)") from None
    else:
        c_range, l_range = c_range or phase.DEFAULT_C_RANGE, l_range or phase.DEFAULT_L_RANGE
        resolution = resolution or (64, 64)
        phase.grid_population(np.linspace(*c_range, 2), np.linspace(*l_range, 2), **base)  # validate designs
    if field.period is None:
        raise ScenarioError("field: the phase diagram needs a periodic field")
    device = resolve_device(args.device or device)
    name = getattr(sc, "name", None) or "phase-diagram"
    stem = name if name.endswith("phase-diagram") else f"{name}-phase-diagram"
    png, csv, rrd = (_out_path(getattr(args, k), args.out, None, f"{stem}.{k}") for k in ("png", "csv", "rrd"))

    n = population.size if population is not None else resolution[0] * resolution[1]
    _say(f"phase diagram: {n} swimmers, field {field.kind} (period {field.period:g}), order {order}, tol {tol:g}")
    pd = phase.phase_diagram(resolution or 64, c_range or phase.DEFAULT_C_RANGE, l_range or phase.DEFAULT_L_RANGE,
                             **base, population=population, field=field, samples=samples, tol=tol, order=order,
                             max_cycles=max_cycles, headstart=_headstart(sc),
                             device=device, threads=args.threads or threads, progress=None,
                             allow_unsafe=bool(getattr(sc, "allow_unsafe", False)))
    summary = pd.summary()
    files = {}
    if csv is not None:
        from ..outputs.io import write_csv

        write_csv(csv, pd.header, pd.rows())
        files["table"] = str(csv)
    if png is not None:
        from ..analysis.figures import phase_figure

        phase_figure(pd, png)
        files["figure"] = str(png)
    if rrd is not None:
        files["recording"] = _record_representatives(pd, rrd, summary, tol, order, device, threads,
                                                     getattr(sc, "name", None))
    summary.update({"scenario": name, "files": files, "elapsed_s": time.perf_counter() - t_start})
    _emit(args, summary, _phase_text(summary))
    return 0


def _record_representatives(pd, rrd, summary, tol, order, device, threads, scenario_name=None) -> str:
    """Record the diagram and the periodic cycles of the regime representatives."""
    from ..analysis.loops import periodic_cycles, refine_cycles
    from ..analysis.record import write_phase_recording

    reps = pd.representatives()
    idx = [int(pd.index[r["il"], r["ic"]]) for r in reps.values()]
    _say(f"recording the cycles of {len(idx)} representative swimmers")
    cyc = refine_cycles(periodic_cycles(pd.population[idx], pd.field, 2001, tol=tol, order=order, device=device,
                                        threads=threads, progress=False), tol=tol, order=order, device=device)
    write_phase_recording(rrd, pd, cyc, list(reps), summary=summary, scenario_name=scenario_name)
    return str(rrd)


def _phase_text(s: dict) -> str:
    g = s["grid"]
    lines = [f"phase diagram {s['scenario']}: {g['swimmers']} swimmers, c1/c2 in [{g['c_ratio'][0]:g}, "
             f"{g['c_ratio'][1]:g}] x {g['c_ratio'][2]}, l1/l2 in [{g['l_ratio'][0]:g}, {g['l_ratio'][1]:g}] x "
             f"{g['l_ratio'][2]}; {s['elapsed_s']:.1f} s"]
    for kind in ("max", "min"):
        e = s[kind]
        lines.append(f"  {kind}: displacement {e['displacement']:.5g} a per cycle ({e['displacement_um']:.4g} um) at "
                     f"c1/c2 = {e['c_ratio']:.4g}, l1/l2 = {e['l_ratio']:.4g} "
                     f"(l1 = {e['l1']:.4g}, c1 = {e['c1']:.4g}), {e['regime']}")
    for name, r in s["regimes"].items():
        lines.append(f"  regime {name!r}: e.g. c1/c2 = {r['c_ratio']:.4g}, l1/l2 = {r['l_ratio']:.4g}, "
                     f"displacement {r['displacement']:.4g}")
    lines.append("  cells per regime: " + ", ".join(f"{k} {v}" for k, v in s["regime_counts"].items()))
    lines.append("  status: " + ", ".join(f"{k} {v}" for k, v in s["status"].items()))
    lines += [f"wrote {k}: {v}" for k, v in s["files"].items()]
    return "\n".join(lines)


# --- curvature -------------------------------------------------------------------------

def curvature_main(args) -> int:
    from ..analysis import curvature as cv
    from ..analysis.loops import DEFAULT_LOOP_SWIMMERS, periodic_cycles, quasi_static_field, refine_cycles
    from ..population import Population

    t_start = time.perf_counter()
    sc = load(args.scenario, args.overrides) if args.scenario else None
    spec = _analysis_spec(sc)
    points = _positive_int(args.points, "--points") or spec.points or 200
    x12 = _range(args.x12, "--x12", 2.0) or spec.x12
    x23 = _range(args.x23, "--x23", 2.0) or spec.x23
    max_loops = _positive_int(args.max_loops, "--max-loops", 1) or spec.max_loops or 8
    tol, order, max_cycles, device, threads = _solver_of(sc)
    order = args.order or order
    if order not in (1, 3, 4, 6):
        raise ScenarioError(f"solver.order: the curvature needs hydrodynamic interaction (1, 3, 4 or 6), got {order}")
    designs, labels = [], []
    for k, text in enumerate(args.swimmer):
        v = _numbers(text, (4, 6), f"--swimmer[{k}]")
        designs.append(v + [None, None] if len(v) == 4 else v)
        labels.append("swimmer " + text)
    if designs:
        d = np.array([[np.nan if x is None else x for x in row] for row in designs], float)
        lmax = [None if np.isnan(d[:, j]).any() else d[:, j] for j in (4, 5)]
        pop = Population(d[:, 0], d[:, 1], d[:, 2], d[:, 3], *lmax, labels=labels)
    elif sc is not None and sc.population is not None:
        pop = sc.population[: max_loops]
        labels = [f"{_group_name(sc, i)}[{i}]" for i in range(pop.size)]
    else:
        labels = list(DEFAULT_LOOP_SWIMMERS)
        pop = Population(**{k: [d[k] for d in DEFAULT_LOOP_SWIMMERS.values()] for k in ("l1", "l2", "c1", "c2")})
    field = getattr(sc, "field", None) or quasi_static_field()
    if field.period is None:
        raise ScenarioError("field: loops need a periodic field")
    name = getattr(sc, "name", None) or "curvature"
    stem = name if name.endswith("curvature") else f"{name}-curvature"
    png, csv, rrd = (_out_path(getattr(args, k), args.out, None, f"{stem}.{k}") for k in ("png", "csv", "rrd"))

    _say(f"curvature: loops of {pop.size} swimmers under {field.kind} (period {field.period:g}), order {order}")
    device = resolve_device(device)
    cyc = periodic_cycles(pop, field, 2001, tol=tol, order=order, max_cycles=max_cycles, headstart=_headstart(sc),
                          device=device,
                          threads=threads, progress=False, allow_unsafe=bool(getattr(sc, "allow_unsafe", False)))
    cyc = refine_cycles(cyc, tol=tol, order=order, device=device, threads=threads,
                        allow_unsafe=bool(getattr(sc, "allow_unsafe", False)))
    swimmers = cv.loop_report(cyc, labels, order)
    ok = cyc.ok
    if x12 is None or x23 is None:
        lo = min(cyc.x12[:, ok].min(), cyc.x23[:, ok].min()) if ok.any() else 4.0
        hi = max(cyc.x12[:, ok].max(), cyc.x23[:, ok].max()) if ok.any() else 30.0
        pad = 0.05 * (hi - lo) + 0.5
        auto = (max(lo - pad, min(3.0, lo - 0.1)), hi + pad)  # f is not needed below the closest approach
        x12, x23 = x12 or auto, x23 or auto
    cmap = cv.curvature_map(x12, x23, points, order)
    result = {"scenario": name, "field": field.describe(), "order": order, "map": cmap.summary(),
              "swimmers": swimmers}
    files = {}
    if csv is not None:
        from ..outputs.io import write_csv

        X, Y = np.meshgrid(cmap.x12, cmap.x23, indexing="xy")
        write_csv(csv, ["x12", "x23", "f"], zip(X.ravel(), Y.ravel(), cmap.f.ravel()))
        files["table"] = str(csv)
    if png is not None:
        from ..analysis.figures import curvature_figure

        loops = [(f"{s['label']}: $\\Delta x_2$ = {s['displacement']:.3g}", cyc.loop(i))
                 for i, s in enumerate(swimmers) if cyc.ok[i]]
        curvature_figure(cmap, loops, png)
        files["figure"] = str(png)
    if rrd is not None:
        from ..analysis.record import write_cycles_recording

        write_cycles_recording(rrd, cyc, labels, summary=result, command="analyze curvature",
                               scenario_name=getattr(sc, "name", None), curvature=cmap)
        files["recording"] = str(rrd)
    result.update({"files": files, "elapsed_s": time.perf_counter() - t_start})
    lines = [f"curvature {name}: f on {points} x {points} over x12 in [{x12[0]:.3g}, {x12[1]:.3g}], x23 in "
             f"[{x23[0]:.3g}, {x23[1]:.3g}]: f from {cmap.f.min():.3g} to {cmap.f.max():.3g} per a; "
             f"{result['elapsed_s']:.1f} s"]
    for s in swimmers:
        extra = (f", area integral of f {s['area_integral']:.5g} ({100 * s['relative_difference']:+.2f} %), "
                 f"loop area {s['loop_area']:.4g}" if "area_integral" in s else "")
        lines.append(f"  {s['label']}: displacement {s['displacement']:.5g} per cycle{extra}")
    lines += [f"wrote {k}: {v}" for k, v in files.items()]
    _emit(args, result, "\n".join(lines))
    return 0


def _group_name(sc, i: int) -> str:
    try:
        return sc.group_of(i).name
    except (AttributeError, IndexError):
        return "swimmer"
