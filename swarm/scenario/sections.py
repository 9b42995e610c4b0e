"""The [solver], [field], [run] and [output] sections of a scenario file."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ScenarioError
from ..fields import Cosine, FieldError, Samples, Schedule, Triangle
from ..fields.waveforms import MAX_TURNING_POINTS
from ..fields.safety import unsafe_message
from ..solve import METHODS, PIController, Settings
from .schema import Table

FIELD_KINDS = ("triangle", "cosine", "schedule", "samples")
MAX_PERIODS = MAX_TURNING_POINTS // 2  # periods in one schedule segment
MAX_SAMPLES = 2**31 - 1  # sample times (the memory they need is checked with the swimmer count)
DEVICES = ("cpu", "cuda", "auto")


def parse_solver(data, headstart: float = 0.3) -> Settings:
    """The run's Settings from the [solver] table (and the [run] headstart)."""
    t = Table(data or {}, "solver")
    tol = t.number("tol", 1e-6, positive=True)
    rtol = t.number("rtol", 0.0, nonneg=True)
    order = t.take("order", "int", 6, choices=(0, 1, 3, 4, 6))
    method = t.take("method", "string", "rodas5p", choices=tuple(METHODS))
    max_cycles = t.count("max_cycles", 50, why="the kernels count cycles in 32 bits")
    max_steps = t.count("max_steps", 2_000_000, why="the kernels count steps in 32 bits")
    cycle_tol = t.number("cycle_tol", None, positive=True)
    accelerate = t.take("accelerate", "bool", True)
    device = t.take("device", "string", "cpu", choices=DEVICES)
    threads = t.count("threads", None, most=4096)
    t.done()
    try:
        return Settings(method=method, controller=PIController(atol=tol, rtol=rtol, max_steps=max_steps), order=order,
                        headstart=headstart, max_cycles=max_cycles, cycle_tol=cycle_tol, accelerate=accelerate,
                        device=device,
                        threads=threads)
    except ValueError as e:
        raise ScenarioError(str(e)) from None


def parse_field(data, path: str = "field"):
    """A field from its table; returns (field, allow_unsafe). Safety is checked here."""
    t = Table(data, path)
    kind = t.take("kind", "string", required=True, choices=FIELD_KINDS)
    allow_unsafe = t.take("allow_unsafe", "bool", False)
    try:
        if kind == "triangle":
            f = Triangle(t.number("hi", required=True), t.number("lo", required=True),
                         t.number("dbdt", required=True, positive=True), t.number("phi0", 0.0),
                         t.number("clip", 1.0, positive=True))
        elif kind == "cosine":
            f = Cosine(t.number("hmin", required=True), t.number("hmax", required=True),
                       dbdt=t.number("dbdt", None, positive=True), omega=t.number("omega", None, positive=True),
                       phi0=t.number("phi0", 0.0))
        elif kind == "schedule":
            dbdt = t.number("dbdt", required=True, positive=True)
            clip = t.number("clip", 1.0, positive=True)
            periodic = t.take("periodic", "bool", True)
            if t.has("segments") == t.has("turning_points"):
                raise ScenarioError(f"{path}: give exactly one of segments and turning_points")
            if t.has("segments"):
                segs = t.take("segments", "array")
                for i, s in enumerate(segs):
                    st = Table(s, f"{path}.segments[{i}]")
                    st.number("hi", required=True), st.number("lo", required=True)
                    st.count("periods", required=True, most=MAX_PERIODS, why="periods of one schedule")
                    st.done()
                f = Schedule.from_segments(segs, dbdt, clip, periodic)
            else:
                f = Schedule(t.take("turning_points", "array"), dbdt, clip, periodic)
        else:
            f = Samples(t.take("t", "array", required=True), t.take("h", "array", required=True),
                        t.take("periodic", "bool", False))
    except FieldError as e:
        raise ScenarioError(f"{path}.{e}") from None
    t.done()
    v = f.violations()
    if v and not allow_unsafe:
        raise ScenarioError(unsafe_message(path, v, f"Set {path}.allow_unsafe = true to run it anyway"))
    return f, allow_unsafe


@dataclass(frozen=True)
class RunSpec:
    mode: str  # "steady" or "simulate"
    headstart: float
    cycles: float | None  # simulate: field periods
    duration: float | None  # simulate: time span instead of cycles
    samples_per_period: int
    samples: int | None  # simulate: total sample count (overrides samples_per_period)
    start: str  # simulate: "collapsed", "steady" or "rest" (x12 = l1, x23 = l2)
    t0: float

    def span(self, period: float | None) -> float:
        if self.duration is not None:
            return self.duration
        if period is None:
            raise ScenarioError("run.duration: required for a field without a period (run.cycles needs one)")
        return self.cycles * period

    def sample_count(self, period: float | None) -> int:
        if self.samples is not None:
            return self.samples
        if period is None:
            return 201
        return max(2, int(round(self.samples_per_period * self.span(period) / period)) + 1)


def parse_run(data) -> RunSpec:
    t = Table(data or {}, "run")
    mode = t.take("mode", "string", "steady", choices=("steady", "simulate"))
    headstart = t.number("headstart", 0.3, nonneg=True)
    cycles = t.number("cycles", None, positive=True)
    duration = t.number("duration", None, positive=True)
    if cycles is not None and duration is not None:
        raise ScenarioError("run.duration: give run.cycles or run.duration, not both")
    if cycles is None and duration is None:
        cycles = 3.0
    spp = t.count("samples_per_period", 200, least=2, most=MAX_SAMPLES)
    samples = t.count("samples", None, least=2, most=MAX_SAMPLES)
    start = t.take("start", "string", "collapsed", choices=("collapsed", "steady", "rest"))
    t0 = t.number("t0", 0.0)
    t.done()
    return RunSpec(mode, headstart, cycles, duration, spp, samples, start, t0)


@dataclass(frozen=True)
class OutputSpec:
    recording: str | None
    table: str | None
    figure: str | None
    json: str | None
    record_swimmers: int | None  # at most this many swimmers in the recording (None: default)
    record_samples: int | None  # at most this many samples per swimmer in the recording


def parse_output(data) -> OutputSpec:
    t = Table(data or {}, "output")
    spec = OutputSpec(
        t.take("recording", "string", None, check=lambda s: s.endswith(".rrd"), why="must end in .rrd"),
        t.take("table", "string", None, check=lambda s: s.endswith(".csv"), why="must end in .csv"),
        t.take("figure", "string", None, check=lambda s: s.endswith(".png"), why="must end in .png"),
        t.take("json", "string", None, check=lambda s: s.endswith(".json"), why="must end in .json"),
        t.count("record_swimmers", None),
        t.count("record_samples", None, least=2),
    )
    t.done()
    return spec
