"""Rerun recordings (.rrd) of the analyses, written by the same recording writer as `swarm run`
(beads and springs, field, displacement, configuration-space loops; one group per swimmer,
coloured by its regime), extended with the analysis's own views:

- `swarm analyze phase-diagram`: the diagram itself (/diagram: one cell per swimmer of the
  grid over (c1/c2, l1/l2) coloured by the displacement per cycle, hovering a cell gives its
  values, axes, colour bar and the representatives of the regimes), opened in front of the
  configuration space, and the cycles of the representatives;
- `swarm analyze curvature`: ln f under the loops in the configuration-space view
  (/config/curvature, hovering gives x12, x23, f);
- both: the analysis result as an "Analysis" tab (/analysis/summary)."""

from __future__ import annotations

import json

import numpy as np

from ...engine import Trajectory
from ...units import DEFAULT_UNITS, Units
from .. import palette

DIAGRAM = "/diagram"
CURVATURE = "/config/curvature"


def write_cycles_recording(path, cycles, labels, *, summary: dict | None = None,
                           max_samples: int = 20_000, units: Units = DEFAULT_UNITS,
                           command: str = "analyze", scenario_name: str | None = None,
                           curvature=None, extra_log=None, side_views=()) -> dict:
    """Write the cycles of every swimmer in `cycles` (labels: one per swimmer, each its own
    group) to `path` atomically; at most `max_samples` samples (evenly decimated, last
    kept). `curvature` (a CurvatureMap) is drawn under the loops; extra_log(rec) and
    side_views add more. Returns {"path", "swimmers", "samples"}."""
    import rerun.blueprint as rrb

    from . import write_recording
    from .stream import markdown

    labels = [str(s) for s in labels]
    n = cycles.x.shape[1]
    if len(labels) != n:
        raise ValueError(f"labels: {len(labels)} labels for {n} swimmers")
    traj = Trajectory(t=cycles.t, x=cycles.x, status=cycles.status, final_x=cycles.x[-1],
                      steps=np.zeros(n, np.int32), units=units)
    views = []
    text = None if summary is None else json.dumps(summary, indent=2, default=float)
    if text is not None:
        views.append(rrb.TextDocumentView(origin="/analysis/summary", name="Analysis"))

    def log_more(rec):
        if text is not None:
            rec.log("/analysis/summary", markdown(f"```json\n{text}\n```\n"), static=True)
        if curvature is not None:
            log_curvature(rec, curvature)
        if extra_log is not None:
            extra_log(rec)

    s = write_recording(path, traj, cycles.population, cycles.field,
                        groups=[(label, slice(i, i + 1)) for i, label in enumerate(labels)],
                        mode="simulate", max_samples=max_samples, extra_log=log_more, extra_views=views,
                        side_views=side_views, command=command, scenario_name=scenario_name)
    return {"path": str(path), "swimmers": n, "samples": int(s.samples.size)}


# --- phase diagram ---------------------------------------------------------------------

def _diverging(values, lo: float, hi: float):
    """values -> [0, 1], 0.5 at zero (as matplotlib's TwoSlopeNorm(0, lo, hi))."""
    v = np.asarray(values, dtype=float)
    lo, hi = min(lo, -1e-12), max(hi, 1e-12)
    return np.where(v >= 0, 0.5 + 0.5 * v / hi, 0.5 - 0.5 * v / lo)


def diagram_geometry(pd) -> tuple[float, tuple[float, float, float, float]]:
    """(sy, bounds): the l1/l2 axis is drawn scaled by sy so that the diagram is square;
    bounds (xmin, xmax, ymin, ymax) of everything drawn (axes labels and colour bar included)."""
    cw = float(pd.c_ratio[-1] - pd.c_ratio[0]) or 1.0
    lw = float(pd.l_ratio[-1] - pd.l_ratio[0]) or 1.0
    sy = cw / lw
    y0, y1 = pd.l_ratio[0] * sy, pd.l_ratio[-1] * sy
    return sy, (pd.c_ratio[0] - 0.12 * cw, pd.c_ratio[-1] + 0.22 * cw, y0 - 0.24 * cw, y1 + 0.1 * cw)


def log_phase_diagram(rec, pd):
    """The diagram under /diagram (see the module docstring)."""
    from . import maps

    d = np.where(np.isfinite(pd.displacement), pd.displacement, np.nan)
    lo, hi = float(np.nanmin(d)), float(np.nanmax(d))
    rgb = palette.colormap_rgb(palette.DISPLACEMENT_CMAP, _diverging(d, lo, hi))
    um = pd.units.length_um(1.0)
    labels = [f"c1/c2 = {pd.c_ratio[ic]:.4g}, l1/l2 = {pd.l_ratio[il]:.4g}: Δx2 = {d[il, ic]:.4g} a per cycle "
              f"({d[il, ic] * um:.3g} µm), {pd.point(il, ic)['regime']}"
              for il in range(pd.l_ratio.size) for ic in range(pd.c_ratio.size)]
    sy, (x0, x1, _, _) = diagram_geometry(pd)
    maps.log_cells(rec, f"{DIAGRAM}/cells", pd.c_ratio, pd.l_ratio, rgb, labels, sy=sy)
    xe, ye = maps.cell_edges(pd.c_ratio), maps.cell_edges(pd.l_ratio)
    maps.log_frame(rec, f"{DIAGRAM}/frame", (xe[0], xe[-1]), (ye[0], ye[-1]),
                   "stiffness ratio c1/c2", "rest-length ratio l1/l2", sy=sy, z=0.001,
                   xticks=np.linspace(pd.c_ratio[0], pd.c_ratio[-1], 4), yticks=np.linspace(pd.l_ratio[0], pd.l_ratio[-1], 4))
    cw = xe[-1] - xe[0]
    maps.log_colorbar(rec, f"{DIAGRAM}/colorbar", palette.DISPLACEMENT_CMAP, d, lambda v: _diverging(v, lo, hi),
                      "Δx2 per cycle (a)", x=xe[-1] + 0.05 * cw, y0=ye[0] * sy, y1=ye[-1] * sy, width=0.04 * cw)
    reps = pd.representatives()
    names = list(reps)
    if names:  # the representatives (their cycles play in the other views), named in a legend below
        colors = [palette.REGIMES.get(k, palette.AXES) for k in names]
        maps.log_markers(rec, f"{DIAGRAM}/regimes", [(reps[k]["c_ratio"], reps[k]["l_ratio"] * sy) for k in names],
                         colors, [f"{k}: Δx2 = {reps[k]['displacement']:.3g}" for k in names], radius=0.018 * cw,
                         z=0.002, show_labels=False)
        below = ye[0] * sy - 0.18 * cw  # under the c1/c2 axis name
        maps.log_markers(rec, f"{DIAGRAM}/legend", [(xe[0] + (0.05 + 0.42 * i) * cw, below) for i in range(len(names))],
                         colors, names, radius=0.018 * cw, z=0.002)


def diagram_view(pd):
    import rerun.blueprint as rrb

    from .blueprint import top_down_eye

    _, bounds = diagram_geometry(pd)
    return rrb.Spatial3DView(origin=DIAGRAM, name="Phase diagram: Δx2 per cycle over (c1/c2, l1/l2)",
                             eye_controls=top_down_eye(*bounds, aspect=1.3), background=[250, 250, 250],
                             line_grid=rrb.LineGrid3D(visible=False))


def write_phase_recording(path, pd, cycles, labels, *, summary: dict | None = None,
                          scenario_name: str | None = None) -> dict:
    """The phase diagram (in front) and the cycles of its representative swimmers."""
    return write_cycles_recording(path, cycles, labels, summary=summary, units=pd.units,
                                  command="analyze phase-diagram", scenario_name=scenario_name,
                                  extra_log=lambda rec: log_phase_diagram(rec, pd), side_views=[diagram_view(pd)])


# --- curvature -------------------------------------------------------------------------

def log_curvature(rec, cmap, z: float = -0.02):
    """ln f of a CurvatureMap as cells under the configuration-space loops."""
    from . import maps

    with np.errstate(divide="ignore", invalid="ignore"):
        lf = np.log(np.where(cmap.f > 0, cmap.f, np.nan))
    lo, hi = float(np.nanmin(lf)), float(np.nanmax(lf))
    norm = (lambda v: (np.asarray(v) - lo) / (hi - lo)) if hi > lo else (lambda v: np.zeros_like(np.asarray(v)))
    rgb = palette.colormap_rgb(palette.CURVATURE_CMAP, norm(lf))
    labels = [f"x12 = {cmap.x12[i]:.4g}, x23 = {cmap.x23[j]:.4g}: f = {cmap.f[j, i]:.4g} per a (ln f = {lf[j, i]:.3g})"
              for j in range(cmap.x23.size) for i in range(cmap.x12.size)]
    maps.log_cells(rec, f"{CURVATURE}/cells", cmap.x12, cmap.x23, rgb, labels, z=z)
    xe, ye = maps.cell_edges(cmap.x12), maps.cell_edges(cmap.x23)
    w = xe[-1] - xe[0]
    maps.log_colorbar(rec, f"{CURVATURE}/colorbar", palette.CURVATURE_CMAP, lf, norm, "ln f",
                      x=xe[-1] + 0.03 * w, y0=ye[0], y1=ye[-1], width=0.03 * w, z=z)
