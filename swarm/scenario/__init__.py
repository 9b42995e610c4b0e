"""Scenario files (TOML): a population of swimmer groups, a field, a solver, a run and
its outputs. `load` validates everything before any work is done; every error names the
key path. `write_scenario` writes a runnable scenario atomically."""

from __future__ import annotations

import importlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ScenarioError
from ..fields import Field
from ..outputs.io import write_text
from ..population import Population
from .overrides import apply_overrides
from .schema import Table
from ..solve import Settings
from .sections import OutputSpec, RunSpec, parse_field, parse_output, parse_run, parse_solver
from .swimmers import Group, parse_swimmers
from .writer import dumps as _dumps

# extra sections parsed by the feature that owns them: name -> "module:function"
SECTION_PARSERS = {"design": "swarm.addressing.spec:parse_design",
                   "optimize": "swarm.optimize.spec:parse_optimize",
                   "analysis": "swarm.analysis.spec:parse_analysis"}
TOP_KEYS = ("scenario", "solver", "swimmers", "field", "run", "output", *SECTION_PARSERS)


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

    def group_of(self, i: int) -> Group:
        for g in self.groups:
            if g.start <= i < g.stop:
                return g
        raise IndexError(i)

    def _hint(self) -> str:
        cmds = {"design": "swarm design", "optimize": "swarm optimize", "analysis": "swarm analyze"}
        found = [cmds[k] for k in self.sections if k in cmds]
        return f"; this scenario is meant for `{found[0]}`" if found else ""

    def require_swimmers(self):
        if self.population is None:
            raise ScenarioError("swimmers: missing (at least one [[swimmers]] group is required)" + self._hint())

    def require_field(self):
        if self.field is None:
            raise ScenarioError("field: missing (a [field] table is required)" + self._hint())


def _extra_section(name: str, data):
    mod_name, fn = SECTION_PARSERS[name].split(":")
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError:
        return data
    parser = getattr(mod, fn, None)
    return data if parser is None else parser(data)


def from_dict(raw: dict, text: str = "", path: Path | None = None) -> Scenario:
    top = Table(raw, "")
    meta = Table(top.take("scenario", "table", required=True), "scenario")
    name = meta.take("name", "string", required=True, check=lambda s: s.strip() != "", why="must not be empty")
    description = meta.take("description", "string", "")
    meta.done()
    swimmers = top.raw("swimmers")
    population, groups = parse_swimmers(swimmers) if swimmers is not None else (None, [])
    fdata = top.take("field", "table", None)
    fld, allow_unsafe = parse_field(fdata) if fdata is not None else (None, False)
    run = parse_run(top.take("run", "table", {}))
    settings = parse_solver(top.take("solver", "table", {}), run.headstart)
    output = parse_output(top.take("output", "table", {}))
    sections = {k: _extra_section(k, top.take(k, "table")) for k in SECTION_PARSERS if top.has(k)}
    top.done(", ".join(TOP_KEYS))
    if not sections:
        if population is None:
            raise ScenarioError("swimmers: missing (at least one [[swimmers]] group is required)")
        if fld is None:
            raise ScenarioError("field: missing (a [field] table is required)")
    if run.mode == "steady" and fld is not None and fld.period is None:
        raise ScenarioError(f"run.mode: 'steady' needs a periodic field; field.kind = {fld.kind!r} has no period "
                            "(use mode = 'simulate' or a periodic field)")
    return Scenario(name, description, settings, population, groups, fld, allow_unsafe, run, output, raw, text,
                    path, sections)


def loads(text: str, overrides=(), path: Path | None = None) -> Scenario:
    """Parse scenario text; `overrides` are KEY=VALUE strings applied before validation."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path or 'scenario'}: not valid TOML: {e}") from None
    if overrides:
        raw = apply_overrides(raw, overrides)
        text = _dumps(raw)
    return from_dict(raw, text, path)


def load(path, overrides=()) -> Scenario:
    """Read and validate a scenario file (a path, or the name of a shipped scenario:
    `paper-triangle-optimum` or `paper-triangle-optimum.toml`, as `swarm list` shows them)."""
    p = Path(path)
    if not p.exists():
        p = shipped_path(str(path)) or p
    if not p.is_file():
        raise ScenarioError(f"{path}: no such scenario file")
    return loads(p.read_text(), overrides, p)


def dumps(data: dict) -> str:
    """A scenario dict as readable TOML (see swarm.scenario.writer)."""
    return _dumps(data)


def write_scenario(path, data: dict, header: str = "") -> Path:
    """Validate `data` as a scenario and write it as TOML atomically; returns the path."""
    text = (header.rstrip() + "\n\n" if header else "") + _dumps(data)
    from_dict(tomllib.loads(text), text)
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
