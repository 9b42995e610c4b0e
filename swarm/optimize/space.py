"""The search space of a design optimization: which swimmer and field parameters vary and
within which bounds, how a point of the unit cube becomes swimmer designs and fields, and
how candidates that break a constraint are handled.

The optimizer works in the unit cube: every varied parameter is mapped linearly from its
bounds [lo, hi] to [0, 1]. A candidate with K swimmer/waveform pairs is K blocks of the
varied parameters, one block per pair (K = 1 for the velocity objective).

Constraint handling, in this order:

1. Box (the `vary` bounds, which must lie inside the paper's domain: `DOMAIN` for the swimmer
   parameters, the field kind's declared bounds for its parameters, docs/pages/reference/fields.md): a candidate
   outside the unit cube is clipped onto it (repair) and evaluated there; its fitness
   loses `penalty * d^2`, d the Euclidean distance it was moved (in unit-cube coordinates),
   so the search distribution is pulled back inside instead of piling up on the faces.
2. Bead separation l - lmax >= 4 (SPEC section 1): an explicit lmax_i above l_i - 4 is
   lowered to l_i - 4 (repair). With lmin (default 4) lmax_i = l_i - lmin holds it anyway.
3. Safety (SPEC section 2, |h| <= 1 after clipping, |dh/dt| <= 0.59): the domain keeps
   triangle dbdt <= 0.59 and clip <= 1, and cosine hmin, hmax in [0, 1] and dbdt <= 0.59.
   A cosine given by omega whose peak slew omega (hmax - hmin) / 2 exceeds 0.59 gets omega
   lowered to the slew limit (repair). A slew rate neither varied nor fixed is the slew
   limit 0.59 (the parameter's `search_default`).
4. What cannot be repaired is infeasible and not simulated: a triangle with |hi - lo| <
   MIN_GAP, a cosine with hmax - hmin < MIN_GAP (each kind's `search_violation`), lmax <= 0. Such a candidate gets the
   fitness FAIL - violation (FAIL = -10, below every real score), graded by how far it
   is from feasible; so does a candidate whose integration fails (any status but ok).
"""

from __future__ import annotations


import numpy as np

from ..errors import ScenarioError
from ..fields import Field, registry
from ..fields.registry import MIN_GAP, SPACE, params_for
from ..population import PARAMS, REQUIRED_PARAMS
from ..scenario.schema import shown

SWIMMER_PARAMS = (*REQUIRED_PARAMS, "lmin", *PARAMS[4:])
LMIN = 4.0  # l - lmax >= LMIN (surfaces one diameter apart)
FAIL = -10.0  # fitness of an infeasible or failed candidate (minus its violation)
__all__ = ["DOMAIN", "FAIL", "LMIN", "MIN_GAP", "SWIMMER_PARAMS", "Space"]

# hard limits of every swimmer parameter: (lower, upper, lower bound excluded); a field
# parameter's are declared by its kind (Param.bounds)
DOMAIN = {"l1": (5.0, 50.0, False), "l2": (5.0, 50.0, False), "c1": (1.0, 20.0, False), "c2": (1.0, 20.0, False),
          "lmin": (LMIN, 50.0, False), "lmax1": (0.0, 50.0 - LMIN, True), "lmax2": (0.0, 50.0 - LMIN, True)}


def _in_domain(bounds, v: float) -> bool:
    lo, hi, open_lo = bounds
    return (v > lo if open_lo else v >= lo) and v <= hi


def _domain_text(bounds) -> str:
    lo, hi, open_lo = bounds
    return f"{'(' if open_lo else '['}{lo:g}, {hi:g}]"


class Space:
    """Bounds, fixed values and start of an optimization over K swimmer/waveform pairs.

    field_class: a field kind registered for optimization spaces ("triangle", "cosine");
    its parameters and their bounds come from the kind (swarm.fields.registry); bounds: {name: (lo, hi)} of the varied parameters;
    fixed: {name: value}; start: {name: value} (used for every pair) or a list of K such
    tables, missing names starting mid-range; k: number of pairs. Invalid input raises
    ScenarioError naming the key path under `path` (e.g. "optimize.vary.l1").
    """

    def __init__(self, field_class: str, bounds: dict, fixed: dict | None = None, start=None, k: int = 1,
                 path: str = "optimize"):
        if field_class not in registry.kinds(SPACE):
            raise ScenarioError(f"{path}.field_class: must be one of {', '.join(map(repr, registry.kinds(SPACE)))}, "
                                f"got {shown(field_class)}")
        self.field_class, self.k = field_class, int(k)
        self.field_kind = cls = registry.get(field_class)
        fparams = params_for(cls, SPACE)
        self.field_params = tuple(p.name for p in fparams)
        self.domain = {**DOMAIN, **{p.name: p.bounds for p in fparams}}
        allowed = SWIMMER_PARAMS + self.field_params
        fixed = dict(fixed or {})
        if not bounds:
            raise ScenarioError(f"{path}.vary: give at least one parameter to vary")
        for where, table in (("vary", bounds), ("fixed", fixed)):
            for name in table:
                if name not in allowed:
                    raise ScenarioError(f"{path}.{where}.{name}: not a parameter of the {field_class} class "
                                        f"(known: {', '.join(allowed)})")
        for name in bounds:
            if name in fixed:
                raise ScenarioError(f"{path}.fixed.{name}: also in {path}.vary (give it in one of them)")
        self.names = tuple(n for n in allowed if n in bounds)
        lower, upper = [], []
        for n in self.names:
            lo, hi = (float(v) for v in bounds[n])
            if not lo < hi:
                raise ScenarioError(f"{path}.vary.{n}: lower bound must be below upper bound, got [{lo:g}, {hi:g}]")
            if not (_in_domain(self.domain[n], lo) and _in_domain(self.domain[n], hi)):
                raise ScenarioError(f"{path}.vary.{n}: bounds [{lo:g}, {hi:g}] leave the allowed domain "
                                    f"{_domain_text(self.domain[n])}")
            lower.append(lo)
            upper.append(hi)
        self.lower, self.upper = np.array(lower), np.array(upper)
        for n, v in fixed.items():
            if not _in_domain(self.domain[n], float(v)):
                raise ScenarioError(f"{path}.fixed.{n}: {shown(v)} is outside the allowed domain "
                                    f"{_domain_text(self.domain[n])}")
        problem = registry.one_of_problem(cls, {n for n in self.field_params if n in bounds or n in fixed}, SPACE)
        if problem:
            key, message = problem
            where = "fixed" if key in fixed else "vary"
            raise ScenarioError(f"{path}.{where}.{key}: {message}" if key else f"{path}: {message}")
        grouped = {n for group in cls.ONE_OF for n in group}
        for group in cls.ONE_OF:  # none of a group given: its first member's search default
            if not any(n in bounds or n in fixed for n in group):
                fixed[group[0]] = next(p.search_default for p in fparams if p.name == group[0])
        needed = (*REQUIRED_PARAMS, *(p.name for p in fparams if p.required and p.search_default is None
                                      and p.name not in grouped))
        for n in needed:
            if n not in bounds and n not in fixed:
                raise ScenarioError(f"{path}.vary.{n}: missing (the {field_class} class needs {n} in "
                                    f"{path}.vary or {path}.fixed)")
        defaults = {"lmin": LMIN, **{p.name: p.search_default if p.required else p.default for p in fparams
                                     if p.name not in grouped}}
        for n, v in defaults.items():
            if v is not None and n not in bounds and n not in fixed:
                fixed[n] = v
        self.fixed = {n: float(v) for n, v in fixed.items()}
        self.x0 = self._start(start, path)

    def _start(self, start, path: str) -> np.ndarray:
        tables = start if isinstance(start, list) else [start or {}] * self.k
        if len(tables) != self.k:
            raise ScenarioError(f"{path}.start: {len(tables)} start tables for {self.k} pairs")
        blocks = []
        for i, table in enumerate(tables):
            where = f"{path}.start" + (f"[{i}]" if isinstance(start, list) else "")
            u = np.full(len(self.names), 0.5)
            for n, v in (table or {}).items():
                if n not in self.names:
                    raise ScenarioError(f"{where}.{n}: not a varied parameter (only {path}.vary keys start)")
                j = self.names.index(n)
                if not self.lower[j] <= float(v) <= self.upper[j]:
                    raise ScenarioError(f"{where}.{n}: {shown(v)} is outside {path}.vary.{n} = "
                                        f"[{self.lower[j]:g}, {self.upper[j]:g}]")
                u[j] = (float(v) - self.lower[j]) / (self.upper[j] - self.lower[j])
            blocks.append(u)
        return np.concatenate(blocks)

    # --- geometry ----------------------------------------------------------------------

    @property
    def d(self) -> int:
        """Varied parameters per pair."""
        return len(self.names)

    @property
    def dim(self) -> int:
        """Dimension of the search (K blocks of d)."""
        return self.k * self.d

    def labels(self) -> list[str]:
        """Name of every search coordinate: 'l1', ... or, for K > 1, 'l1[0]', ..."""
        if self.k == 1:
            return list(self.names)
        return [f"{n}[{i}]" for i in range(self.k) for n in self.names]

    def clip(self, u) -> tuple[np.ndarray, np.ndarray]:
        """(u clipped onto the unit cube, squared distance moved) for points u (n, dim)."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        c = np.clip(u, 0.0, 1.0)
        return c, np.sum((u - c) ** 2, axis=1)

    def values(self, u) -> np.ndarray:
        """Physical values (n, K, d) of points u (n, dim) inside the unit cube."""
        u = np.atleast_2d(np.asarray(u, dtype=float)).reshape(-1, self.k, self.d)
        return self.lower + u * (self.upper - self.lower)

    def to_unit(self, values) -> np.ndarray:
        """Inverse of `values`: (n, K, d) physical values to points (n, dim)."""
        v = np.asarray(values, dtype=float).reshape(-1, self.k, self.d)
        return ((v - self.lower) / (self.upper - self.lower)).reshape(v.shape[0], -1)

    # --- candidates --------------------------------------------------------------------

    def parameters(self, values) -> tuple[dict, np.ndarray]:
        """Every parameter of every pair, after repair: ({name: (n, K) array}, violation (n, K)).

        Names: l1, l2, c1, c2, lmax1, lmax2 and the field's parameters. violation > 0
        marks a pair that cannot be built (see the module docstring)."""
        v = np.asarray(values, dtype=float).reshape(-1, self.k, self.d)
        shape = v.shape[:2]
        p = {n: np.full(shape, val) for n, val in self.fixed.items()}
        for j, n in enumerate(self.names):
            p[n] = v[..., j].copy()
        violation = np.zeros(shape)
        for s in ("1", "2"):
            l = p["l" + s]
            lmax = p.get("lmax" + s)
            lmax = l - p["lmin"] if lmax is None else np.minimum(lmax, l - LMIN)
            violation += np.where(lmax > 0, 0.0, 1e-3 - lmax)
            p["lmax" + s] = lmax
        p.pop("lmin", None)
        violation += self.field_kind.search_violation(p)
        return p, violation

    def field(self, p: dict, idx) -> Field:
        """The field of pair `idx` (an index into the (n, K) arrays of `parameters`)."""
        return registry.build(self.field_kind, {n: float(p[n][idx]) for n in self.field_params if n in p}, SPACE)

    def describe(self, p: dict, c: int = 0) -> list[dict]:
        """Plain dicts of candidate c, one per pair: {"swimmer": {...}, "field": {kind, ...}}."""
        out = []
        for i in range(self.k):
            sw = {n: float(p[n][c, i]) for n in PARAMS}
            fld = {"kind": self.field_class}
            fld.update({n: float(p[n][c, i]) for n in self.field_params if n in p})
            out.append({"swimmer": sw, "field": fld})
        return out

    def __repr__(self) -> str:
        return (f"Space({self.field_class}, k={self.k}, vary={list(self.names)}, "
                f"fixed={self.fixed})")
