"""The optimization and design workflows as Python calls, without a scenario file:
`swarm.optimize(...)` and `swarm.design(...)`.

Each takes the scenario as a swarm.scenario.Scenario, a scenario file's path or a shipped
scenario's name, or its tables as a dict (what a scenario file holds: swarm.scenario.from_dict),
and further tables as keywords (`swimmers=[...]`, `design={...}`, `solver={...}`), each
replacing the table of that name. `[scenario] name` defaults to "notebook". Nothing is
written unless `out_dir` is given.

    r = swarm.optimize(optimize={"field_class": "triangle", "objective": "velocity", ...},
                       generations=3)
    d = swarm.design(swimmers=[{"name": "A", "l1": 13.2, ...}, ...], design={"targets": ..., ...})
"""

from __future__ import annotations

from pathlib import Path

from .errors import ScenarioError
from .scenario import Scenario, from_dict, load

DEFAULT_NAME = "notebook"


def scenario_of(scenario=None, tables: dict | None = None, section: str | None = None) -> Scenario:
    """The scenario of a call (module docstring): `scenario` (a Scenario, a path or a shipped
    name, a dict of tables, or None) with the tables of `tables` put in place of its own;
    ScenarioError when it has no table `section` (the one the call runs)."""
    tables = dict(tables or {})
    if isinstance(scenario, (str, Path)):
        scenario = load(scenario)
    if isinstance(scenario, Scenario):
        raw, path = scenario.raw, scenario.path
    elif scenario is None or isinstance(scenario, dict):
        raw, path = scenario or {}, None
    else:
        raise TypeError(f"scenario: expected a Scenario, a path, a shipped scenario's name or a dict of tables, "
                        f"got {type(scenario).__name__}")
    data = {**raw, **tables}
    if section is not None and section not in data:
        raise ScenarioError(f"{section}: missing (give {section}={{...}}, the [{section}] table as a dict, or a "
                            "scenario that has one)")
    if isinstance(scenario, Scenario) and not tables:
        return scenario
    data.setdefault("scenario", {"name": DEFAULT_NAME})
    return from_dict(data, path=path)


def optimize(scenario=None, /, *, generations: int | None = None, seed: int | None = None,
             population: int | None = None, strategy: str | None = None, device: str | None = None,
             progress: bool | None = None, callback=None, out_dir=None, **tables):
    """Run an [optimize] section: the search, its best design and field (swarm.workflows.optimize).

    `scenario` and `tables` as the module docstring says (an `optimize={...}` table with the
    keys of a scenario file's [optimize] section); generations, seed, population (candidates
    per generation) and strategy override its keys. `callback(record)` hears of every
    generation (a GenerationRecord: record.best_params in physical parameters). Returns an
    OptimizeResult: `result.best.pairs` (the best design and field), `result.history()` (one
    row per generation, the best point in physical parameters; `to_dataframe()`); with
    `out_dir`, the best scenario file(s), the history CSV and the recording written there."""
    from .workflows.optimize import optimize as run

    sc = scenario_of(scenario, tables, "optimize")
    result = run(sc, generations=generations, seed=seed, population=population, strategy=strategy, device=device,
                 progress=progress, callback=callback, out_dir=out_dir)
    if out_dir is not None:
        result.write(out_dir)
    return result


def design(scenario=None, /, *, device: str | None = None, progress: bool | None = None, out_dir=None, **tables):
    """Run a [design] section: the addressing matrix, the planned and verified schedule
    (swarm.workflows.design.run_design).

    `scenario` and `tables` as the module docstring says (`swimmers=[...]` and a
    `design={...}` table with the keys of a scenario file's [design] section). Returns a
    DesignRun: `.matrix` (the addressing matrix; `to_dataframe()`), `.result` (the
    swarm.addressing.DesignResult: `.field`, the schedule as played from its start, and
    `.replay()`, which simulates it again), `.outcome`; with `out_dir`, the designed scenario
    file, recording, tables and report written there."""
    from .workflows.design import run_design

    sc = scenario_of(scenario, tables, "design")
    return run_design(sc, device=device, out_dir=out_dir, progress=progress, write=out_dir is not None)
