"""Rerun recordings (.rrd) of the time-dependent data of an analysis: the periodic cycles of
chosen swimmers, as loops in configuration space and as time series.

Entities: /analysis/summary (the analysis result as JSON text), /config/<swimmer>/loop
(the whole loop, static), /config/<swimmer>/state (the moving point on it),
/plots/field (h), /plots/<swimmer>/x12, /x23, /x2 (centre-bead displacement since t = 0).
Timelines: sim_time (dimensionless) and physical_time (seconds), as in `swarm run`."""

from __future__ import annotations

import json
import re

import numpy as np

from ..io import atomic_path
from ..units import DEFAULT_UNITS, Units
from .loops import Cycles

PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
           (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def entity_name(label: str, taken: set) -> str:
    """A rerun-safe, unique path component for a swimmer label."""
    base = re.sub(r"[^A-Za-z0-9_-]+", "_", str(label)).strip("_") or "swimmer"
    name, k = base, 1
    while name in taken:
        k += 1
        name = f"{base}_{k}"
    taken.add(name)
    return name


def write_cycles_recording(path, cycles: Cycles, labels, *, summary: dict | None = None,
                           app_id: str = "swarm-analysis", max_samples: int = 20_000,
                           units: Units = DEFAULT_UNITS) -> dict:
    """Write the cycles of every swimmer in `cycles` (labels: one per swimmer) to `path`
    atomically. At most `max_samples` samples per series (evenly decimated, last kept).
    Returns {"path", "swimmers", "samples"}."""
    import rerun as rr

    labels = [str(s) for s in labels]
    if len(labels) != cycles.x.shape[1]:
        raise ValueError(f"labels: {len(labels)} labels for {cycles.x.shape[1]} swimmers")
    keep = np.unique(np.r_[np.arange(0, cycles.t.size, max(1, -(-cycles.t.size // max_samples))), cycles.t.size - 1])
    t = cycles.t[keep]
    times = [rr.TimeColumn("sim_time", duration=t), rr.TimeColumn("physical_time", duration=units.time_s(t))]
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(app_id)
        rec.save(tmp)
        if summary is not None:
            rec.log("/analysis/summary", rr.TextDocument(json.dumps(summary, indent=2, default=float)), static=True)
        taken: set = set()
        names = [entity_name(s, taken) for s in labels]
        for i, (name, label) in enumerate(zip(names, labels)):
            color = PALETTE[i % len(PALETTE)]
            loop = cycles.loop(i)
            rec.log(f"/config/{name}/loop", rr.LineStrips2D([loop], colors=[color], labels=[label]), static=True)
            rec.log(f"/config/{name}/state", rr.Points2D.from_fields(colors=[color], radii=[0.4]), static=True)
            for series in ("x12", "x23", "x2"):
                rec.log(f"/plots/{name}/{series}", rr.SeriesLines(colors=[color], names=[f"{label} {series}"]),
                        static=True)
        rec.log("/plots/field", rr.SeriesLines(colors=[(60, 60, 60)], names=["h"]), static=True)
        rec.flush()  # statics first: a viewer opening the file finds names and colours at once
        rec.send_columns("/plots/field", times, rr.Scalars.columns(scalars=cycles.h[keep]))
        x = cycles.x[keep]
        for i, name in enumerate(names):
            x12, x23 = x[:, i, 1] - x[:, i, 0], x[:, i, 2] - x[:, i, 1]
            rec.send_columns(f"/config/{name}/state", times, rr.Points2D.columns(positions=np.c_[x12, x23]))
            for series, v in (("x12", x12), ("x23", x23), ("x2", x[:, i, 1] - x[0, i, 1])):
                rec.send_columns(f"/plots/{name}/{series}", times, rr.Scalars.columns(scalars=v))
        rec.flush()
        rec.disconnect()
    return {"path": str(path), "swimmers": len(names), "samples": int(t.size)}
