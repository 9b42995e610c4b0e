"""The [control] section of a scenario file (parsed by the scenario loader through
`parse_control`): how `swarm control` plays a [design] section's schedule in rounds and
re-plans it from tracked positions. Every error names its key path (`control.round_periods`).

    [control]
    round_periods = 5          # field periods per round (one observation after each)
    tracking_error = 0.1       # um: the tracker's position error (sd), used by the likelihood
    unknowns = ["gain"]        # what the controller learns: "gain", "height", "magnetic" (priors from [uncertainty])

The waveforms, targets, bands and requested share are the [design] section's."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ScenarioError
from ..scenario.schema import Table

UNKNOWNS = ("gain", "height", "magnetic")  # the systematic parameters the controller can learn (swarm.control.estimate)
DEFAULT_GAIN_SD = 0.02  # the gain's prior sd when [uncertainty] names no field amplitude error


@dataclass(frozen=True)
class ControlSpec:
    """A parsed [control] section (lengths in um where the key says so)."""

    round_periods: int = 5
    tracking_error_um: float = 0.1
    unknowns: tuple = ("gain",)
    grid: int | None = None  # reference values per reference axis (None: estimate.reference_count)
    reference_members: int = 24  # per family: the design members simulated at every reference gain
    plan_members: int = 64  # per family: the tracked members the re-plan's MILP holds (quantiles)
    members: int = 1000  # --simulate: simulated members per family and truth
    missing: float = 0.05  # --simulate: the share of tracks lost per observation
    seed: int = 2000  # --simulate: members (family i: seed + i), noise and tracking
    timeout_s: float = 600.0  # how long the controller waits for one observation
    cases: tuple = ()  # --simulate: names of the design's stress cases to play (default: all one-play cases)
    report: str | None = None  # the JSON report (decisions, estimates, comparison)


def parse_control(data) -> ControlSpec:
    """Parse and check a [control] table; raises ScenarioError naming the key path."""
    t = Table(data, "control")
    unknowns = t.take("unknowns", "array", ["gain"])
    for i, u in enumerate(unknowns):
        if u not in UNKNOWNS:
            raise ScenarioError(f"control.unknowns[{i}]: must be one of {', '.join(map(repr, UNKNOWNS))}, got {u!r} "
                                "(the field gain, the wall height, every targeted family's magnetic factor)")
    cases = t.take("cases", "array", [])
    for i, c in enumerate(cases):
        if not isinstance(c, str):
            raise ScenarioError(f"control.cases[{i}]: expected the name of a stress case, got {c!r}")
    spec = ControlSpec(
        round_periods=t.count("round_periods", 5),
        tracking_error_um=t.number("tracking_error", 0.1, nonneg=True),
        unknowns=tuple(dict.fromkeys(unknowns)),
        grid=t.count("grid", None, least=3, most=41, why="reference values per unknown"),
        reference_members=t.count("reference_members", 24, most=1000, why="members simulated per reference gain"),
        plan_members=t.count("plan_members", 64, least=2, most=2000, why="rows per family of the re-plan"),
        members=t.count("members", 1000, most=10**6, why="simulated members per family"),
        missing=t.take("missing", "number", 0.05, check=lambda x: 0 <= x < 1, why="must lie in [0, 1)"),
        seed=t.seed("seed", 2000),
        timeout_s=t.number("timeout_s", 600.0, positive=True),
        cases=tuple(cases),
        report=t.take("report", "string", None, check=lambda s: s.endswith(".json"), why="must end in .json"),
    )
    t.done()
    return spec
