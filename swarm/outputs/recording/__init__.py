"""Rerun recordings of swarm runs.

    from swarm.outputs.recording import write_recording, read_recording
    summary = write_recording("out/run.rrd", trajectory, population, field, groups=[("A", slice(0, 3))])
    rec = read_recording("out/run.rrd")
    t, x = rec.beads("A")          # logged times and bead positions (T, n, 3)

A recording is titled by its command and scenario and holds two timelines (`t [tau]`,
dimensionless time, printed by the viewer with s for tau; `physical_time`, seconds: see
recording.timelines), the exact sample times (/run/time; read back as `sim_time`), each
logged swimmer as three beads and two springs in lanes (/world), the field h(t)
(/plots/field), displacements (/plots/displacement), configuration-space loops (/config),
swimmer tables (/swimmers/<group>), run information (/run, /run/info) and the scenario text
(/scenario), plus a default blueprint that lays these out. Every .rrd of swarm is opened by
recording.stream.open_stream; commands add their own entities and views (design: the matrix;
analyze: the phase diagram, the curvature map; optimize: its generations).
"""

from .layout import DEFAULT_MAX_SAMPLES, DEFAULT_MAX_SWIMMERS
from .reader import Column, Recording, read_recording
from .writer import RecordingSummary, write_recording

__all__ = ["Column", "DEFAULT_MAX_SAMPLES", "DEFAULT_MAX_SWIMMERS", "Recording", "RecordingSummary",
           "read_recording", "write_recording"]
