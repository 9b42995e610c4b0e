"""The [design] section of a scenario file (parsed by the scenario loader through
`parse_design`). Every error names its key path, e.g. `design.targets.A`.

    [design]
    waveforms = [ {kind = "triangle", hi = 1.02, lo = 0.55, dbdt = 0.59},
                  {kind = "triangle", hi = 0.9,  lo = 0.45, dbdt = 0.59} ]
    targets = { A = 10.0, B = 20.0 }      # per group
    tolerance = 0.05                      # relative

A waveform entry whose parameters are lists or {linspace = [a, b, n]} is a grid (the
product of its axes; unsafe points and hi <= lo are dropped); `waveforms` may also be a
single such table.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..fields import FieldError, registry
from ..fields.registry import LIBRARY
from ..fields.safety import unsafe_message
from ..limits import BYTES_PER_SWIMMER, INT32_MAX, TooLargeError, check_product
from ..scenario.ranges import axis
from ..scenario.schema import Table, check_name, derived_name, number, shown, suggest
from ..scenario.sections import read_params, take_param
from ..units import DEFAULT_UNITS, Units
from .library import Library, library, make
from .stress import DEFAULT_CASE_NAMES, Case, default_cases, envelope_cases, envelope_draws, parse_case
from .validate import fresh_members
from .verify import STARTS

CRITERIA = ("mean", "every", "fraction")
ORDERS = ("auto", "library")
OUTPUT_SUFFIX = {"scenario_file": ".toml", "recording": ".rrd", "figure": ".png", "heatmap": ".png", "table": ".csv",
                 "report": ".json", "histogram": ".png"}  # figure: the designed run's figure
OUTPUT_KEYS = tuple(OUTPUT_SUFFIX)


@dataclass(frozen=True)
class DesignSpec:
    """A parsed [design] section. Targets and tolerance_abs are in units of a (converted
    from um with the scenario's bead radius when `units` is "um": the units they were
    written in, which the reports show first); bands are absolute: tolerance * |target|,
    tolerance_abs for 0."""

    library: Library
    targets: dict[str, float]
    units: str = "a"
    tolerance: float = 0.05
    tolerance_abs: float = 0.5
    max_rounds: int = 3
    max_periods: int = 500
    max_segments: int | None = None
    switch_cost: float | None = None
    margin: float = 0.5
    criterion: str = "mean"
    order: str = "auto"
    allow_unsafe: bool = False
    headstart: float = 0.3
    samples_per_period: int = 20
    outputs: dict | None = None
    fraction: float = 0.9  # criterion "fraction": share of every targeted family inside its band (else unused)
    validate: bool = False  # simulate the chosen schedule on fresh members (default: with "fraction")
    validation_count: int = 1000  # fresh members per group
    validation_seed: int = 1000  # group i is drawn with seed validation_seed + i
    bound: bool = True  # criterion "fraction": check the feasibility bound before planning
    bound_members: int = 64  # members per family in the feasibility bound
    start: str = "rest"  # "rest": swimmers at rest, h ramped up from 0; "collapsed": the paper's start
    repeat: bool = False  # plan and validate so that a second play from where the first ended meets the targets
    stress: tuple = ()  # extra stress cases (swarm.addressing.stress.Case) beside the defaults
    stress_defaults: bool = True  # the default stress set (stress.default_cases)
    envelope_members: int = 32  # criterion "fraction": design members per group and stress case that draws others
    stress_set: tuple = ()  # every stress case, "as designed" first (bound by the loader: `with_uncertainty`)

    def band(self, name: str) -> float:
        """The accepted absolute deviation from the target of group `name`."""
        t = self.targets[name]
        return self.tolerance * abs(t) if t != 0 else self.tolerance_abs

    def with_uncertainty(self, uncertainty, environment=None, walled: bool = False, units=None) -> "DesignSpec":
        """The spec with its whole stress set (the loader calls this with the scenario's
        [uncertainty] and [environment], which the default cases follow; `walled`: a swimmer
        is on a wall): "as designed", the defaults unless stress_defaults = false, then the
        scenario's own cases (a wall height's case needs a wall, a temperature's stays >= 0 K)."""
        first = default_cases(uncertainty, environment, walled) if self.stress_defaults else [Case("as designed")]
        t_env = environment.temperature if environment is not None else 0.0
        for c in self.stress:
            if c.height and not walled:
                raise ScenarioError(f"{c.where}.height: the swimmers are on no wall (give [environment] wall = "
                                    "{ height = ... } or a group's height)")
            if t_env + c.temperature < 0:
                raise ScenarioError(f"{c.where}.temperature: {c.temperature:+g} K takes the environment's "
                                    f"{t_env:g} K below 0")
        return replace(self, stress_set=(*first, *self.stress))

    def check_groups(self, names) -> None:
        """Every target must name a swimmer group of the scenario."""
        names = list(names)
        for g in self.targets:
            if g not in names:
                raise ScenarioError(f"design.targets.{g}: no swimmer group named {shown(g)}{suggest(g, names)} "
                                    f"(groups: {', '.join(names)})")

    def check_swimmers(self, groups) -> None:
        """What the design will draw from the swimmer groups (swarm.scenario.swimmers.GroupSpec),
        checked before any work: the targets name groups; every stress case's uncertainty is
        one (its shared draws with each group's correlations a correlation matrix); the fresh
        members of the certificate and of the envelope fit in memory and in one launch, and are
        drawn now, so a member that is no valid design is refused here, not after the work."""
        self.check_groups([g.name for g in groups])
        for g in groups:
            if g.uncertainty is not None:
                for c in self.stress_set:
                    c.adjust(g.uncertainty)
        units = {(c.members_key, c.coils) for c in self.stress_set}  # one set of fresh members each
        if self.validate:
            check_members(sum(g.points for g in groups), self.validation_count, len(units),
                          "design.validation_count", "fresh members of the stress certificate")
            for c in {c.members_key: c for c in reversed(self.stress_set)}.values():  # formed now, as certify will
                with _member_of(f"the stress certificate's fresh members (case {c.name!r})"):
                    c.placed(fresh_members(groups, self.validation_count, self.validation_seed, c.adjust)[0])
        if self.criterion == "fraction" and self.envelope_members:
            spread = sum(g.points for g in groups if g.uncertainty is not None and g.points * g.count > 1)
            if spread and len(units) > 1:
                check_members(spread, self.envelope_members, len(units) - 1, "design.envelope_members",
                              "design members of the stress cases")
                with _member_of("the design members of the stress cases (design.envelope_members)"):
                    for g in groups:
                        envelope_draws(g, envelope_cases(self.stress_set), self.envelope_members)


@contextlib.contextmanager
def _member_of(what: str):
    """A member drawn inside the block that is no valid design: its group's key, and whose member it is."""
    try:
        yield
    except ScenarioError as e:
        raise ScenarioError(f"{e} (a member of {what}; narrow the distribution)") from None


def check_members(points: int, count: int, cases: int, key: str, what: str):
    """points x count x cases swimmers, checked by the one size bound (swarm.limits)."""
    label = f"{key}: {what} (grid points of the groups x {key.split('.')[-1]} x stress cases)"
    try:
        n = check_product([points, count, cases], label, BYTES_PER_SWIMMER, f"a smaller {key}")
    except TooLargeError as e:
        raise ScenarioError(str(e)) from None
    if n > INT32_MAX:
        raise ScenarioError(f"{label} = {n} swimmers; at most {INT32_MAX} can be launched")


BYTES_PER_WAVEFORM = 4096  # one grid point of a waveform library: its field, piece table and matrix column


def _axis(v, path: str):
    """A parameter value: a number, a list of numbers or {linspace = [a, b, n]}; returns
    (values, is_grid)."""
    form, value = axis(v, path, kinds=("linspace",))
    return (value, False) if form == "number" else ([float(x) for x in value], True)


def _grid_value(t: Table, p):
    """A library parameter: a number or, for a grid, its values (numbers checked as declared)."""
    if p.type != "number":
        return take_param(t, p)
    key = t.key(p.name)
    value, _ = _axis(t.raw(p.name), key)
    if p.positive and not all(x > 0 for x in np.atleast_1d(value)):
        raise ScenarioError(f"{key}: must be positive, got {shown(value)}")
    return value


def _entry(data, path: str):
    t = Table(data, path)
    kind = t.take("kind", "string", "triangle", choices=registry.kinds(LIBRARY))
    axes = read_params(t, registry.get(kind), LIBRARY, read=_grid_value)
    t.done()
    if not any(isinstance(v, list) for v in axes.values()):
        try:
            return make(kind, **axes)
        except FieldError as e:
            raise ScenarioError(f"{path}.{e}") from None
    try:  # the product of the axes, before any grid point is made
        check_product([len(v) for v in axes.values() if isinstance(v, list)], f"{path}: grid points",
                      BYTES_PER_WAVEFORM, "fewer points per axis")
    except TooLargeError as e:
        raise ScenarioError(str(e)) from None
    return kind, axes, False


def parse_waveforms(data, allow_unsafe: bool, path: str = "design.waveforms") -> Library:
    """The waveform library from `waveforms` (an array of entries, or one grid table)."""
    items = [data] if isinstance(data, dict) else data
    if not isinstance(items, list) or not items:
        raise ScenarioError(f"{path}: expected an array of waveform tables or one grid table")
    entries = [_entry(e, f"{path}[{i}]" if isinstance(data, list) else path) for i, e in enumerate(items)]
    for i, e in enumerate(entries):
        if not isinstance(e, tuple):
            v = e.field.violations()
            if v and not allow_unsafe:
                raise ScenarioError(unsafe_message(f"{path}[{i}]", v, "Set design.allow_unsafe = true to use it anyway"))
    try:
        return library(entries, allow_unsafe)
    except FieldError as e:
        raise ScenarioError(f"{path}: {e}") from None


def length_scale(units: str, scale: Units) -> float:
    """One design length unit (design.units: "a" or "um") in units of a, with the scenario's `scale`."""
    return 1.0 / float(scale.length_um(1.0)) if units == "um" else 1.0


def parse_targets(data, units: str, scale: Units = DEFAULT_UNITS) -> dict[str, float]:
    """design.targets in units of a (`units`: what they are written in; `scale`: the scenario's units)."""
    if not isinstance(data, dict) or not data:
        raise ScenarioError("design.targets: expected a table of group = displacement, e.g. { A = 10.0 }")
    scale = length_scale(units, scale)
    out = {}
    for k, v in data.items():
        out[k] = number(v, f"design.targets.{k}") * scale
    return out


def _stress(items) -> tuple:
    cases = tuple(parse_case(c, f"design.stress[{i}]") for i, c in enumerate(items))
    names = [c.name for c in cases]
    for i, n in enumerate(names):
        if n in names[:i] or n in DEFAULT_CASE_NAMES:
            raise ScenarioError(f"design.stress[{i}].name: {shown(n)} is already the name of another stress case")
    return cases


def parse_design(data, scale: Units = DEFAULT_UNITS) -> DesignSpec:
    """Parse and check a [design] table (lengths in um converted with `scale`, the scenario's
    units); raises ScenarioError naming the key path."""
    t = Table(data, "design")
    allow_unsafe = t.take("allow_unsafe", "bool", False)
    if not t.has("waveforms"):
        raise ScenarioError("design.waveforms: missing (required: a list of waveforms or a grid)")
    lib = parse_waveforms(t.raw("waveforms"), allow_unsafe)
    units = t.take("units", "string", "a", choices=("a", "um"))
    if not t.has("targets"):
        raise ScenarioError("design.targets: missing (required: e.g. targets = { A = 10.0, B = 20.0 })")
    targets = parse_targets(t.raw("targets"), units, scale)
    pos = dict(check=lambda x: x > 0, why="must be positive")
    spec = DesignSpec(
        library=lib, targets=targets, units=units,
        tolerance=t.take("tolerance", "number", 0.05, **pos),
        tolerance_abs=t.take("tolerance_abs", "number", 0.5, **pos) * length_scale(units, scale),
        max_rounds=t.take("max_rounds", "int", 3, check=lambda n: n >= 1, why="must be >= 1"),
        max_periods=t.take("max_periods", "int", 500, check=lambda n: n >= 1, why="must be >= 1"),
        max_segments=t.take("max_segments", "int", None, check=lambda n: n >= 1, why="must be >= 1"),
        switch_cost=t.take("switch_cost", "number", None, check=lambda x: x >= 0, why="must be >= 0"),
        margin=t.take("margin", "number", 0.5, check=lambda x: 0 < x <= 1, why="must lie in (0, 1]"),
        criterion=t.take("criterion", "string", "mean", choices=CRITERIA),
        order=t.take("order", "string", "auto", choices=ORDERS),
        allow_unsafe=allow_unsafe,
        headstart=t.take("headstart", "number", 0.3, check=lambda x: x >= 0, why="must be >= 0"),
        samples_per_period=t.take("samples_per_period", "int", 20, check=lambda n: n >= 2, why="must be >= 2"),
        fraction=t.take("fraction", "number", 0.9, check=lambda x: 0 < x <= 1, why="must lie in (0, 1]"),
        validate=t.take("validate", "bool", None),
        validation_count=t.take("validation_count", "int", 1000, check=lambda n: n >= 1, why="must be >= 1"),
        validation_seed=t.seed("validation_seed", 1000),
        bound=t.take("bound", "bool", True),
        bound_members=t.take("bound_members", "int", 64, check=lambda n: n >= 2, why="must be >= 2"),
        start=t.take("start", "string", "rest", choices=STARTS),
        repeat=t.take("repeat", "bool", False),
        stress=_stress(t.take("stress", "array", [])),
        stress_defaults=t.take("stress_defaults", "bool", True),
        envelope_members=t.take("envelope_members", "int", 32, check=lambda n: n >= 0, why="must be >= 0"),
        outputs={k: t.take(k, "string", None, check=lambda s, k=k: s.endswith(OUTPUT_SUFFIX[k]),
                           why=f"must end in {OUTPUT_SUFFIX[k]}") for k in OUTPUT_KEYS},
    )
    t.done()
    if spec.outputs["scenario_file"] is not None:  # its stem names the designed scenario
        stem = derived_name(Path(spec.outputs["scenario_file"]).stem)
        if not stem.strip():
            raise ScenarioError("design.scenario_file: its file name (the designed scenario's name) must not be empty")
        check_name(stem, "design.scenario_file", file=True)
    if spec.validate is None:
        spec = replace(spec, validate=spec.criterion == "fraction")
    if not any(w.schedulable for w in lib):
        raise ScenarioError("design.waveforms: schedule design needs at least one schedulable waveform, a "
                            f"{' or '.join(k for k in registry.kinds(LIBRARY) if registry.get(k).schedulable)} "
                            "(the others cannot be joined into a turning-point schedule)")
    return spec
