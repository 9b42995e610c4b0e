"""The analyses of `swarm analyze`: bifurcation, phase diagram, curvature.

Each is one function from a parsed scenario (or None: the paper's defaults) and options to a
result with `to_json()`, `text()` and `write(out_dir, ...)`. The scenario's [analysis]
section fills what the options leave open; its [solver] and [run] sections are its
`Settings`, passed unchanged to every engine run (the steady states, the sampled cycles,
their refinement and the recorded representatives).

    sc = swarm.scenario.load("scenarios/paper-triangle-optimum.toml")
    a = curvature(sc, points=100)
    a.write("out")              # out/<name>-curvature.png, .csv, .rrd
    print(a.text())
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field as dc_field
from pathlib import Path

import numpy as np

from ..engine import takes_executor
from ..errors import ScenarioError
from ..limits import BYTES_PER_SAMPLE, BYTES_PER_SWIMMER, check_product
from ..outputs.io import Outputs
from ..outputs.tables import plural
from ..solve import DEFAULT_SETTINGS, Settings

DEFAULT_BETAS = (0.15, 0.25, 0.3)


def say(msg: str):
    print(msg, file=sys.stderr, flush=True)


def analysis_spec(sc):
    """The scenario's [analysis] section (all keys unset without a scenario or section)."""
    from ..analysis.spec import AnalysisSpec

    return AnalysisSpec() if sc is None else sc.sections.get("analysis", AnalysisSpec())


def settings_of(sc) -> Settings:
    """The scenario's Settings ([solver] + [run] headstart), or the defaults without one."""
    return DEFAULT_SETTINGS if sc is None else sc.settings


def output_path(explicit, out_dir, name: str) -> Path | None:
    """`explicit` if given ('-' or 'none': do not write), else OUT_DIR/name (default out/)."""
    if explicit is not None:
        return None if str(explicit).lower() in ("-", "none") else Path(explicit)
    return Path(out_dir or "out") / name


def output_stem(sc, default: str) -> tuple[str, str]:
    """(name, output stem) of an analysis of `sc`."""
    name = getattr(sc, "name", None) or default
    return name, (name if name.endswith(default) else f"{name}-{default}")


def _group_name(sc, i: int) -> str:
    try:
        return sc.group_of(i).name
    except (AttributeError, IndexError):
        return "swimmer"


def _wrote(files: dict) -> list[str]:
    return [f"wrote {k}: {v}" for k, v in files.items()]


# --- bifurcation -----------------------------------------------------------------------

@dataclass
class BifurcationAnalysis:
    """Two-sphere equilibria for the fields `betas` and the saddle-node bifurcations at `eps`."""

    eps: float
    betas: list
    stiffness: float | None
    report: dict
    files: dict = dc_field(default_factory=dict)

    def to_json(self) -> dict:
        return {**self.report, "files": self.files}

    def write(self, out_dir=None, *, png=None, csv=None) -> dict:
        """The figure (OUT/bifurcation-eps<eps>.png) and the bifurcation locations against eps
        (OUT/bifurcation-locations.csv); png/csv: explicit paths, '-' for none."""
        csv = output_path(csv, out_dir, "bifurcation-locations.csv")
        png = output_path(png, out_dir, f"bifurcation-eps{self.eps:g}.png")
        with Outputs([p for p in (csv, png) if p is not None]):  # all of them or none
            self._write(csv, png)
        return self.files

    def _write(self, csv, png):
        from ..analysis import bifurcation as bif
        from ..outputs.tables import write_csv

        if csv is not None:
            loc = bif.bifurcation_locations(np.linspace(bif.CUSP_EPS, 0.999, 400)[1:])
            write_csv(csv, loc.header, loc.rows())
            self.files["table"] = str(csv)
        if png is not None:
            from ..analysis.figures import bifurcation_figure

            bifurcation_figure(self.eps, self.betas, path=png)
            self.files["figure"] = str(png)
        return self.files

    def text(self) -> str:
        from ..analysis import bifurcation as bif

        b = bif.saddle_nodes(self.eps)
        lines = [f"two spheres, eps = {self.eps:g}"]
        if b.hysteretic:
            lines += [f"  collapse at r = {b.collapse.r:.6g}, beta = {b.collapse.beta:.6g} (field rising)",
                      f"  detach   at r = {b.detach.r:.6g}, beta = {b.detach.beta:.6g} (field falling)"]
        else:
            lines.append(f"  no bifurcation: eps <= 1/sqrt(3) = {bif.CUSP_EPS:.6g}, no hysteresis")
        for e in self.report["equilibria"]:
            pts = ", ".join(f"r = {p['r']:.4g} ({'stable' if p['stable'] else 'unstable'})" for p in e["points"])
            lines.append(f"  beta = {e['beta']:g}: {pts}")
        if "field" in self.report:
            f = self.report["field"]
            lines.append(f"  spring with c = {f['c']:g}: collapses at h = {f['h_collapse']:.4g}, "
                         f"detaches at h = {f['h_detach']:.4g} (units of Hmax)")
        return "\n".join(lines + _wrote(self.files))


def bifurcation(eps: float, betas=DEFAULT_BETAS, stiffness: float | None = None) -> BifurcationAnalysis:
    """Equilibria of U2 at the fields `betas`, the collapse and detach bifurcations at `eps`
    and, with `stiffness` C, the swimmer fields h = beta sqrt(C) of a spring with c = C."""
    from ..analysis import bifurcation as bif

    if not (np.isfinite(eps) and 0 < eps < 1):
        raise ScenarioError(f"--eps: the extensibility lmax/l must lie in (0, 1), got {eps!r}")
    betas = [float(b) for b in betas]
    if not 1 <= len(betas) <= 8 or any(not np.isfinite(b) or b < 0 for b in betas):
        raise ScenarioError(f"--beta: 1 to 8 fields, each >= 0, got {betas!r}")
    if stiffness is not None and not (np.isfinite(stiffness) and stiffness > 0):
        raise ScenarioError(f"--stiffness: must be a positive number, got {stiffness!r}")
    return BifurcationAnalysis(eps, betas, stiffness, bif.report(eps, betas, stiffness))


# --- phase diagram ---------------------------------------------------------------------

@dataclass
class PhaseDiagramAnalysis:
    """The phase diagram of a scenario (or of the paper's grid) and how it was run."""

    name: str
    stem: str
    diagram: object  # analysis.phase.PhaseDiagram
    settings: Settings
    elapsed_s: float
    files: dict = dc_field(default_factory=dict)
    _summary: dict | None = None

    def summary(self) -> dict:
        if self._summary is None:
            self._summary = self.diagram.summary()
        return self._summary

    def to_json(self) -> dict:
        return {**self.summary(), "scenario": self.name, "files": self.files, "elapsed_s": self.elapsed_s}

    def write(self, out_dir=None, *, png=None, csv=None, rrd=None, log=say) -> dict:
        """OUT/<name>-phase-diagram.csv (every cell), .png (the map) and .rrd (the periodic
        cycles of one representative swimmer per regime, integrated again with the same
        settings); each may be an explicit path, '-' for none."""
        t0 = time.perf_counter()
        pd, files = self.diagram, self.files
        png, csv, rrd = (output_path(p, out_dir, f"{self.stem}.{k}") for k, p in
                         (("png", png), ("csv", csv), ("rrd", rrd)))
        with Outputs([p for p in (png, csv, rrd) if p is not None]):  # all of them or none
            if csv is not None:
                from ..outputs.tables import write_csv

                write_csv(csv, pd.header, pd.rows())
                files["table"] = str(csv)
            if png is not None:
                from ..analysis.figures import phase_figure

                phase_figure(pd, png)
                files["figure"] = str(png)
            if rrd is not None:
                files["recording"] = self._record_representatives(rrd, log)
        self.elapsed_s += time.perf_counter() - t0
        return files

    def _record_representatives(self, rrd, log) -> str:
        from ..analysis.loops import periodic_cycles, refine_cycles
        from ..outputs.recording.analysis import write_phase_recording

        pd = self.diagram
        reps = pd.representatives()
        idx = [int(pd.index[r["il"], r["ic"]]) for r in reps.values()]
        log(f"recording the cycles of {len(idx)} representative swimmers")
        cyc = refine_cycles(periodic_cycles(pd.population[idx], pd.field, 2001, settings=self.settings,
                                            progress=False), settings=self.settings)
        write_phase_recording(rrd, pd, cyc, list(reps), summary=self.summary(),
                              scenario_name=None if self.name == "phase-diagram" else self.name)
        return str(rrd)

    def text(self) -> str:
        s = self.to_json()
        g = s["grid"]
        of = "" if s["scenario"] == "phase-diagram" else f" of {s['scenario']}"
        lines = [f"phase diagram{of}: {plural(g['swimmers'], 'swimmer')}, c1/c2 in [{g['c_ratio'][0]:g}, "
                 f"{g['c_ratio'][1]:g}] x {g['c_ratio'][2]}, l1/l2 in [{g['l_ratio'][0]:g}, {g['l_ratio'][1]:g}] x "
                 f"{g['l_ratio'][2]}; {s['elapsed_s']:.1f} s"]
        for kind in ("max", "min"):
            e = s[kind]
            lines.append(f"  {kind}: displacement {e['displacement']:.5g} a per cycle ({e['displacement_um']:.4g} um) "
                         f"at c1/c2 = {e['c_ratio']:.4g}, l1/l2 = {e['l_ratio']:.4g} "
                         f"(l1 = {e['l1']:.4g}, c1 = {e['c1']:.4g}), {e['regime']}")
        for name, r in s["regimes"].items():
            lines.append(f"  regime {name!r}: e.g. c1/c2 = {r['c_ratio']:.4g}, l1/l2 = {r['l_ratio']:.4g}, "
                         f"displacement {r['displacement']:.4g} a per cycle")
        lines.append("  cells per regime: " + ", ".join(f"{k} {v}" for k, v in s["regime_counts"].items()))
        lines.append("  status: " + ", ".join(f"{k} {v}" for k, v in s["status"].items()))
        return "\n".join(lines + _wrote(self.files))


@takes_executor
def phase_diagram(sc=None, *, resolution: tuple[int, int] | None = None, c_ratio=None, l_ratio=None,
                  l2: float | None = None, c2: float | None = None, samples: int | None = None,
                  device: str | None = None, threads: int | None = None, progress=None,
                  log=say) -> PhaseDiagramAnalysis:
    """Displacement per cycle and regime over (c1/c2, l1/l2). The grid: the options, else the
    scenario's [analysis] section, else its swimmers when they form a grid over c1/c2 x
    l1/l2, else the paper's (0.1..2 x 0.2..1, 64 x 64). The field: the scenario's, else the
    quasi-static triangle(1, 0, 1e-3). device/threads override the scenario's solver."""
    from ..analysis import phase
    from ..analysis.loops import quasi_static_field

    t_start = time.perf_counter()
    spec = analysis_spec(sc)
    c_range = c_ratio or spec.c_ratio
    l_range = l_ratio or spec.l_ratio
    resolution_key = "--resolution" if resolution else "analysis.resolution"
    resolution = tuple(resolution) if resolution else spec.resolution
    samples_key = "--samples" if samples else "analysis.samples"
    samples = samples or spec.samples or 2001
    check_product([samples, phase.MIN_CHUNK], f"{samples_key}: samples per period x the {phase.MIN_CHUNK} "
                  "swimmers integrated together at least", BYTES_PER_SAMPLE, "fewer samples")
    options = {"l2": l2, "c2": c2}
    base = {k: options.get(k) or getattr(spec, k, None) or phase.PAPER_BASE[k] for k in ("l2", "c2", "lmin")}
    for k in ("l2", "c2"):
        if not base[k] > 0:
            raise ScenarioError(f"--{k}: must be positive, got {base[k]!r}")
    field = getattr(sc, "field", None) or quasi_static_field()
    settings = settings_of(sc).with_(device=device, threads=threads)
    population = None
    grid_given = any(v is not None for v in (c_range, l_range, resolution, l2, c2, spec.l2, spec.c2))
    if sc is not None and sc.population is not None and not grid_given:
        try:
            phase.grid_of(sc.population)
            population = sc.population
        except ValueError as e:
            raise ScenarioError(f"{e} (or give the grid with [analysis] / --resolution)") from None
    else:
        c_range, l_range = c_range or phase.DEFAULT_C_RANGE, l_range or phase.DEFAULT_L_RANGE
        resolution = resolution or (64, 64)
        check_product(resolution, f"{resolution_key}: grid points", BYTES_PER_SWIMMER, "a coarser grid")
        phase.grid_population(np.linspace(*c_range, 2), np.linspace(*l_range, 2), **base)  # validate designs
    if field.period is None:
        raise ScenarioError("field: the phase diagram needs a periodic field")
    from ..engine import resolve_device

    resolve_device(settings.device)  # a missing device fails before any work
    name, stem = output_stem(sc, "phase-diagram")
    n = population.size if population is not None else resolution[0] * resolution[1]
    log(f"phase diagram: {plural(n, 'swimmer')}, field {field.kind} (period {field.period:g}), order {settings.hydro_order}, "
        f"tol {settings.atol:g}")
    pd = phase.phase_diagram(resolution or 64, c_range or phase.DEFAULT_C_RANGE, l_range or phase.DEFAULT_L_RANGE,
                             **base, population=population, field=field, samples=samples, settings=settings,
                             progress=progress, allow_unsafe=bool(getattr(sc, "allow_unsafe", False)),
                             **({} if sc is None else {"units": sc.units}))
    return PhaseDiagramAnalysis(name, stem, pd, settings, time.perf_counter() - t_start)


# --- curvature -------------------------------------------------------------------------

@dataclass
class CurvatureAnalysis:
    """The curvature map f(x12, x23) and the periodic loops of the swimmers over it."""

    name: str
    stem: str
    cmap: object  # analysis.curvature.CurvatureMap
    cycles: object  # analysis.loops.Cycles
    labels: list
    swimmers: list  # analysis.curvature.loop_report rows
    settings: Settings
    elapsed_s: float
    files: dict = dc_field(default_factory=dict)
    units: object = None  # the scenario's swarm.Units (the recording's seconds); None: no scenario, the defaults

    def summary(self) -> dict:
        return {"scenario": self.name, "field": self.cycles.field.describe(), "order": self.settings.hydro_order,
                "map": self.cmap.summary(), "swimmers": self.swimmers}

    def to_json(self) -> dict:
        return {**self.summary(), "files": self.files, "elapsed_s": self.elapsed_s}

    def write(self, out_dir=None, *, png=None, csv=None, rrd=None) -> dict:
        """OUT/<name>-curvature.csv (the map), .png (map and loops), .rrd (the loops over
        time); each may be an explicit path, '-' for none."""
        t0 = time.perf_counter()
        cmap, cyc, files = self.cmap, self.cycles, self.files
        png, csv, rrd = (output_path(p, out_dir, f"{self.stem}.{k}") for k, p in
                         (("png", png), ("csv", csv), ("rrd", rrd)))
        with Outputs([p for p in (png, csv, rrd) if p is not None]):  # all of them or none
            if csv is not None:
                from ..outputs.tables import write_csv

                X, Y = np.meshgrid(cmap.x12, cmap.x23, indexing="xy")
                write_csv(csv, ["x12", "x23", "f"], zip(X.ravel(), Y.ravel(), cmap.f.ravel()))
                files["table"] = str(csv)
            if png is not None:
                from ..analysis.figures import curvature_figure

                loops = [(f"{s['label']}: $\\Delta x_2$ = {s['displacement']:.3g}", cyc.loop(i))
                         for i, s in enumerate(self.swimmers) if cyc.ok[i]]
                curvature_figure(cmap, loops, png)
                files["figure"] = str(png)
            if rrd is not None:
                from ..outputs.recording.analysis import write_cycles_recording

                write_cycles_recording(rrd, cyc, self.labels, summary=self.summary(), command="analyze curvature",
                                       scenario_name=None if self.name == "curvature" else self.name, curvature=cmap,
                                       **({} if self.units is None else {"units": self.units}))
                files["recording"] = str(rrd)
        self.elapsed_s += time.perf_counter() - t0
        return files

    def text(self) -> str:
        c = self.cmap
        x12, x23 = (float(c.x12[0]), float(c.x12[-1])), (float(c.x23[0]), float(c.x23[-1]))
        of = "" if self.name == "curvature" else f" of {self.name}"
        lines = [f"curvature{of}: f on {c.x12.size} x {c.x23.size} over x12 in [{x12[0]:.3g}, {x12[1]:.3g}], "
                 f"x23 in [{x23[0]:.3g}, {x23[1]:.3g}]: f from {c.f.min():.3g} to {c.f.max():.3g} per a; "
                 f"{self.elapsed_s:.1f} s"]
        for s in self.swimmers:
            extra = (f", area integral of f {s['area_integral']:.5g} ({100 * s['relative_difference']:+.2f} %), "
                     f"loop area {s['loop_area']:.4g}" if "area_integral" in s else "")
            lines.append(f"  {s['label']}: displacement {s['displacement']:.5g} a per cycle{extra}")
        return "\n".join(lines + _wrote(self.files))


@takes_executor
def curvature(sc=None, *, swimmers=None, points: int | None = None, x12=None, x23=None,
              max_loops: int | None = None, hydro_order: int | None = None, log=say) -> CurvatureAnalysis:
    """The configuration-space curvature f over (x12, x23) and the loops of the swimmers:
    `swimmers` [(label, [l1, l2, c1, c2(, lmax1, lmax2)]), ...], else the scenario's first
    `max_loops` swimmers, else one swimmer of each of the paper's three regimes. The map
    covers x12 / x23 (default: around the loops). hydro_order overrides solver.order."""
    from ..analysis import curvature as cv
    from ..analysis.loops import DEFAULT_LOOP_SWIMMERS, periodic_cycles, quasi_static_field, refine_cycles
    from ..population import REQUIRED_PARAMS, Population

    t_start = time.perf_counter()
    spec = analysis_spec(sc)
    points_key = "--points" if points else "analysis.points"
    points = points or spec.points or 200
    check_product([points, points], f"{points_key}: the curvature map's grid points", cv.BYTES_PER_POINT,
                  "fewer points")
    x12, x23 = x12 or spec.x12, x23 or spec.x23
    max_loops = max_loops or spec.max_loops or 8
    settings = settings_of(sc).with_(hydro_order=hydro_order)
    if settings.hydro_order not in (1, 3, 4, 6):
        raise ScenarioError(f"solver.order: the curvature needs hydrodynamic interaction (1, 3, 4 or 6), "
                            f"got {settings.hydro_order}")
    if swimmers:
        labels = [label for label, _ in swimmers]
        d = np.array([list(v) + [np.nan] * (6 - len(v)) for _, v in swimmers], float)
        lmax = [None if np.isnan(d[:, j]).any() else d[:, j] for j in (4, 5)]
        pop = Population(d[:, 0], d[:, 1], d[:, 2], d[:, 3], *lmax, labels=labels)
    elif sc is not None and sc.population is not None:
        pop = sc.population[: max_loops]
        labels = [f"{_group_name(sc, i)}[{i}]" for i in range(pop.size)]
    else:
        labels = list(DEFAULT_LOOP_SWIMMERS)
        pop = Population(**{k: [d[k] for d in DEFAULT_LOOP_SWIMMERS.values()] for k in REQUIRED_PARAMS})
    field = getattr(sc, "field", None) or quasi_static_field()
    if field.period is None:
        raise ScenarioError("field: loops need a periodic field")
    name, stem = output_stem(sc, "curvature")
    log(f"curvature: loops of {plural(pop.size, 'swimmer')} under {field.kind} (period {field.period:g}), "
        f"order {settings.hydro_order}")
    unsafe = bool(getattr(sc, "allow_unsafe", False))
    cyc = periodic_cycles(pop, field, 2001, settings=settings, progress=False, allow_unsafe=unsafe)
    cyc = refine_cycles(cyc, settings=settings, allow_unsafe=unsafe)
    rows = cv.loop_report(cyc, labels, settings.hydro_order)
    ok = cyc.ok
    if x12 is None or x23 is None:
        lo = min(cyc.x12[:, ok].min(), cyc.x23[:, ok].min()) if ok.any() else 4.0
        hi = max(cyc.x12[:, ok].max(), cyc.x23[:, ok].max()) if ok.any() else 30.0
        pad = 0.05 * (hi - lo) + 0.5
        auto = (max(lo - pad, min(3.0, lo - 0.1)), hi + pad)  # f is not needed below the closest approach
        x12, x23 = x12 or auto, x23 or auto
    cmap = cv.curvature_map(x12, x23, points, settings.hydro_order)
    return CurvatureAnalysis(name, stem, cmap, cyc, labels, rows, settings, time.perf_counter() - t_start,
                             units=getattr(sc, "units", None))


# --- sweep -----------------------------------------------------------------------------

@dataclass
class SweepAnalysis:
    """The steady-state speed of a scenario's groups at every value of one key (swarm.analysis.sweep)."""

    name: str
    sweep: object  # swarm.analysis.sweep.Sweep
    elapsed_s: float
    files: dict = dc_field(default_factory=dict)

    def to_json(self) -> dict:
        return {"scenario": self.name, "key": self.sweep.key, "unit": self.sweep.unit, "values": self.sweep.values.tolist(),
                "rows": self.sweep.rows(), "elapsed_s": self.elapsed_s, "files": self.files}

    def write(self, out_dir=None, *, png=None, csv=None) -> dict:
        """The table (OUT/<name>-sweep.csv) and the figure (OUT/<name>-sweep.png); png/csv:
        explicit paths, '-' for none."""
        stem = output_stem(self, "sweep")[1]
        csv = output_path(csv, out_dir, f"{stem}.csv")
        png = output_path(png, out_dir, f"{stem}.png")
        with Outputs([p for p in (csv, png) if p is not None]):  # all of them or none
            if csv is not None:
                from ..outputs.tables import write_csv

                rows = self.sweep.rows()
                write_csv(csv, list(rows[0]), [list(r.values()) for r in rows])
                self.files["table"] = str(csv)
            if png is not None:
                from ..analysis.figures import sweep_figure

                sweep_figure(self.sweep, png, title=f"{self.name}: velocity against {self.sweep.key}")
                self.files["figure"] = str(png)
        return self.files

    def text(self) -> str:
        from ..outputs.tables import text_table

        s = self.sweep
        unit = f" ({s.unit})" if s.unit else ""
        lines = [f"{self.name}: steady-state velocity at {plural(s.values.size, 'value')} of {s.key}{unit}; "
                 f"ran in {self.elapsed_s:.2f} s"]
        rows = [[f"{r[s.key]:.6g}", r["group"], f"{r['ok']}/{r['swimmers']}", f"{r['velocity']:.5g}",
                 f"{r['velocity_um_s']:.4g}", f"{r['period']:.5g}", f"{r['frequency_hz']:.4g}"] for r in s.rows()]
        lines += text_table([s.key, "group", "ok", "velocity", "um/s", "period", "Hz"], rows, right=True)
        lines.append("velocity: mean over the ok swimmers in a/tau and um/s; period in tau, frequency in Hz")
        return "\n".join(lines + _wrote(self.files))


@takes_executor
def sweep(sc, key: str, values, *, device: str | None = None, progress: bool | None = None,
          executor=None) -> SweepAnalysis:
    """The steady-state velocity of `sc`'s swimmers at every value of `key` (see
    swarm.analysis.sweep); its [solver] settings, on `device` when given."""
    from ..analysis.sweep import run_sweep
    from ..scenario import from_dict

    if sc is None:
        raise ScenarioError("sweep: give a SCENARIO file (its swimmers and field are swept)")
    start = time.perf_counter()
    s = run_sweep(sc, key, values, from_dict, device=device, progress=progress, executor=executor)
    return SweepAnalysis(sc.name, s, time.perf_counter() - start)
