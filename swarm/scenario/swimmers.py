"""[[swimmers]] groups: each design parameter is a number, a list (one swimmer per
element), or a distribution {uniform = [lo, hi]}, {normal = [mean, sd]},
{linspace = [a, b, n]}. Linspace keys form a product grid; each grid point (or list
element) is repeated `count` times, and distributions draw one value per swimmer."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..limits import INT32_MAX, TooLargeError, check_swimmers
from ..population import DesignError, Population
from .schema import Table, type_name

DESIGN_KEYS = ("l1", "l2", "c1", "c2", "lmax1", "lmax2")


@dataclass(frozen=True)
class Group:
    """A named group of swimmers: population[start:stop]."""

    name: str
    start: int
    stop: int

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)

    @property
    def count(self) -> int:
        return self.stop - self.start


def _form(v, path: str):
    """Classify a parameter value: ('number', x) | ('list', arr) | ('grid', arr) | ('draw', (kind, a, b))."""
    if isinstance(v, bool) or not isinstance(v, (int, float, list, dict)):
        raise ScenarioError(f"{path}: expected a number, a list or a distribution table, got {type_name(v)} {v!r}")
    if isinstance(v, (int, float)):
        return "number", float(v)
    if isinstance(v, list):
        if not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise ScenarioError(f"{path}: a list must hold one or more numbers")
        arr = np.array(v, float)
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ScenarioError(f"{path}[{bad[0]}]: must be finite, got {v[bad[0]]!r}")
        return "list", arr
    if len(v) != 1:
        raise ScenarioError(f"{path}: a distribution has exactly one key: uniform, normal or linspace")
    (kind, args), = v.items()
    if kind not in ("uniform", "normal", "linspace"):
        raise ScenarioError(f"{path}.{kind}: unknown distribution (use uniform, normal or linspace)")
    want = 3 if kind == "linspace" else 2
    if not isinstance(args, list) or len(args) != want or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in args):
        raise ScenarioError(f"{path}.{kind}: expected {want} numbers, got {args!r}")
    for i, x in enumerate(args):
        if not math.isfinite(x):
            raise ScenarioError(f"{path}.{kind}[{i}]: must be finite, got {x!r}")
    a, b = float(args[0]), float(args[1])
    if kind == "uniform" and not a < b:
        raise ScenarioError(f"{path}.uniform: lower bound must be below upper bound, got {args!r}")
    if kind == "normal" and b < 0:
        raise ScenarioError(f"{path}.normal: standard deviation must be >= 0, got {b!r}")
    if kind == "normal":
        b = abs(b)  # -0.0 is a standard deviation of 0
    if kind == "linspace":
        n = args[2]
        if int(n) != n or n < 1:
            raise ScenarioError(f"{path}.linspace: the count must be a whole number >= 1, got {n!r}")
        check_swimmers(n, f"{path}.linspace: {int(n)} points")
        return "grid", (a, b, int(n))
    return "draw", (kind, a, b)


def parse_group(data, gi: int, names: set) -> tuple[str, Population]:
    path = f"swimmers[{gi}]"
    t = Table(data, path)
    name = t.name("name")
    if name in names:
        raise ScenarioError(f"{path}.name: {name!r} is already used by another group")
    count = t.count("count", 1)
    seed = t.take("seed", "int", 0, check=lambda n: 0 <= n < 2**128, why="must be a whole number >= 0")
    lmin = t.take("lmin", "number", 4.0, check=lambda x: x > 2, why="must exceed 2 (beads of radius 1 overlap)")
    forms = {}
    for k in DESIGN_KEYS:
        if t.has(k):
            forms[k] = _form(t.raw(k), f"{path}.{k}")
        elif k in ("l1", "l2", "c1", "c2"):
            raise ScenarioError(f"{path}.{k}: missing (required)")
    t.done(("name", "count", "seed", "lmin", *DESIGN_KEYS))
    grids = {k: v for k, (f, v) in forms.items() if f == "grid"}
    lists = {k: v for k, (f, v) in forms.items() if f == "list"}
    lengths = {v.size for v in lists.values()}
    if len(lengths) > 1:
        sizes = ", ".join(f"{k}: {v.size}" for k, v in lists.items())
        raise ScenarioError(f"{path}: lists must have equal lengths ({sizes})")
    if grids and lists:
        raise ScenarioError(f"{path}: use lists or linspace grids, not both ({sorted(lists)[0]}, {sorted(grids)[0]})")
    nbase = math.prod(g[2] for g in grids.values()) if grids else next(iter(lists.values())).size if lists else 1
    what = f"{path}: {nbase * count} swimmers" + (f" ({nbase} grid points x count {count})" if nbase > 1 else "")
    try:
        check_swimmers(nbase * count, what)
    except TooLargeError as e:
        raise ScenarioError(str(e)) from None
    if nbase * count > INT32_MAX:
        raise ScenarioError(f"{what}: at most {INT32_MAX} swimmers can be launched")
    grids = {k: np.linspace(*g) for k, g in grids.items()}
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
