"""[[swimmers]] groups: each design parameter is a number, a list (one swimmer per
element), or a distribution {uniform = [lo, hi]}, {normal = [mean, sd]},
{linspace = [a, b, n]}. Linspace keys form a product grid; each grid point (or list
element) is repeated `count` times, and distributions draw one value per swimmer.

Manufacturing spread around a nominal design: `spread = { l = 0.01, c = 0.03 }` gives
relative standard deviations (normal, seeded by the group's `seed`): every swimmer's
l1, l2 are multiplied by 1 + s_l z and c1, c2 by 1 + s_c z with independent standard
normal z (keys l1, l2, c1, c2 set one parameter, l and c both of a kind; lmax_i follows
l_i - lmin unless given). The draws come from their own stream, so the same seed and
count give the same members whatever else the group holds. The general form (bead gaps,
correlations, uniform or Student t draws) is `uncertainty = {...}` in the group or a
scenario's [uncertainty] table (swarm.scenario.uncertainty)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..limits import INT32_MAX, TooLargeError, check_swimmers
from ..groups import Group
from ..model import LABORATORY, MODEL_PARAMS
from ..population import REQUIRED_PARAMS, DesignError, Population
from .ranges import axis
from .schema import Table, shown
from .uncertainty import Uncertainty, parse_spread, parse_uncertainty

DESIGN_KEYS = MODEL_PARAMS  # the keys of a [[swimmers]] table: the design's and the laboratory's (m1, m2, m3, height)


def _form(v, path: str):
    """Classify a parameter value: ('number', x) | ('list', arr) | ('grid', arr) | ('draw', (kind, a, b))."""
    return axis(v, path)


def group_uncertainty(t: Table, path: str, default: Uncertainty | None) -> Uncertainty | None:
    """The group's uncertainty: its `spread` (the simple case) or `uncertainty` table, else
    the scenario's [uncertainty]; the scenario's field error and envelope apply to every group."""
    if t.has("spread") and t.has("uncertainty"):
        raise ScenarioError(f"{path}.spread: give spread or uncertainty, not both (put the spread into "
                            f"{path}.uncertainty.spread)")
    own = None
    if t.has("spread"):
        own = Uncertainty(parse_spread(t.raw("spread"), f"{path}.spread"), path=f"{path}.spread")
    elif t.has("uncertainty"):
        own = parse_uncertainty(t.raw("uncertainty"), f"{path}.uncertainty", top=False)
    if own is None:
        return default
    if default is not None:
        own = own.with_(amplitude=default.amplitude, slew=default.slew, scale=default.scale)
    return own


@dataclass(frozen=True)
class GroupSpec:
    """A parsed [[swimmers]] group: everything that draws its members, read and checked once
    when the scenario is loaded. `members()` draws the group as written; fresh members (a
    design's validation, a stress case) are drawn from here with another seed, count or
    uncertainty, never by reading the table again."""

    name: str
    path: str  # "swimmers[i]", for messages
    count: int
    seed: int
    lmin: float
    forms: dict  # {design key: (form, value)} (swarm.scenario.ranges.axis)
    uncertainty: Uncertainty | None  # the group's own, else the scenario's [uncertainty]
    points: int  # grid points or list elements (1 when neither)

    @property
    def spread(self) -> bool:
        """Whether the members differ by a manufacturing spread (an active uncertainty)."""
        return self.uncertainty is not None and self.uncertainty.active

    def check_size(self, count: int, what: str = ""):
        """`count` swimmers per grid point must fit in memory and in one launch."""
        n = self.points * count
        what = what or (f"{self.path}: {n} swimmers" + (f" ({self.points} grid points x count {count})"
                                                        if self.points > 1 else ""))
        try:
            check_swimmers(n, what)
        except TooLargeError as e:
            raise ScenarioError(str(e)) from None
        if n > INT32_MAX:
            raise ScenarioError(f"{what}: at most {INT32_MAX} swimmers can be launched")

    def members(self, seed: int | None = None, count: int | None = None, adjust=None) -> Population:
        """The group's swimmers (with `seed` and `count` instead of its own; `adjust(Uncertainty)
        -> Uncertainty` changes the uncertainty, as a stress case does)."""
        seed = self.seed if seed is None else seed
        count = self.count if count is None else count
        unc = self.uncertainty if adjust is None or self.uncertainty is None else adjust(self.uncertainty)
        grids = {k: v for k, (f, v) in self.forms.items() if f == "grid"}
        if grids:
            mesh = np.meshgrid(*grids.values(), indexing="ij")
            base = {k: m.ravel() for k, m in zip(grids, mesh)}
        else:
            base = {k: v for k, (f, v) in self.forms.items() if f == "list"}
        n = self.points * count
        rng = np.random.default_rng(seed)
        values = {}
        for k in DESIGN_KEYS:
            if k not in self.forms:
                continue
            f, v = self.forms[k]
            if f == "number":
                values[k] = np.full(n, v)
            elif f in ("grid", "list"):
                values[k] = np.repeat(base[k], count)
            else:
                kind, a, b = v
                values[k] = rng.uniform(a, b, n) if kind == "uniform" else rng.normal(a, b, n)
        if unc is not None:
            what = f"{self.path} ({self.name})"
            unc.check_heights(values.get("height", np.full(n, np.inf)), None, what)
            values = unc.apply(values, seed, n, self.lmin)
            unc.check_heights(values.get("height", np.full(n, np.inf)), values.get("height"), what)
        labels = [f"{self.path} ({self.name}) swimmer {j}" for j in range(n)]
        try:
            return Population(values["l1"], values["l2"], values["c1"], values["c2"], values.get("lmax1"),
                              values.get("lmax2"), lmin=self.lmin, labels=labels,
                              **{k: values[k] for k in LABORATORY if k in values})
        except DesignError as e:
            raise ScenarioError(f"{self.path}.{e.param}: {e}") from None


def read_group(data, gi: int, names: set, uncertainty: Uncertainty | None = None,
               height: float | None = None) -> GroupSpec:
    """One [[swimmers]] table, read and checked; `uncertainty` is the scenario's [uncertainty]
    (for groups without their own), `height` the [environment] wall's (for groups without their own)."""
    path = f"swimmers[{gi}]"
    t = Table(data, path)
    name = t.name("name")
    if name in names:
        raise ScenarioError(f"{path}.name: {shown(name)} is already used by another group")
    count = t.count("count", 1)
    seed = t.seed("seed")
    lmin = t.take("lmin", "number", 4.0, check=lambda x: x > 2, why="must exceed 2 (beads of radius 1 overlap)")
    unc = group_uncertainty(t, path, uncertainty)
    forms = {}
    for k in DESIGN_KEYS:
        v = t.value(k, required=k in REQUIRED_PARAMS)
        if v is not None:
            forms[k] = _form(v, f"{path}.{k}")
    t.done(("name", "count", "seed", "lmin", *DESIGN_KEYS, "spread", "uncertainty"))
    if height is not None and "height" not in forms:
        forms["height"] = ("number", float(height))
    grids = {k: v for k, (f, v) in forms.items() if f == "grid"}
    lists = {k: v for k, (f, v) in forms.items() if f == "list"}
    lengths = {v.size for v in lists.values()}
    if len(lengths) > 1:
        sizes = ", ".join(f"{k}: {v.size}" for k, v in lists.items())
        raise ScenarioError(f"{path}: lists must have equal lengths ({sizes})")
    if grids and lists:
        raise ScenarioError(f"{path}: use lists or linspace grids, not both ({sorted(lists)[0]}, {sorted(grids)[0]})")
    points = math.prod(g.size for g in grids.values()) if grids else next(iter(lists.values())).size if lists else 1
    spec = GroupSpec(name, path, count, seed, lmin, forms, unc, points)
    spec.check_size(count)
    return spec


def parse_swimmers(data, uncertainty: Uncertainty | None = None, height: float | None = None
                   ) -> tuple[Population, list[Group], list[GroupSpec]]:
    """The [[swimmers]] groups: their population, the groups in it and what draws each
    (`height`: the [environment] wall's, for groups that give none)."""
    if not isinstance(data, list) or not data or not all(isinstance(g, dict) for g in data):
        raise ScenarioError("swimmers: expected one or more [[swimmers]] tables")
    parts, groups, specs, start = [], [], [], 0
    for gi, g in enumerate(data):
        spec = read_group(g, gi, {s.name for s in specs}, uncertainty, height)
        pop = spec.members()
        specs.append(spec)
        parts.append(pop)
        groups.append(Group(spec.name, start, start + pop.size))
        start += pop.size
    return Population.concat(parts), groups, specs
