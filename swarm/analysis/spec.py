"""The [analysis] section of a scenario file, read by `swarm analyze`. `parse_analysis` is
called by the scenario loader with the raw table; errors name the key path.

    [analysis]
    c_ratio = [0.1, 2.0]     # phase diagram: the c1/c2 and l1/l2 ranges (ends included)
    l_ratio = [0.2, 1.0]
    resolution = 64          # points per axis, or [n_c, n_l]
    l2 = 25.0                # the fixed spring of the grid
    c2 = 10.0
    lmin = 4.0
    samples = 2001           # samples per period for the order of the collapse events
    points = 200             # curvature: grid points per axis of the f map
    x12 = [4.0, 30.0]        # curvature: map ranges (default: around the loops)
    x23 = [4.0, 30.0]
    max_loops = 8            # curvature: loops drawn, at most

Every key is optional. Without c_ratio / l_ratio / resolution the phase diagram uses the
scenario's swimmers when they form a grid over c1/c2 x l1/l2, else the paper's grid.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..scenario.ranges import counts, interval
from ..scenario.schema import Table

PATH = "analysis"


@dataclass(frozen=True)
class AnalysisSpec:
    c_ratio: tuple[float, float] | None = None
    l_ratio: tuple[float, float] | None = None
    resolution: tuple[int, int] | None = None
    l2: float | None = None
    c2: float | None = None
    lmin: float | None = None
    samples: int | None = None
    points: int | None = None
    x12: tuple[float, float] | None = None
    x23: tuple[float, float] | None = None
    max_loops: int | None = None


def _range(t: Table, key: str, low: float = 0.0):
    return interval(t.take(key, "array", None), f"{PATH}.{key}", low)


def _resolution(t: Table):
    v = t.raw("resolution")
    return counts([v] if isinstance(v, str) else v, f"{PATH}.resolution")  # text only on the command line


def parse_analysis(data) -> AnalysisSpec:
    """The [analysis] table as an AnalysisSpec (ScenarioError naming the key on bad input)."""
    if isinstance(data, AnalysisSpec):
        return data
    t = Table(data or {}, PATH)
    positive_int = dict(check=lambda n: n >= 2, why="must be a whole number >= 2")
    spec = AnalysisSpec(
        c_ratio=_range(t, "c_ratio"), l_ratio=_range(t, "l_ratio"), resolution=_resolution(t),
        l2=t.number("l2", None, positive=True), c2=t.number("c2", None, positive=True),
        lmin=t.take("lmin", "number", None, check=lambda x: x > 2, why="must exceed 2 (beads overlap)"),
        samples=t.take("samples", "int", None, check=lambda n: n >= 3, why="must be a whole number >= 3"),
        points=t.take("points", "int", None, **positive_int),
        x12=_range(t, "x12", 2.0), x23=_range(t, "x23", 2.0),
        max_loops=t.take("max_loops", "int", None, check=lambda n: n >= 1, why="must be >= 1"))
    t.done()
    return spec
