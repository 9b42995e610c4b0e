"""[[swimmers]] groups: each design parameter is a number, a list (one swimmer per
element), or a distribution {uniform = [lo, hi]}, {normal = [mean, sd]},
{linspace = [a, b, n]}. Linspace keys form a product grid; each grid point (or list
element) is repeated `count` times, and distributions draw one value per swimmer."""

from __future__ import annotations


import numpy as np

from ..errors import ScenarioError
from ..groups import Group
from ..population import PARAMS, REQUIRED_PARAMS, DesignError, Population
from .schema import Table, type_name

DESIGN_KEYS = PARAMS  # the design keys of a [[swimmers]] table


def _form(v, path: str):
    """Classify a parameter value: ('number', x) | ('list', arr) | ('grid', arr) | ('draw', (kind, a, b))."""
    if isinstance(v, bool) or not isinstance(v, (int, float, list, dict)):
        raise ScenarioError(f"{path}: expected a number, a list or a distribution table, got {type_name(v)} {v!r}")
    if isinstance(v, (int, float)):
        return "number", float(v)
    if isinstance(v, list):
        if not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise ScenarioError(f"{path}: a list must hold one or more numbers")
        return "list", np.array(v, float)
    if len(v) != 1:
        raise ScenarioError(f"{path}: a distribution has exactly one key: uniform, normal or linspace")
    (kind, args), = v.items()
    if kind not in ("uniform", "normal", "linspace"):
        raise ScenarioError(f"{path}.{kind}: unknown distribution (use uniform, normal or linspace)")
    want = 3 if kind == "linspace" else 2
    if not isinstance(args, list) or len(args) != want or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in args):
        raise ScenarioError(f"{path}.{kind}: expected {want} numbers, got {args!r}")
    a, b = float(args[0]), float(args[1])
    if kind == "uniform" and not a < b:
        raise ScenarioError(f"{path}.uniform: lower bound must be below upper bound, got {args!r}")
    if kind == "normal" and b < 0:
        raise ScenarioError(f"{path}.normal: standard deviation must be >= 0, got {b!r}")
    if kind == "linspace":
        n = args[2]
        if int(n) != n or n < 1:
            raise ScenarioError(f"{path}.linspace: the count must be a whole number >= 1, got {n!r}")
        return "grid", np.linspace(a, b, int(n))
    return "draw", (kind, a, b)


def parse_group(data, gi: int, names: set) -> tuple[str, Population]:
    path = f"swimmers[{gi}]"
    t = Table(data, path)
    name = t.take("name", "string", required=True, check=lambda s: s.strip() != "", why="must not be empty")
    if name in names:
        raise ScenarioError(f"{path}.name: {name!r} is already used by another group")
    count = t.take("count", "int", 1, check=lambda n: n >= 1, why="must be >= 1")
    seed = t.take("seed", "int", 0)
    lmin = t.take("lmin", "number", 4.0, check=lambda x: x > 2, why="must exceed 2 (beads of radius 1 overlap)")
    forms = {}
    for k in DESIGN_KEYS:
        if t.has(k):
            forms[k] = _form(t.raw(k), f"{path}.{k}")
        elif k in REQUIRED_PARAMS:
            raise ScenarioError(f"{path}.{k}: missing (required)")
    t.done()
    grids = {k: v for k, (f, v) in forms.items() if f == "grid"}
    lists = {k: v for k, (f, v) in forms.items() if f == "list"}
    lengths = {v.size for v in lists.values()}
    if len(lengths) > 1:
        sizes = ", ".join(f"{k}: {v.size}" for k, v in lists.items())
        raise ScenarioError(f"{path}: lists must have equal lengths ({sizes})")
    if grids and lists:
        raise ScenarioError(f"{path}: use lists or linspace grids, not both ({sorted(lists)[0]}, {sorted(grids)[0]})")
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
    labels = [f"{path} ({name}) swimmer {j}" for j in range(n)]
    try:
        pop = Population(values["l1"], values["l2"], values["c1"], values["c2"], values.get("lmax1"),
                         values.get("lmax2"), lmin=lmin, labels=labels)
    except DesignError as e:
        raise ScenarioError(f"{path}.{e.param}: {e}") from None
    return name, pop


def parse_swimmers(data) -> tuple[Population, list[Group]]:
    if not isinstance(data, list) or not data or not all(isinstance(g, dict) for g in data):
        raise ScenarioError("swimmers: expected one or more [[swimmers]] tables")
    parts, groups, names, start = [], [], set(), 0
    for gi, g in enumerate(data):
        name, pop = parse_group(g, gi, names)
        names.add(name)
        parts.append(pop)
        groups.append(Group(name, start, start + pop.size))
        start += pop.size
    return Population.concat(parts), groups
