"""The [solver], [field], [run] and [output] sections of a scenario file."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ScenarioError
from ..fields import FieldError, registry
from ..fields.registry import SCENARIO, Param, params_for
from ..fields.safety import unsafe_message
from ..limits import INT32_MAX, MAX_THREADS
from ..outputs.trajectories import FORMATS as TRAJECTORY_FORMATS
from ..solve import DEFAULT_SETTINGS, HYDRODYNAMIC_ORDERS, METHODS, PIController, Settings
from .schema import Table

MAX_SAMPLES = 2**31 - 1  # sample times (the memory they need is checked with the swimmer count)
DEVICES = ("cpu", "cuda", "auto")


def parse_solver(data, headstart: float = DEFAULT_SETTINGS.headstart) -> Settings:
    """The run's Settings from the [solver] table (and the [run] headstart); every key left
    out keeps the Settings default. device left out is None: $SWARM_DEVICE, else cpu."""
    d, c = DEFAULT_SETTINGS, DEFAULT_SETTINGS.controller
    t = Table(data or {}, "solver")
    tol = t.number("tol", c.atol, positive=True)
    rtol = t.number("rtol", c.rtol, nonneg=True)
    hydro_order = t.take("order", "int", d.hydro_order, choices=HYDRODYNAMIC_ORDERS)
    method = t.take("method", "string", d.method.name, choices=tuple(METHODS))
    max_cycles = t.count("max_cycles", d.max_cycles, why="the kernels count cycles in 32 bits")
    max_steps = t.count("max_steps", c.max_steps, why="the kernels count steps in 32 bits")
    cycle_tol = t.number("cycle_tol", d.cycle_tol, positive=True)
    accelerate = t.take("accelerate", "bool", d.accelerate)
    device = t.take("device", "string", d.device, choices=DEVICES)
    threads = t.count("threads", d.threads, most=MAX_THREADS)
    t.done()
    try:
        return Settings(method=method, controller=PIController(atol=tol, rtol=rtol, max_steps=max_steps),
                        hydro_order=hydro_order, headstart=headstart, max_cycles=max_cycles, cycle_tol=cycle_tol,
                        accelerate=accelerate, device=device, threads=threads)
    except ValueError as e:
        raise ScenarioError(str(e)) from None


def take_param(t: Table, p: Param):
    """The value of parameter `p` from table `t`, checked against its declared type; an
    array of tables has each item's keys checked (the raw array is returned)."""
    if p.type == "number":
        return t.number(p.name, positive=p.positive)
    if p.type == "count":
        return t.count(p.name, most=p.most or INT32_MAX, why=p.why)
    if p.type == "bool":
        return t.take(p.name, "bool")
    if not p.items:  # an array of numbers: each element read by the one number reader
        return t.take(p.name, "numbers")
    value = t.take(p.name, "array")
    if p.items:
        for i, item in enumerate(value):
            it = Table(item, f"{t.key(p.name)}[{i}]")
            for q in p.items:
                if not it.has(q.name) and q.required:
                    raise ScenarioError(f"{it.key(q.name)}: missing (required)")
                if it.has(q.name):
                    take_param(it, q)
            it.done()
    return value


def read_params(t: Table, cls, use: str, read=take_param) -> dict:
    """The parameters of field class `cls` that table `t` gives, for `use` (a kind's groups
    of which exactly one is given are checked first, then every key in declaration order;
    `read(t, param)` reads one value). Absent optional parameters are left out."""
    problem = registry.one_of_problem(cls, {p.name for p in params_for(cls, use) if t.has(p.name)}, use)
    if problem:
        key, message = problem
        raise ScenarioError(f"{t.key(key) if key else t.path}: {message}")
    values = {}
    for p in params_for(cls, use):
        if t.has(p.name):
            values[p.name] = read(t, p)
        elif p.required:
            raise t.missing(p.name)
        else:
            t.note(p.name, p.type, p.default, p.required)
    return values


def parse_field(data, path: str = "field", units=None):
    """A field from its table; returns (field, allow_unsafe). A frequency in Hz is converted
    with `units` (swarm.Units: the scenario's [units]; None: the defaults). Safety is checked here."""
    t = Table(data, path)
    kind = t.take("kind", "string", required=True, choices=registry.kinds(SCENARIO))
    allow_unsafe = t.take("allow_unsafe", "bool", False)
    cls = registry.get(kind)
    values = read_params(t, cls, SCENARIO)
    try:
        f = registry.build(cls, values, SCENARIO, units)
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
    check_rest: bool = True  # steady: check whether a swimmer from rest settles on the orbit reported

    def __post_init__(self):
        if self.start == "steady" and self.t0 != 0.0:
            raise ScenarioError(f"run.t0: a steady start begins at t = 0, from the periodic state at the field's phase "
                                f"0, got {self.t0:g}; leave run.t0 out, or start 'collapsed' or 'rest' at t0")

    def span(self, period: float | None) -> float:
        if self.duration is not None:
            return self.duration
        if period is None:
            raise ScenarioError("run.duration: required for a field without a period (run.cycles needs one)")
        span = self.cycles * period
        if not math.isfinite(span):
            raise ScenarioError(f"run.cycles: {self.cycles:g} periods of {period:g} tau last longer than float64 can "
                                "count; give fewer cycles")
        return span

    def span_key(self) -> str:
        """The key that sets the span: run.cycles or run.duration."""
        return "run.cycles" if self.duration is None else "run.duration"

    def window(self, period: float | None) -> tuple[float, float, str]:
        """(t0, t1, key) of a simulate run: from run.t0 (0 for a steady start, which refuses
        any other) over span(period); key names the larger part of t1 (run.t0 or the span's
        key), the one to change where float64 cannot hold the times."""
        t0 = self.t0
        span = self.span(period)
        t1 = t0 + span
        key = "run.t0" if abs(t0) >= abs(span) else self.span_key()
        if not math.isfinite(t1):
            raise ScenarioError(f"{key}: the run would end at t = {t0:g} + {span:g} tau, beyond what float64 can "
                                "count")
        return t0, t1, key

    def sample_count(self, period: float | None) -> int:
        if self.samples is not None:
            return self.samples
        if period is None:
            return 201
        return max(2, int(round(self.samples_per_period * self.span(period) / period)) + 1)


def parse_run(data) -> RunSpec:
    t = Table(data or {}, "run")
    mode = t.take("mode", "string", "steady", choices=("steady", "simulate"))
    headstart = t.number("headstart", DEFAULT_SETTINGS.headstart, nonneg=True)
    cycles = t.number("cycles", None, positive=True)
    duration = t.number("duration", None, positive=True)
    if cycles is not None and duration is not None:
        raise ScenarioError("run.duration: give run.cycles or run.duration, not both")
    if cycles is None and duration is None:
        cycles = 3.0
    spp = t.count("samples_per_period", 200, least=2, most=MAX_SAMPLES - 1,
                  why="a recorded period holds samples_per_period + 1 sample times")
    samples = t.count("samples", None, least=2, most=MAX_SAMPLES)
    start = t.take("start", "string", "collapsed", choices=("collapsed", "steady", "rest"))
    t0 = t.number("t0", 0.0)
    check_rest = t.take("check_rest", "bool", True)
    t.done()
    return RunSpec(mode, headstart, cycles, duration, spp, samples, start, t0, check_rest)


@dataclass(frozen=True)
class OutputSpec:
    recording: str | None
    table: str | None
    figure: str | None | bool  # None: beside the table or recording; False: none
    json: str | None
    trajectories: str | None  # the long table of the trajectories (.parquet or .csv)
    record_swimmers: int | None  # at most this many swimmers in the recording (None: default)
    record_samples: int | None  # at most this many samples per swimmer in the recording


def _figure(t: Table):
    """output.figure: a .png path, false (no figure) or left out (None: beside the table)."""
    if t.has("figure") and isinstance(t.raw("figure"), bool):
        if t.raw("figure"):
            raise ScenarioError("output.figure: true is what leaving it out does (a figure beside the table); "
                                "give a path ending in .png, or false for no figure")
        return False
    return t.take("figure", "string", None, check=lambda s: s.endswith(".png"), why="must end in .png (or false: "
                  "no figure)")


def parse_output(data) -> OutputSpec:
    t = Table(data or {}, "output")
    spec = OutputSpec(
        t.take("recording", "string", None, check=lambda s: s.endswith(".rrd"), why="must end in .rrd"),
        t.take("table", "string", None, check=lambda s: s.endswith(".csv"), why="must end in .csv"),
        _figure(t),
        t.take("json", "string", None, check=lambda s: s.endswith(".json"), why="must end in .json"),
        t.take("trajectories", "string", None, check=lambda s: s.endswith(TRAJECTORY_FORMATS),
               why=f"must end in {' or '.join(TRAJECTORY_FORMATS)}"),
        t.count("record_swimmers", None),
        t.count("record_samples", None, least=2),
    )
    t.done()
    return spec
