"""Write a simulated swarm to a rerun recording (.rrd), column by column."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from ..io import written_file
from ...model import shape
from ...status import Status, status_counts, status_labels
from .. import figure_style, palette
from ..tables import plural
from . import blueprint
from .layout import (DEFAULT_MAX_SAMPLES, DEFAULT_MAX_SWIMMERS, clean_positions, lay_out, resolve_groups,
                     select_samples, select_swimmers)
from .stream import markdown, open_stream, scenario_document, title as recording_title
from .timelines import Timelines

SPRING_RADIUS = 0.35
TIME_ENTITY = "/run/time"
RUN_TABLE_ROWS = 50  # groups listed in the Run tab (the rest are counted)


class _Writer:
    """Static data first, then the columns: static components logged with `log` go through
    rerun's batcher, columns do not, so the columns are held back until the statics are
    flushed and a viewer opening the file finds colours, names and texts at once."""

    def __init__(self, rec):
        self.rec, self.pending = rec, []

    def static(self, entity: str, data):
        self.rec.log(entity, data, static=True)

    def columns(self, entity: str, times, columns):
        self.pending.append((entity, times, columns))

    def send_pending(self):
        self.rec.flush()
        for entity, times, columns in self.pending:
            self.rec.send_columns(entity, times, columns)
        self.pending.clear()


@dataclass
class RecordingSummary:
    """What write_recording wrote: the population indices of the logged swimmers (in lane
    order), the indices of the logged samples, the decimation stride, size and time taken."""

    path: Path
    swimmers: np.ndarray
    samples: np.ndarray
    stride: int
    bytes: int
    elapsed_s: float

    @property
    def n_swimmers(self) -> int:
        return int(self.swimmers.size)

    @property
    def n_samples(self) -> int:
        return int(self.samples.size)


def write_recording(path, trajectory, population, field, *, groups=None, scenario_text: str | None = None,
                    scenario_name: str | None = None, mode: str = "simulate", steady=None, swimmers=None,
                    max_swimmers: int | None = DEFAULT_MAX_SWIMMERS, max_samples: int | None = DEFAULT_MAX_SAMPLES,
                    decimate: int | None = None, app_id: str = "swarm", recording_id: str | None = None,
                    population_index=None, population_size: int | None = None, extra_log=None,
                    extra_views=(), side_views=(), command: str = "run",
                    whole_groups: list[dict] | None = None, notes=()) -> RecordingSummary:
    """Write `trajectory` (a swarm.Trajectory of `population` under `field`) to the .rrd file
    `path`, atomically: on any error no file is left behind.

    groups: [(name, slice or population indices)], default one group "swimmers".
    scenario_text: the scenario file, stored verbatim (shown in the "Scenario" tab).
    notes: paragraphs the Run tab ends with (what the run's [environment] put into it).
    mode: "simulate" or "steady"; for a steady-state run pass the final periodic cycle as
    `trajectory` and the SteadyState as `steady` (its velocities are stored per swimmer).
    swimmers: population indices to log; otherwise at most `max_swimmers` (None: all),
    shared among the groups in proportion to their size. Samples: every `decimate`-th, by
    default the smallest stride that keeps at most `max_samples` (None: all); the last
    sample is always logged.

    When `population` is already a subset of a larger run, `population_index` gives each
    swimmer's index in the full population (stored as `index` in the swimmer tables) and
    `population_size` the size of the full population (reported as "logged n of N"), and
    `whole_groups` describes the groups of the full population: one dict per group, `name`,
    `swimmers`, `statuses` ({label: count}) and, for steady runs, `velocity_um_s` (the mean
    over its ok members, as the run's summary gives it). By default they are the groups given.

    extra_log: a callable(rec) that logs more entities into the same stream (e.g. the
    addressing matrix of `swarm design`); extra_views: blueprint views for them, added as
    tabs beside Run and Scenario; side_views: views opened in front of the configuration
    space (the phase diagram of `swarm analyze phase-diagram`). command: the command that
    wrote the recording ("run", "design", "analyze curvature"); with the scenario name it
    titles the recording.

    Timelines: `t [tau]` (dimensionless time, a duration the viewer prints with s for tau;
    see recording.timelines) and `physical_time` (seconds). Returns a RecordingSummary.
    """
    path = Path(path)
    if path.suffix != ".rrd":
        raise ValueError(f"recording: {str(path)!r} must end in .rrd")
    if mode not in ("simulate", "steady"):
        raise ValueError(f"mode: must be 'simulate' or 'steady', got {mode!r}")
    x_all = np.asarray(trajectory.x)
    if x_all.ndim != 3 or x_all.shape[1:] != (population.size, 3) or x_all.shape[0] != np.size(trajectory.t):
        raise ValueError(f"trajectory: positions of shape {x_all.shape} do not match {np.size(trajectory.t)} "
                         f"samples of {population.size} swimmers")
    if x_all.shape[0] == 0:
        raise ValueError("trajectory: has no samples")
    if steady is not None and np.size(steady.velocity) != population.size:
        raise ValueError(f"steady: holds {np.size(steady.velocity)} swimmers, the population {population.size}; "
                         "pass the SteadyState of the recorded swimmers")
    source = np.arange(population.size) if population_index is None else np.asarray(population_index, int).ravel()
    if source.size != population.size:
        raise ValueError(f"population_index: {source.size} indices for {population.size} swimmers")
    total = population.size if population_size is None else int(population_size)
    start = time.perf_counter()
    every = select_swimmers(resolve_groups(groups, population.size), max_swimmers, swimmers)
    status = np.asarray(trajectory.status if steady is None else steady.status)
    whole = {g["name"]: g for g in (whole_groups or _whole_groups(every, status, steady, trajectory.units))}
    sel = [g for g in every if g.logged.size]  # groups with at least one logged swimmer
    order = np.concatenate([g.logged for g in sel])
    si = select_samples(x_all.shape[0], max_samples, decimate)
    x_clean, valid = clean_positions(x_all[:, order])
    x, t = x_clean[si], np.asarray(trajectory.t, dtype=float)[si]
    lanes = lay_out(x, [g.logged.size for g in sel])
    units = trajectory.units
    stride = int(si[1] - si[0]) if si.size > 1 else 1
    tl = Timelines(units)
    name = recording_title(command, scenario_name)
    config_bounds = _config_bounds(x)
    bp = blueprint.build(_world_bounds(lanes), _with_ticks(config_bounds), order.size, scenario_text is not None,
                         _field_range(field, t), extra_views, side_views, timeline=tl.name)
    with open_stream(path, name, bp, app_id=app_id, recording_id=recording_id) as rec:
        times = tl.columns(t)
        w = _Writer(rec)
        w.static("/world", rr.ViewCoordinates.RIGHT_HAND_Y_UP)
        w.columns(TIME_ENTITY, times, rr.Scalars.columns(scalars=t))  # the exact logged times t (units of tau)
        _log_field(w, field, t, lanes, tl)
        _log_axes(w, config_bounds)
        k0 = 0
        for gi, g in enumerate(sel):
            k = slice(k0, k0 + g.logged.size)
            k0 += g.logged.size
            ok = status[g.logged] == Status.OK
            color = palette.group_color(gi, g.name)
            _log_group(w, g, color, x[:, k], lanes.lane_x[k], lanes.lane_y[k], times, ok, source[g.logged])
            w.static(f"/world/{g.key}/label", rr.Points3D(
                [[lanes.label_x, lanes.group_label_y[gi], 0.0]], radii=0.01,
                labels=[f"{figure_style.short(g.name)} ({g.logged.size} of {_size(whole, g)} logged)"],
                colors=[palette.INK],
                show_labels=True))  # the name in ink: the group's colour is its beads
            w.static(f"/swimmers/{g.key}", _swimmer_values(g, population, source, x_all, status, steady, valid[k],
                                                          lanes.lane_x[k], lanes.lane_y[k], units))
        info = dict(mode=mode, command=command, title=name, scenario=scenario_name or "", population=total,
                    logged=order.size, groups_total=len(every), samples_total=x_all.shape[0], samples_logged=si.size,
                    stride=stride, max_swimmers=-1 if max_swimmers is None else int(max_swimmers),
                    max_samples=-1 if max_samples is None else int(max_samples),
                    groups=[g.name for g in sel], group_keys=[g.key for g in sel],
                    field=json.dumps(field.describe()), period=float(field.period or 0.0),
                    tau_s=float(units.tau), t_start=float(t[0]), t_end=float(t[-1]), timeline=tl.name,
                    swarm_version=_version(),
                    whole_groups=json.dumps([whole[g.name] for g in every if g.name in whole]))
        w.static("/run/info", rr.AnyValues(**info))
        w.static("/run", markdown(_run_text(info, every, status, steady, units, field, whole, notes)))
        if scenario_text is not None:
            w.static("/scenario", scenario_document(scenario_text))
            w.static("/scenario/source", rr.AnyValues(text=scenario_text))
        if extra_log is not None:
            extra_log(rec)
        w.send_pending()
    size = written_file(path).stat().st_size
    return RecordingSummary(path, order, si, stride, size, time.perf_counter() - start)


def _log_group(w, g, color, x, lane_x, lane_y, times, ok, labels):
    """Beads, springs, displacement and configuration-space state of one group."""
    ts, n = x.shape[0], x.shape[1]
    p = np.empty((ts, n, 3, 3), dtype=np.float32)
    p[..., 0] = x + lane_x[None, :, None]
    p[..., 1] = lane_y[None, :, None]
    p[..., 2] = 0.0
    base = f"/world/{g.key}"
    colors = np.where(ok[:, None], np.array(color)[None, :], np.array(palette.FAILED)[None, :])
    w.static(f"{base}/beads", rr.Points3D.from_fields(radii=1.0, colors=np.repeat(colors, 3, axis=0)))
    w.columns(f"{base}/beads", times, rr.Points3D.columns(positions=p.reshape(-1, 3)).partition(
        np.full(ts, 3 * n)))
    # springs run from bead surface to bead surface: (x1 + 1 -> x2 - 1), (x2 + 1 -> x3 - 1)
    s = np.empty((ts, n, 2, 2, 3), dtype=np.float32)
    s[:, :, :, 0] = p[:, :, :2]
    s[:, :, :, 1] = p[:, :, 1:]
    s[:, :, :, 0, 0] += 1.0
    s[:, :, :, 1, 0] -= 1.0
    w.static(f"{base}/springs", rr.LineStrips3D.from_fields(radii=SPRING_RADIUS, colors=[palette.SPRING]))
    w.columns(f"{base}/springs", times, rr.LineStrips3D.columns(strips=_strips(s.reshape(-1, 2, 3))).partition(
        np.full(ts, 2 * n)))
    # displacement of the mean bead position since the first sample
    d = x.mean(axis=2) - x[0].mean(axis=1)[None, :]
    shades = [tuple(int(c * (0.6 + 0.4 * (j % 5) / 4)) for c in color) for j in range(n)]
    label = figure_style.short(g.name)
    w.static(f"/plots/displacement/{g.key}", rr.SeriesLines(
        names=[f"{label}[{int(i)}]" for i in labels], colors=shades, widths=1.0 if n > 20 else 1.5))
    w.columns(f"/plots/displacement/{g.key}", times, rr.Scalars.columns(scalars=d.ravel()).partition(
        np.full(ts, n)))
    if n > 1:
        w.static(f"/plots/displacement/{g.key}/mean", rr.SeriesLines(names=f"{label} mean",
                                                                      colors=[palette.mean_color(color)], widths=2.5))
        w.columns(f"/plots/displacement/{g.key}/mean", times, rr.Scalars.columns(scalars=d.mean(axis=1)))
    # configuration space: the whole loop (static) and the moving state
    c = np.zeros((ts, n, 3), dtype=np.float32)
    c[..., 0], c[..., 1] = shape(x)
    w.static(f"/config/{g.key}/loop", rr.LineStrips3D(_strips(c.transpose(1, 0, 2)),
                                                     radii=rr.components.Radius.ui_points(1.5),
                                                     colors=[color]))
    w.static(f"/config/{g.key}/state", rr.Points3D.from_fields(radii=rr.components.Radius.ui_points(5.0),
                                                              colors=[color]))
    w.columns(f"/config/{g.key}/state", times, rr.Points3D.columns(positions=c.reshape(-1, 3)).partition(
        np.full(ts, n)))


def _strips(points: np.ndarray) -> pa.Array:
    """(K, L, 3) points -> K line strips of L points as an arrow array (rerun's own conversion
    loops over the strips in Python)."""
    k, length = points.shape[:2]
    inner = pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(points, dtype=np.float32).ravel()), 3)
    dtype = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    inner = inner.cast(dtype.value_type)
    return pa.ListArray.from_arrays(pa.array(np.arange(k + 1, dtype=np.int32) * length), inner, type=dtype)


def _swimmer_values(g, population, source, x_all, status, steady, valid, lane_x, lane_y, units) -> rr.AnyValues:
    idx = g.logged
    values = {"group": g.name, "index": source[idx].astype(np.int64), "status": status_labels(status[idx]),
              **{k: v[idx] for k, v in population.arrays().items()},
              "valid_samples": valid.astype(np.int64), "lane_x": lane_x, "lane_y": lane_y,
              "displacement": x_all[-1, idx].mean(axis=1) - x_all[0, idx].mean(axis=1)}
    if steady is not None:
        values.update(velocity=steady.velocity[idx], velocity_um_s=units.velocity_um_s(steady.velocity[idx]),
                      displacement_per_cycle=steady.displacement[idx], cycles=steady.cycles[idx].astype(np.int64))
    return rr.AnyValues(**values)


ARROW_H = 1e6  # the field arrow is drawn at most this long (in units of the safe |h| <= 1); the series holds h


def _log_field(w, field, t, lanes, tl):
    """h(t) as a time series, sampled at the logged times and at the field's corners (as long
    as there are few enough of them: a recording's size follows its samples, not the number
    of cycles), and as an arrow along the swimming axis above the lanes."""
    tf = figure_style.field_times(field, t, extra=0, max_kinks=max(2 * t.size, 4000))
    w.static("/plots/field", rr.SeriesLines(names="h", colors=[palette.FIELD], widths=2.0))
    w.columns("/plots/field", tl.columns(tf), rr.Scalars.columns(scalars=np.asarray(field(tf), dtype=float)))
    xmin, xmax, _, ymax = lanes.bounds
    scale = max(1.0, (xmax - xmin) / 60.0)
    length = 0.3 * (xmax - xmin)
    h = np.clip(np.asarray(field(t), dtype=float), -ARROW_H, ARROW_H)  # float32 holds the arrow, not h = 1e300
    vec = np.zeros((t.size, 3), dtype=np.float32)
    vec[:, 0] = length * h
    w.static("/world/field", rr.Arrows3D.from_fields(origins=[[xmin, ymax + 3.0 * scale, 0.0]],
                                                    colors=[palette.FIELD], radii=0.4 * scale))
    # the name in dark ink below the arrow (a label in the arrow's gold would be faint)
    w.static("/world/field_label", rr.Points3D([[xmin, ymax + 1.2 * scale, 0.0]], radii=0.01, labels=["field h"],
                                               colors=[palette.INK], show_labels=True))
    w.columns("/world/field", tl.columns(t), rr.Arrows3D.columns(vectors=vec))


def _log_axes(w, bounds):
    xmin, xmax, ymin, ymax = bounds
    o = [xmin, ymin, 0.0]
    w.static("/config/axes", rr.Arrows3D(origins=[o, o], vectors=[[xmax - xmin, 0, 0], [0, ymax - ymin, 0]],
                                        colors=[palette.AXES], radii=0.03))
    # numbers along both axes (units of a), at round values inside the bounds
    span = max(xmax - xmin, ymax - ymin)
    xt, yt = _round_ticks(xmin, xmax), _round_ticks(ymin, ymax)
    pts = [[v, ymin - 0.04 * span, 0.0] for v in xt] + [[xmin - 0.07 * span, v, 0.0] for v in yt]
    w.static("/config/ticks", rr.Points3D(pts, radii=0.01, labels=[f"{v:g}" for v in [*xt, *yt]],
                                          colors=[palette.AXES], show_labels=True))
    # the axis names beyond the numbers: below the x12 axis, above the end of the x23 axis
    w.static("/config/names", rr.Points3D([[(xmin + xmax) / 2, ymin - 0.1 * span, 0.0], [xmin, ymax + 0.04 * span, 0.0]],
                                          radii=0.01, labels=["x12 (a)", "x23 (a)"], colors=[palette.AXES],
                                          show_labels=True))


def _with_ticks(bounds):
    """The configuration-space bounds the view shows: room on the left and below for the numbers."""
    xmin, xmax, ymin, ymax = bounds
    span = max(xmax - xmin, ymax - ymin)
    return (xmin - 0.1 * span, xmax, ymin - 0.14 * span, ymax + 0.06 * span)


def _round_ticks(lo: float, hi: float, most: int = 6) -> list[float]:
    """Round tick values (1, 2 or 5 times a power of ten apart) inside [lo, hi], at most `most`."""
    span = max(hi - lo, 1e-12)
    for step in (m * 10.0 ** e for e in range(int(np.floor(np.log10(span / most))), 20) for m in (1, 2, 5)):
        ticks = np.arange(np.ceil(lo / step), np.floor(hi / step) + 1) * step
        if ticks.size <= most:
            return [float(np.round(v, 12)) for v in ticks]
    return [lo, hi]


def _config_bounds(x):
    x12, x23 = shape(x)
    pad = 0.08 * max(float(np.ptp(x12)), float(np.ptp(x23)), 1.0)
    return (float(x12.min()) - pad, float(x12.max()) + pad, float(x23.min()) - pad, float(x23.max()) + pad)


def _world_bounds(lanes):
    xmin, xmax, ymin, ymax = lanes.bounds
    return (xmin, xmax, ymin, ymax + 4.0 * max(1.0, (xmax - xmin) / 60.0))


def _field_range(field, t):
    h = np.asarray(field(np.linspace(t[0], t[-1], 512)), dtype=float)
    return (min(0.0, float(h.min())), max(1.05, 1.05 * float(h.max())))


def _version() -> str:
    from ... import __version__
    return __version__


def _whole_groups(every, status, steady, units) -> list[dict]:
    """The groups as given (the population is the whole run): size, statuses, mean velocity."""
    out = []
    for g in every:
        d = {"name": g.name, "swimmers": int(g.members.size), "statuses": status_counts(status[g.members])}
        if steady is not None:
            ok = status[g.members] == Status.OK
            v = np.asarray(steady.velocity)[g.members][ok]
            d["velocity_um_s"] = float(units.velocity_um_s(v.mean())) if v.size else None
        out.append(d)
    return out


def _size(whole, g) -> int:
    return int(whole[g.name]["swimmers"]) if g.name in whole else int(g.members.size)


def _run_text(info, every, status, steady, units, field, whole, notes=()) -> str:
    f = field.describe()
    params = ", ".join(f"{k} = {v:g}" for k, v in f.items()
                       if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "period")
    logged_groups = sum(1 for g in every if g.logged.size)
    lines = [f"# {figure_style.short(info['title'], 120)}", "",
             f"**mode** {info['mode']} · **field** {f['kind']} ({params})"
             + (f", period {field.period:.6g} τ" if field.period else ""),
             "", f"**time** t = {info['t_start']:.6g} ... {info['t_end']:.6g} τ (dimensionless; timeline "
             f"`{info['timeline']}`, where the viewer's s reads as τ), {info['t_start'] * units.tau:.4g} ... {info['t_end'] * units.tau:.4g} s "
             f"(timeline `physical_time`); τ = {units.tau:.4g} s",
             "", f"**logged** {info['logged']} of {plural(info['population'], 'swimmer')}"
             + (f" ({logged_groups} of {len(every)} groups)" if logged_groups < len(every) else "")
             + f", {info['samples_logged']} of {plural(info['samples_total'], 'sample')}"
             + (f" (one in {info['stride']})" if info["stride"] > 1 else ""), "",
             "Whole groups (every member of the run) beside the swimmers logged here:", "",
             "| group | swimmers | status |" + (" mean velocity (µm/s, ok members) |" if steady is not None else "")
             + " logged | logged: status |" + (" logged: mean velocity (µm/s) |" if steady is not None else ""),
             "|---|---|---|---|---|" + ("---|---|" if steady is not None else "")]
    for g in every[:RUN_TABLE_ROWS]:
        wg = whole.get(g.name, {})
        whole_counts = ", ".join(f"{k}: {v}" for k, v in wg.get("statuses", {}).items())
        wv = wg.get("velocity_um_s")
        counts = ", ".join(f"{k}: {v}" for k, v in status_counts(status[g.logged]).items())
        mean = (f" {'-' if wv is None else f'{wv:.4g}'} |" if steady is not None else "")
        row = f"| {figure_style.short(g.name)} | {_size(whole, g)} | {whole_counts} |{mean} {g.logged.size} | {counts} |"
        if steady is not None:
            ok = status[g.logged] == Status.OK
            v = units.velocity_um_s(np.asarray(steady.velocity)[g.logged][ok])
            row += f" {float(np.mean(v)):.4g} |" if np.size(v) else " - |"
        lines.append(row)
    if len(every) > RUN_TABLE_ROWS:
        lines.append(f"| … {len(every) - RUN_TABLE_ROWS} more groups | | | | |" + (" | |" if steady is not None else ""))
    lines += ["", "Lanes: each swimmer is drawn as three beads (radius 1) and two springs; lanes are 4 apart "
              "in y and every lane starts with its middle bead at the origin of its column (the offsets are "
              "`lane_x`, `lane_y` in `/swimmers/<group>`). "
              "Displacement: mean bead position minus its value at the first sample (units of a)."]
    for note in notes:
        lines += ["", note]
    return "\n".join(lines) + "\n"
