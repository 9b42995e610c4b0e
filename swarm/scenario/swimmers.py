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

import numpy as np

from ..errors import ScenarioError
from ..limits import INT32_MAX, TooLargeError, check_swimmers
from ..groups import Group
from ..model import LABORATORY, MODEL_PARAMS
from ..population import REQUIRED_PARAMS, DesignError, Population
from .ranges import axis
from .schema import Table, shown
from .uncertainty import Uncertainty, parse_spread, parse_uncertainty

DESIGN_KEYS = MODEL_PARAMS  # the design keys of a [[swimmers]] table and the laboratory's (m1, m2, m3, height)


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
        own = Uncertainty(parse_spread(t.raw("spread"), f"{path}.spread"))
    elif t.has("uncertainty"):
        own = parse_uncertainty(t.raw("uncertainty"), f"{path}.uncertainty", top=False)
    if own is None:
        return default
    if default is not None:
        own = own.with_(amplitude=default.amplitude, slew=default.slew, scale=default.scale)
    return own


def parse_group(data, gi: int, names: set, uncertainty: Uncertainty | None = None,
                adjust=None, height: float | None = None) -> tuple[str, Population]:
    """One [[swimmers]] group; `uncertainty` is the scenario's [uncertainty] (for groups
    without their own), `adjust(Uncertainty) -> Uncertainty` changes it (a stress case),
    `height` the [environment] wall's height for a group that gives none."""
    path = f"swimmers[{gi}]"
    t = Table(data, path)
    name = t.name("name")
    if name in names:
        raise ScenarioError(f"{path}.name: {shown(name)} is already used by another group")
    count = t.count("count", 1)
    seed = t.take("seed", "int", 0, check=lambda n: 0 <= n < 2**128, why="must be a whole number >= 0")
    lmin = t.take("lmin", "number", 4.0, check=lambda x: x > 2, why="must exceed 2 (beads of radius 1 overlap)")
    unc = group_uncertainty(t, path, uncertainty)
    if adjust is not None and unc is not None:
        unc = adjust(unc)
    forms = {}
    for k in DESIGN_KEYS:
        v = t.value(k, required=k in REQUIRED_PARAMS)
        if v is not None:
            forms[k] = _form(v, f"{path}.{k}")
    t.done(("name", "count", "seed", "lmin", *DESIGN_KEYS, "spread", "uncertainty"))
    grids = {k: v for k, (f, v) in forms.items() if f == "grid"}
    lists = {k: v for k, (f, v) in forms.items() if f == "list"}
    lengths = {v.size for v in lists.values()}
    if len(lengths) > 1:
        sizes = ", ".join(f"{k}: {v.size}" for k, v in lists.items())
        raise ScenarioError(f"{path}: lists must have equal lengths ({sizes})")
    if grids and lists:
        raise ScenarioError(f"{path}: use lists or linspace grids, not both ({sorted(lists)[0]}, {sorted(grids)[0]})")
    nbase = math.prod(g.size for g in grids.values()) if grids else next(iter(lists.values())).size if lists else 1
    what = f"{path}: {nbase * count} swimmers" + (f" ({nbase} grid points x count {count})" if nbase > 1 else "")
    try:
        check_swimmers(nbase * count, what)
    except TooLargeError as e:
        raise ScenarioError(str(e)) from None
    if nbase * count > INT32_MAX:
        raise ScenarioError(f"{what}: at most {INT32_MAX} swimmers can be launched")
    values = {}
    if grids:
        mesh = np.meshgrid(*grids.values(), indexing="ij")
        base = {k: m.ravel() for k, m in zip(grids, mesh)}
    else:
        base = lists
    nbase = next(iter(base.values())).size if base else 1
    n = nbase * count
    rng = np.random.default_rng(seed)
    for k in DESIGN_KEYS:
        if k not in forms:
            continue
        f, v = forms[k]
        if f == "number":
            values[k] = np.full(n, v)
        elif f in ("grid", "list"):
            values[k] = np.repeat(base[k], count)
        else:
            kind, a, b = v
            values[k] = rng.uniform(a, b, n) if kind == "uniform" else rng.normal(a, b, n)
    if unc is not None:
        values = unc.apply(values, seed, n, lmin)
    if height is not None and "height" not in values:
        values["height"] = np.full(n, float(height))
    labels = [f"{path} ({name}) swimmer {j}" for j in range(n)]
    try:
        pop = Population(values["l1"], values["l2"], values["c1"], values["c2"], values.get("lmax1"),
                         values.get("lmax2"), lmin=lmin, labels=labels, **{k: values[k] for k in LABORATORY if k in values})
    except DesignError as e:
        raise ScenarioError(f"{path}.{e.param}: {e}") from None
    return name, pop


def parse_swimmers(data, uncertainty: Uncertainty | None = None, height: float | None = None
                   ) -> tuple[Population, list[Group]]:
    if not isinstance(data, list) or not data or not all(isinstance(g, dict) for g in data):
        raise ScenarioError("swimmers: expected one or more [[swimmers]] tables")
    parts, groups, names, start = [], [], set(), 0
    for gi, g in enumerate(data):
        name, pop = parse_group(g, gi, names, uncertainty, height=height)
        names.add(name)
        parts.append(pop)
        groups.append(Group(name, start, start + pop.size))
        start += pop.size
    return Population.concat(parts), groups
