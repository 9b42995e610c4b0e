"""Rerun recordings (.rrd) of the time-dependent data of an analysis: the periodic cycles of
chosen swimmers, written by the same recording writer as `swarm run` (beads and springs,
field, displacement, configuration-space loops), one group per swimmer, with the analysis
result as an extra "Analysis" tab (/analysis/summary)."""

from __future__ import annotations

import json

import numpy as np

from ..engine import Trajectory
from ..units import DEFAULT_UNITS, Units
from .loops import Cycles


def write_cycles_recording(path, cycles: Cycles, labels, *, summary: dict | None = None,
                           max_samples: int = 20_000, units: Units = DEFAULT_UNITS) -> dict:
    """Write the cycles of every swimmer in `cycles` (labels: one per swimmer, each its own
    group) to `path` atomically; at most `max_samples` samples (evenly decimated, last
    kept). Returns {"path", "swimmers", "samples"}."""
    import rerun as rr
    import rerun.blueprint as rrb

    from ..outputs.recording import write_recording

    labels = [str(s) for s in labels]
    n = cycles.x.shape[1]
    if len(labels) != n:
        raise ValueError(f"labels: {len(labels)} labels for {n} swimmers")
    traj = Trajectory(t=cycles.t, x=cycles.x, status=cycles.status, final_x=cycles.x[-1],
                      steps=np.zeros(n, np.int32), units=units)
    extra_log, extra_views = None, ()
    if summary is not None:
        text = json.dumps(summary, indent=2, default=float)

        def extra_log(rec):
            rec.log("/analysis/summary", rr.TextDocument(f"```json\n{text}\n```\n", media_type=rr.MediaType.MARKDOWN),
                    static=True)

        extra_views = [rrb.TextDocumentView(origin="/analysis/summary", name="Analysis")]
    s = write_recording(path, traj, cycles.population, cycles.field,
                        groups=[(label, slice(i, i + 1)) for i, label in enumerate(labels)],
                        mode="simulate", max_samples=max_samples, extra_log=extra_log, extra_views=extra_views)
    return {"path": str(path), "swimmers": n, "samples": int(s.samples.size)}
