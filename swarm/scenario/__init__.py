"""Scenario files (TOML): a population of swimmer groups, a field, a solver, a run and
its outputs. `load` validates everything before any work is done; every error names the
key path. `write_scenario` writes a runnable scenario atomically."""

from __future__ import annotations

import importlib
import math
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..limits import TooLargeError, check_swimmers
from ..fields import Field, FieldError
from ..outputs.io import read_bounded, write_text
from ..population import Population
from . import literals
from .overrides import apply_overrides
from .schema import Table
from ..solve import Settings
from .sections import MAX_SAMPLES, OutputSpec, RunSpec, parse_field, parse_output, parse_run, parse_solver
from .swimmers import Group, GroupSpec, parse_swimmers
from .environment import Environment, parse_environment
from .units_section import parse_units
from ..units import DEFAULT_UNITS, Units
from .uncertainty import Uncertainty, parse_uncertainty
from .writer import dumps as _dumps

# The extra sections, each parsed by the feature that owns it. A parser is imported where a
# scenario has its section (those modules read their tables with this package's schema, and a
# command that does not need them does not load them); one that fails to import is an error,
# never a section left unchecked. Each takes the section's table and the scenario's units.


def _design(data, units):
    from ..addressing.spec import parse_design

    return parse_design(data, units)


def _optimize(data, units):
    from ..optimize.spec import parse_optimize

    return parse_optimize(data)


def _analysis(data, units):
    from ..analysis.spec import parse_analysis

    return parse_analysis(data)


def _cluster(data, units):
    from ..cluster.spec import parse_cluster

    return parse_cluster(data)


def _control(data, units):
    from ..control.spec import parse_control

    return parse_control(data)


SECTION_PARSERS = {"design": _design, "optimize": _optimize, "analysis": _analysis, "cluster": _cluster,
                   "control": _control}
TOP_KEYS = ("scenario", "solver", "swimmers", "uncertainty", "environment", "units", "field", "run", "output",
            *SECTION_PARSERS)


@dataclass
class Scenario:
    name: str
    description: str
    settings: Settings  # from [solver] (and the [run] headstart)
    population: Population | None
    groups: list[Group]
    field: Field | None
    allow_unsafe: bool
    run: RunSpec
    output: OutputSpec
    raw: dict
    text: str
    path: Path | None = None
    sections: dict = field(default_factory=dict)  # parsed extra sections (design, optimize, ...)
    uncertainty: Uncertainty | None = None  # the [uncertainty] table (groups may have their own)
    environment: Environment = field(default_factory=Environment)  # [environment]: noise, the wall
    group_specs: list[GroupSpec] = field(default_factory=list)  # what draws each group's members (parsed once)
    units: Units = DEFAULT_UNITS  # [units]: the physical scale every printed physical value uses

    def group_of(self, i: int) -> Group:
        for g in self.groups:
            if g.start <= i < g.stop:
                return g
        raise IndexError(i)

    def _hint(self) -> str:
        cmds = {"control": "swarm control", "design": "swarm design", "optimize": "swarm optimize",
                "analysis": "swarm analyze"}
        found = [cmds[k] for k in self.sections if k in cmds]
        return f"; this scenario is meant for `{found[0]}`" if found else ""

    def require_swimmers(self):
        if self.population is None:
            raise ScenarioError("swimmers: missing (at least one [[swimmers]] group is required)" + self._hint())

    def require_field(self):
        if self.field is None:
            raise ScenarioError("field: missing (a [field] table is required)" + self._hint())


def from_dict(raw: dict, text: str = "", path: Path | None = None) -> Scenario:
    """A validated Scenario from its tables as Python data: what a scenario file holds,
    parsed (`{"scenario": {"name": "mine"}, "swimmers": [{"name": "A", "l1": 13.2, ...}],
    "field": {"kind": "triangle", "hi": 1.02, ...}, "design": {...}}`; keys and meanings:
    docs/pages/reference/scenario.md). Every check of `load` applies; a ScenarioError names
    the key path of what is wrong. `text` is the scenario's text where it came from a file
    (kept for the outputs that quote it) and `path` that file (None: none).
    swarm.optimize(...) and swarm.design(...) take such tables directly."""
    top = Table(raw, "")
    meta = Table(top.take("scenario", "table", required=True), "scenario")
    name = meta.name("name", file=True)
    description = meta.take("description", "string", "")
    meta.done()
    swimmers = top.raw("swimmers")
    uncertainty = parse_uncertainty(top.take("uncertainty", "table")) if top.has("uncertainty") else None
    environment = parse_environment(top.take("environment", "table", {}))
    units = parse_units(top.take("units", "table", {}))
    population, groups, group_specs = (parse_swimmers(swimmers, uncertainty, environment.wall_height)
                                       if swimmers is not None else (None, [], []))
    fdata = top.take("field", "table", None)
    fld, allow_unsafe = parse_field(fdata, units=units) if fdata is not None else (None, False)
    run = parse_run(top.take("run", "table", {}))
    settings = parse_solver(top.take("solver", "table", {}), run.headstart)
    output = parse_output(top.take("output", "table", {}))
    sections = {k: parse(top.take(k, "table"), units) for k, parse in SECTION_PARSERS.items() if top.has(k)}
    top.done(TOP_KEYS)
    for k, spec in sections.items():  # sections that draw members take the scenario's [uncertainty]
        bind = getattr(spec, "with_uncertainty", None)
        if bind is not None:
            sections[k] = bind(uncertainty, environment,
                               population is not None and bool(np.isfinite(population.height).any()), units)
    for spec in sections.values():  # sections that draw from the swimmer groups check what they will draw
        check = getattr(spec, "check_swimmers", None)
        if check is not None and group_specs:
            check(group_specs)
    if not set(sections) - {"cluster"}:  # a plain run (a [cluster] section only says where it runs)
        if population is None:
            raise ScenarioError("swimmers: missing (at least one [[swimmers]] group is required)")
        if fld is None:
            raise ScenarioError("field: missing (a [field] table is required)")
    if run.mode == "simulate" and fld is not None and population is not None:
        check_samples(run, fld, population.size)
    if fld is not None:
        check_times(run, settings, fld)
    if run.mode == "steady" and fld is not None and fld.period is None:
        raise ScenarioError(f"run.mode: 'steady' needs a periodic field; field.kind = {fld.kind!r} has no period "
                            "(use mode = 'simulate' or a periodic field)")
    if environment.noisy and run.mode == "steady" and run.check_rest and fld is not None:
        run = replace(run, check_rest=False)  # under noise there is no periodic orbit to compare
    return Scenario(name, description, settings, population, groups, fld, allow_unsafe, run, output, raw, text,
                    path, sections, uncertainty, environment, group_specs, units)


MAX_DEPTH = 16  # tables and arrays nested deeper than this are no scenario
MAX_BYTES = 64 * 2**20


def _depth_error(raw, where: str = "", depth: int = 0) -> str | None:
    """The key path of the first value nested deeper than MAX_DEPTH, or None."""
    if depth > MAX_DEPTH:
        return where or "the top level"
    items = raw.items() if isinstance(raw, dict) else enumerate(raw) if isinstance(raw, list) else ()
    for k, v in items:
        if isinstance(v, (dict, list)):
            sub = f"{where}[{k}]" if isinstance(k, int) else (f"{where}.{k}" if where else str(k))
            found = _depth_error(v, sub, depth + 1)
            if found:
                return found
    return None


def parse_toml(text: str, source) -> dict:
    """TOML text as a dict; every failure is one ScenarioError naming the source and position."""
    try:
        raw = literals.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        m = re.match(r"(.*?) \(at (line \d+, column \d+|end of document)\)$", msg)
        where, why = (m.group(2), m.group(1)) if m else ("", msg)
        raise ScenarioError(f"{source}: {where + ': ' if where else ''}not valid TOML: {why}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: arrays or tables nested too deeply (at most {MAX_DEPTH} levels)") from None
    deep = _depth_error(raw)
    if deep:
        raise ScenarioError(f"{source}: {deep}: nested deeper than {MAX_DEPTH} levels")
    literals.check(raw)
    return raw


def check_times(run: RunSpec, settings: Settings, fld: Field):
    """The run's times must be ones float64 resolves finely enough for the field (the
    engine's own check, here so that `swarm validate` names the key)."""
    from ..engine.batch import check_resolution

    if run.mode == "simulate":
        where = [run.window(fld.period)]
    else:
        where = []
    if (run.mode == "steady" or run.start == "steady") and fld.period:
        where.append((-settings.headstart * fld.period, settings.max_cycles * fld.period,
                      "run.headstart" if settings.headstart >= settings.max_cycles else "solver.max_cycles"))
    for t0, t1, key in where:
        try:
            check_resolution({0: fld}, t0, t1, "t", max(abs(t0), abs(t1)))
        except FieldError as e:
            raise ScenarioError(f"{key}: {e}".replace("field[0] ", "the field ")) from None


def check_samples(run: RunSpec, fld: Field, n: int):
    """The sample times a simulate run stores must be countable and fit in memory."""
    span = run.span(fld.period)
    if run.samples is not None:
        samples, key = float(run.samples), "run.samples"
    else:
        samples = run.samples_per_period * span / fld.period + 1 if fld.period else 201.0
        key = run.span_key()
    if not math.isfinite(samples) or samples > MAX_SAMPLES:
        raise ScenarioError(f"{key}: the run would store {samples:.3g} samples per swimmer (at most {MAX_SAMPLES}); "
                            "shorten it, lower run.samples_per_period or set run.samples")
    try:
        check_swimmers(n, f"{n} swimmers x {int(samples)} samples", samples)
    except TooLargeError as e:
        raise ScenarioError(f"{key}: {e}") from None


def loads(text: str, overrides=(), path: Path | None = None) -> Scenario:
    """Parse scenario text; `overrides` are KEY=VALUE strings applied before validation."""
    raw = parse_toml(text, path or "scenario")
    if overrides:
        raw = apply_overrides(raw, overrides)
        deep = _depth_error(raw)
        if deep:
            raise ScenarioError(f"--set: {deep}: nested deeper than {MAX_DEPTH} levels")
        text = _dumps(raw)
    return from_dict(raw, text, path)


def read_text(path) -> str:
    """A scenario file's text, read with a bound: ScenarioError (one line) for a folder, a
    missing or unreadable file, one larger than MAX_BYTES (at most MAX_BYTES + 1 bytes are
    ever read, so an endless stream such as /dev/zero is refused by its size), a FIFO or
    device that sends nothing within READ_WAIT_S, or bytes that are not UTF-8. A UTF-8
    byte-order mark is dropped."""
    data = read_bounded(path, MAX_BYTES, "scenario file", ScenarioError)
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = e.start - (data.rfind(b"\n", 0, e.start) + 1) + 1
        raise ScenarioError(f"{path}: line {line}, column {col}: byte 0x{data[e.start]:02x} is not UTF-8 text "
                            "(save the file as UTF-8)") from None


def load(path, overrides=()) -> Scenario:
    """Read and validate a scenario file (a path, or the name of a shipped scenario:
    `paper-triangle-optimum` or `paper-triangle-optimum.toml`, as `swarm list` shows them)."""
    p = Path(path)
    if not p.exists():
        p = shipped_path(str(path)) or p
    if not p.exists() and not p.is_symlink():
        raise ScenarioError(f"{path}: no such scenario file{_nearest_file(p) or _nearest_shipped(str(path))}")
    return loads(read_text(p if p.exists() else path), overrides, p)


def _did_you_mean(name: str, candidates, cutoff: float, show=str, tail: str = "") -> str:
    """"; did you mean A or B?" with the (at most three) candidates nearest to `name`, or ""."""
    import difflib

    near = difflib.get_close_matches(name, sorted(candidates), n=3, cutoff=cutoff)
    return f"; did you mean {' or '.join(repr(show(n)) for n in near)}?{tail}" if near else ""


def _nearest_file(path: Path) -> str:
    """The .toml files beside `path` nearest to its name (a typo in a file of one's own)."""
    try:
        names = [f.name for f in path.parent.glob("*.toml")] if path.parent.is_dir() else []
    except OSError:
        return ""
    return _did_you_mean(path.name, names, 0.8, show=lambda n: str(path.parent / n))


def _nearest_shipped(name: str) -> str:
    """The shipped scenarios whose names are nearest to `name`."""
    stem = Path(name).name.removesuffix(".toml")
    return _did_you_mean(stem, [f.stem for f in shipped_dir().glob("*.toml")], 0.6,
                         tail=" (shipped scenarios: swarm list)")


def dumps(data: dict) -> str:
    """A scenario dict as readable TOML (see swarm.scenario.writer)."""
    return _dumps(data)


def write_scenario(path, data: dict, header: str = "") -> Path:
    """Validate `data` as a scenario and write it as TOML atomically; returns the path."""
    text = (header.rstrip() + "\n\n" if header else "") + _dumps(data)
    from_dict(parse_toml(text, path), text)
    write_text(path, text)
    return Path(path)


def shipped_path(name: str) -> Path | None:
    """The shipped scenario called `name` (with or without .toml), if there is one."""
    if not name or "/" in name or "\\" in name:
        return None
    f = shipped_dir() / (name if name.endswith(".toml") else f"{name}.toml")
    return f if f.is_file() else None


def shipped_dir() -> Path:
    """Where the shipped scenarios live (the repository's scenarios/ or the installed copy)."""
    here = Path(__file__).resolve().parents[2] / "scenarios"
    if here.is_dir():
        return here
    return Path(importlib.import_module("swarm.scenarios").__path__[0])


__all__ = ["Group", "OutputSpec", "RunSpec", "Scenario", "dumps", "from_dict", "load", "loads", "shipped_path",
           "shipped_dir", "write_scenario"]
