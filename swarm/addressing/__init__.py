"""Selective addressing: which waveform moves which swimmer, and field schedules that move
every group of a swarm by its own target with one shared field (paper Fig. 6).

    from swarm.addressing import library, triangle, addressing_matrix, selectivity
    lib = library([triangle(1.02, 0.55, 0.59), triangle(0.9, 0.45, 0.59)])
    m = addressing_matrix(pop, [("A", slice(0, 1)), ("B", slice(1, 2))], lib)
    m.group_velocity()          # (groups, waveforms), one engine batch
    selectivity(m)              # the selective waveform of each group

    d = swarm.design("scenarios/design-paper-pair.toml")     # or its tables: swarm.design(swimmers=..., design=...)
    d.to_json()                 # what `swarm design --json` prints
    d.result.field, d.result.replay()   # the schedule as played from its start, and its replay

The API page (docs/pages/reference/api.md, "Addressing" and "Design") runs these.

Modules: library (waveforms, grids), matrix (matrix, selectivity metric), planner (the
MILP), verify (schedules, batched simulation), designer (plan / verify / re-plan loop),
report (tables, heatmap, recording), spec ([design] section).
"""

from .designer import DesignResult, Round, design
from .library import Library, Waveform, cosine, grid, library, triangle
from .matrix import AddressingMatrix, Selectivity, addressing_matrix, margins, selectivity
from .planner import Plan, plan
from .spec import DesignSpec, parse_design
from .verify import Segment, build_schedule, evaluate

__all__ = ["AddressingMatrix", "DesignResult", "DesignSpec", "Library", "Plan", "Round", "Segment",
           "Selectivity", "Waveform", "addressing_matrix", "build_schedule", "cosine", "design", "evaluate", "grid",
           "library", "margins", "parse_design", "plan", "selectivity", "triangle"]
