"""The [optimize] section of a scenario file. `parse_optimize` is called by the scenario
loader (swarm.scenario) with the raw table and returns an OptimizeSpec; every error is a
ScenarioError naming the key path (e.g. `optimize.vary.l1`).

    [optimize]
    field_class = "triangle"            # or "cosine": a field kind for optimization spaces (docs/pages/reference/fields.md)
    vary = { l1 = [5, 50], l2 = [5, 50], c1 = [1, 20], c2 = [1, 20], hi = [0.5, 1.5], lo = [0.0, 1.0] }
    fixed = { dbdt = 0.59 }
    start = { l1 = 13.0, l2 = 19.8, c1 = 6.5, c2 = 7.6, hi = 1.2, lo = 0.5 }
    objective = "velocity"              # or "contrast" (then start is a list of K tables, or k = K)
    swimmer_start = "collapsed"         # or "rest": score the orbit a swimmer started from rest settles on
    population = 32
    generations = 150
    seed = 0
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..scenario.ranges import pair
from ..limits import BYTES_PER_SWIMMER, INT32_MAX, TooLargeError, check_product
from ..scenario.schema import Table, shown, type_name
from .cmaes import DEFAULT_STRATEGY
from . import objective as objectives
from .robust import SpreadSpec
from ..fields import registry
from ..fields.registry import LIBRARY, SPACE
from .space import Space

PATH = "optimize"


@dataclass(frozen=True)
class OptimizeSpec:
    """A parsed [optimize] section: the search space and the search settings."""

    space: Space
    objective: str
    population: int
    generations: int
    seed: int
    strategy: str
    sigma: float  # initial step size, fraction of each parameter's range
    patience: int  # generations without improvement before stopping
    min_improvement: float
    penalty: float  # weight of the squared distance clipped back into the bounds
    spread: SpreadSpec | None = None  # robust objectives: [optimize.spread]
    spread_keys: tuple = ()  # the keys [optimize.spread] gave
    swimmer_start: str = "collapsed"  # the orbit scored: from the collapsed start (the paper's) or from rest

    def with_uncertainty(self, uncertainty, environment=None, walled: bool = False, units=None) -> "OptimizeSpec":
        """The spec with the scenario's [uncertainty] and [environment] (the loader calls this): a
        robust objective draws its members from the uncertainty, so [optimize.spread] may not give
        l or c too; robust_share scores them on the environment's wall, under its noise."""
        from dataclasses import replace

        if self.spread is not None and environment is not None:  # units: the scenario's (kT's energy unit)
            self = replace(self, spread=replace(self.spread, kT=environment.kT(units),
                                                height=environment.wall_height or float("inf")))
            from .share import steady_cases

            low = [c for c in steady_cases(replace(self.spread, given=uncertainty))
                   if self.spread.height + c.height <= 1.0]
            if low:
                raise ScenarioError(f"environment.wall.height: the stress case {low[0].name!r} puts the members at "
                                    f"{self.spread.height + low[0].height:g} a, at or below 1 (the bead touching the "
                                    "wall); raise the height or give a smaller [uncertainty] environment.height")
        if uncertainty is None or self.spread is None:
            return self
        both = [k for k in ("l", "c") if k in self.spread_keys]
        if both:
            raise ScenarioError(f"{PATH}.spread.{both[0]}: the spread comes from [uncertainty] in this scenario; "
                                f"remove {' and '.join(both)} here (or the [uncertainty] table)")
        uncertainty.check_heights(np.array([self.spread.height]), None, "an optimizer's candidate",
                                  remedy="give [environment] wall = { height = ... }")
        return check_size(replace(self, spread=replace(self.spread, given=uncertainty)))

    def cases(self) -> list:
        """robust_share: the stress cases every candidate's members are drawn under (each case's
        uncertainty formed here, so an impossible one is refused when the scenario is loaded)."""
        if not objectives.get(self.objective).stress_cases:
            return []
        from .share import steady_cases

        u = self.spread.uncertainty
        out = steady_cases(self.spread)
        for c in out:
            c.adjust(u)
        return out

    @property
    def field_class(self) -> str:
        return self.space.field_class

    @property
    def k(self) -> int:
        return self.space.k


def _bounds(data) -> dict:
    t = Table(data, f"{PATH}.vary")
    out = {}
    for name in list(data):
        out[name] = pair(t.take(name, "array"), f"{PATH}.vary.{name}")
    return out


def _numbers(data, path: str) -> dict:
    t = Table(data, path)
    return {name: t.number(name, required=True) for name in list(data)}


SWIMMER_STARTS = ("collapsed", "rest")


def _start(data):
    if data is None:
        return None
    if isinstance(data, str):
        raise ScenarioError(f"{PATH}.start: the search's starting design (a table), got {shown(data)}; to score the "
                            f"orbit a swimmer reaches from rest, write {PATH}.swimmer_start = \"rest\"")
    if isinstance(data, dict):
        return _numbers(data, f"{PATH}.start")
    if isinstance(data, list):
        if not data:
            raise ScenarioError(f"{PATH}.start: an empty list (give one table per pair)")
        out = []
        for i, item in enumerate(data):
            if not isinstance(item, dict):
                raise ScenarioError(f"{PATH}.start[{i}]: expected a table, got {type_name(item)}")
            out.append(_numbers(item, f"{PATH}.start[{i}]"))
        return out
    raise ScenarioError(f"{PATH}.start: expected a table (or a list of tables for contrast), got {type_name(data)}")


def _strategy(name: str) -> str:
    if name != DEFAULT_STRATEGY:
        from .cmaes import strategy_names

        known = strategy_names()
        if name not in known:
            raise ScenarioError(f"{PATH}.strategy: unknown evosax strategy {shown(name)} (known: {', '.join(known)})")
    return name


SEED_MAX = 2**32 - 1  # the search's random key (jax.random.key) holds 32 bits: a larger seed repeats a smaller one
SEED_RANGE = f"must be a whole number from 0 to {SEED_MAX} (the search's random key holds 32 bits)"


def seed_ok(n: int) -> bool:
    return 0 <= n <= SEED_MAX


def _spread(data, seed: int) -> SpreadSpec:
    """[optimize.spread] of the robust objectives."""
    path = f"{PATH}.spread"
    t = Table(data, path)
    sd = dict(check=lambda x: 0 <= x < 0.5, why="must be a relative standard deviation in [0, 0.5)")
    out = SpreadSpec(
        l=t.take("l", "number", 0.01, **sd), c=t.take("c", "number", 0.03, **sd),
        members=t.take("members", "int", 32, check=lambda n: n >= 4, why="must be >= 4"),
        quantile=t.take("quantile", "number", 0.05, check=lambda x: 0 <= x < 0.5, why="must lie in [0, 0.5)"),
        band=t.take("band", "number", 0.1, check=lambda x: 0 < x < 1, why="must lie in (0, 1)"),
        seed=t.seed("seed", seed),
        count=t.take("count", "int", 100, check=lambda n: n >= 1, why="must be >= 1"),
        fraction=t.take("fraction", "number", 0.9, check=lambda x: 0 < x <= 1, why="must lie in (0, 1]"),
        recheck=t.take("recheck", "int", 256, check=lambda n: n >= 4, why="must be >= 4"),
        tolerance=t.take("tolerance", "number", None, check=lambda x: 0 < x < 1, why="must lie in (0, 1)"),
        targets=tuple(t.take("targets", "numbers", [], check=lambda a: all(x != 0 for x in a),
                             why="must hold nonzero numbers (one design target per pair, units of a)")))
    t.done()
    return out


def _taking(key: str) -> str:
    """The objectives that take an [optimize] key, as a message names them."""
    taking = [repr(n) for n in objectives.names() if key in objectives.get(n).keys]
    return " or ".join([", ".join(taking[:-1]), taking[-1]] if len(taking) > 1 else taking)


def parse_optimize(data) -> OptimizeSpec:
    """Validate the [optimize] table and build its OptimizeSpec (see the module docstring
    and swarm.optimize.space for the keys, bounds and constraint handling)."""
    t = Table(data, PATH)
    field_class = t.take("field_class", "string", required=True, choices=registry.kinds(SPACE))
    objective = t.take("objective", "string", "velocity", choices=objectives.names())
    declared = objectives.get(objective)
    bounds = _bounds(t.take("vary", "table", required=True))
    fixed = _numbers(t.take("fixed", "table", {}), f"{PATH}.fixed")
    start = _start(t.raw("start"))
    k = t.take("k", "int", None, check=lambda n: n >= 2, why="must be >= 2 (pairs of swimmers and waveforms)")
    spread_data = t.take("spread", "table", None)
    if spread_data is not None and not declared.spread:
        raise ScenarioError(f"{PATH}.spread: only for objective = " + _taking(objectives.SPREAD))
    if not declared.pairs:
        if k is not None:
            raise ScenarioError(f"{PATH}.k: only for objective = " + _taking(objectives.PAIRS))
        if isinstance(start, list):
            raise ScenarioError(f"{PATH}.start: one table for objective = {objective!r}, got a list")
        k = 1
    else:
        if isinstance(start, list):
            if k is not None and k != len(start):
                raise ScenarioError(f"{PATH}.k: {k} pairs but {PATH}.start holds {len(start)} tables")
            if len(start) < 2:
                raise ScenarioError(f"{PATH}.start: contrast needs at least two pairs, got {len(start)} table")
            k = len(start)
        k = 2 if k is None else k
    population = t.take("population", "int", 32, check=lambda n: n >= 4, why="must be >= 4")
    generations = t.take("generations", "int", 150, check=lambda n: n >= 1, why="must be >= 1")
    seed = t.take("seed", "int", 0, check=seed_ok, why=SEED_RANGE)
    strategy = _strategy(t.take("strategy", "string", DEFAULT_STRATEGY))
    sigma = t.take("sigma", "number", 0.1, check=lambda x: 0 < x <= 1, why="must be in (0, 1]")
    patience = t.take("patience", "int", 30, check=lambda n: n >= 1, why="must be >= 1")
    min_improvement = t.number("min_improvement", 1e-5, nonneg=True)
    penalty = t.number("penalty", 1.0, nonneg=True)
    swimmer_start = t.take("swimmer_start", "string", "collapsed", choices=SWIMMER_STARTS)
    if swimmer_start not in declared.starts:
        takes = [n for n in objectives.names() if swimmer_start in objectives.get(n).starts]
        raise ScenarioError(f"{PATH}.swimmer_start: {swimmer_start!r} scores the {' and '.join(takes)} objectives, not "
                            f"{objective!r} (its members are scored from the collapsed start)")
    t.done()
    space = Space(field_class, bounds, fixed, start, k, PATH)
    spread = _spread(spread_data or {}, seed) if declared.spread else None
    if spread is not None and spread.targets and len(spread.targets) != k:
        raise ScenarioError(f"{PATH}.spread.targets: {len(spread.targets)} targets for {k} pairs")
    if spread is not None and not (field_class in registry.kinds(LIBRARY) and registry.get(field_class).schedulable):
        raise ScenarioError(f"{PATH}.field_class: {objective} writes a design scenario, which needs a schedulable "
                            f"kind ({', '.join(k for k in registry.kinds(LIBRARY) if registry.get(k).schedulable)})")
    return check_size(OptimizeSpec(space, objective, population, generations, seed, strategy, sigma, patience,
                                   min_improvement, penalty, spread, tuple(spread_data or ()), swimmer_start))


def check_size(spec: OptimizeSpec, key: str = f"{PATH}.population") -> OptimizeSpec:
    """Every swimmer count the search makes, checked by the one size bound before the optimizer
    allocates anything: one generation's swimmers (population x pairs x the objective's swimmers
    per pair: spread members, cases and waveforms for a robust objective; `key` names the
    population where it is refused, the --population option when that set it), a robust
    objective's re-check on fresh members (the best and the start x pairs x the same per pair
    with `recheck` members) and the written design scenario (pairs x count)."""
    declared, sp = objectives.get(spec.objective), spec.spread
    spec.cases()  # every stress case's uncertainty formed: an impossible one is refused here
    per = declared.swimmers_per_pair(spec)
    counts = [(key, f"one generation's swimmers (population x pairs{' x spread members' if per > 1 else ''}",
               [spec.population, spec.k, per], "a smaller population")]
    if declared.spread and sp is not None:
        counts.append((f"{PATH}.spread.count", "the design scenario's swimmers (pairs x count", [spec.k, sp.count],
                       "a smaller count"))
        fresh = -(-per * sp.recheck // max(sp.members, 1))  # the re-check's swimmers per pair
        counts.append((f"{PATH}.spread.recheck", "the re-check's fresh members (best and start x pairs x recheck "
                       "members per pair", [2, spec.k, fresh], "a smaller recheck"))
    for where, what, sizes, hint in counts:
        what = f"{where}: {what})"
        try:
            n = check_product(sizes, what, BYTES_PER_SWIMMER, hint)
        except TooLargeError as e:
            raise ScenarioError(str(e)) from None
        if n > INT32_MAX:
            raise ScenarioError(f"{what} = {n} swimmers; at most {INT32_MAX} can be launched")
    return spec
