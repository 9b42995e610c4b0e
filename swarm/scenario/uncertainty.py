"""Manufacturing and field uncertainty as data: one `[uncertainty]` table for every group of
a scenario, or `uncertainty = {...}` inside a [[swimmers]] group (the group's own wins).

    [uncertainty]
    spread = { l = 0.01, c = 0.03, g = 0.01 }   # relative standard deviations
    kind = "normal"                              # "normal", "uniform" or "t" (Student t, with dof)
    dof = 3                                      # kind "t" only: degrees of freedom (> 2)
    shared = [["l1", "l2"], ["c1", "c2"]]        # parameters that take one draw together
    correlation = { l1-c1 = 0.5 }                # or correlation coefficients of pairs
    field = { amplitude = 0.02, slew = 0.01 }    # relative error of h (calibration) and of dh/dt
    environment = { temperature = 5, height = 0.2 }  # the chamber's temperature (K) and wall height (a) errors
    batch = { m = 0.05 }                         # sd of one family's common magnetic factor (a batch effect)
    scale = [1.0, 1.5]                           # the spread envelope a design is made for

Parameters: l1, l2 (rest lengths), c1, c2 (stiffness), the bead gaps g1, g2 with
g_i = l_i - lmax_i (nominally lmin, or l_i - lmax_i where lmax_i is given), the beads'
magnetic factors m1, m2, m3 (nominal 1 unless the group gives them) and the beads' centre
height above the wall. Shorthands: l (l1 and l2), c (c1, c2), g (g1, g2), m (m1, m2, m3),
each parameter of a shorthand drawn on its own. A member's parameter p is
p_nominal (1 + s_p z_p), the height's height_nominal + s_height z_height (ABSOLUTE: its spread
is a standard deviation in units of a, not a relative one): z is one standardized draw (mean 0,
standard deviation 1) of the kind per member and parameter, mixed by the correlation
(z = L u with L L^T the correlation matrix, u independent), so every kind has the same
standard deviation; lmax_i = l_i - g_i. Without a gap spread lmax_i follows l_i - lmin (or
stays as given), as before. A drawn height must stay above 1 (the bead touching the wall):
a member drawn at or below it is refused, naming the key (`Uncertainty.check_heights`).

The draws come from the stream (seed, SPREAD_STREAM) in the order of UNCERTAIN, so
`spread = { l = 0.01, c = 0.03 }` (normal, independent: the simple case) gives the same
members for the same seed as it always did (the parameters added later are drawn after the
earlier ones and leave their draws unchanged).

The field error is one value per experiment, shared by every swimmer (a coil calibration):
it is not drawn per member; a design's stress certificate plays the schedule at
h (1 +- amplitude) and dh/dt (1 +- slew). So are the environment's errors: the certificate
plays it with every member's height +- the height error (swimmers on a wall) and at the
[environment] temperature + its error (under thermal noise). `batch.m` is the relative sd of a
family's common magnetic factor: every bead of every member of one family scaled by one draw
(a fabrication batch), one draw per family; `swarm control` learns it with this prior
(control.unknowns "magnetic"). `scale` multiplies every spread: members are drawn
at its first value, the design is certified at every value of the envelope.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import ScenarioError
from ..model import LABORATORY, NOMINAL
from .schema import Table, shown

UNCERTAIN = ("l1", "l2", "c1", "c2", "g1", "g2", "m1", "m2", "m3", "height")  # drawn in this order
SHORTHANDS = {"l": ("l1", "l2"), "c": ("c1", "c2"), "g": ("g1", "g2"), "m": ("m1", "m2", "m3")}
MAGNETIC = SHORTHANDS["m"]
ABSOLUTE = ("height",)  # spreads that are standard deviations in the parameter's unit (a), not relative ones
KINDS = ("normal", "uniform", "t")
SPREAD_STREAM = 721  # second seed word of the spread's random stream (independent of the distributions')
MAX_SPREAD = 0.5
MAX_HEIGHT_SPREAD = 10.0  # a: beyond any floor a swimmer could sit on
GROUP_KEYS = ("spread", "kind", "dof", "shared", "correlation")
TOP_KEYS = (*GROUP_KEYS, "field", "environment", "batch", "scale")


@dataclass(frozen=True)
class Uncertainty:
    """What a fabrication run and the coils do to a design (module docstring)."""

    spread: dict = field(default_factory=dict)  # {parameter: relative sd (ABSOLUTE ones: sd in a)}
    kind: str = "normal"
    dof: float | None = None
    correlation: tuple = ()  # ((p, q, rho), ...) pairs
    amplitude: float = 0.0  # relative error of h, one per experiment
    slew: float = 0.0  # relative error of dh/dt, one per experiment
    temperature_error: float = 0.0  # K: the chamber's temperature error, one per experiment
    height_error: float = 0.0  # a: the wall height's error, one per experiment
    batch_magnetic: float = 0.0  # relative sd of a family's common magnetic factor, one draw per family
    scale: tuple = (1.0,)  # the envelope; members are drawn at scale[0]
    path: str = field(default="uncertainty", compare=False)  # the key it was written at, for messages

    @property
    def active(self) -> bool:
        return any(v > 0 for v in self.spread.values())

    def with_(self, **kw) -> Uncertainty:
        return replace(self, **kw)

    def matrix(self) -> np.ndarray:
        """The correlation matrix over UNCERTAIN."""
        r = np.eye(len(UNCERTAIN))
        for p, q, rho in self.correlation:
            i, j = UNCERTAIN.index(p), UNCERTAIN.index(q)
            r[i, j] = r[j, i] = rho
        return r

    def standard(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(len(UNCERTAIN), n) independent draws of the kind, each with mean 0 and sd 1."""
        if self.kind == "uniform":
            r3 = np.sqrt(3.0)
            return np.array([rng.uniform(-r3, r3, n) for _ in UNCERTAIN])
        if self.kind == "t":
            f = np.sqrt((self.dof - 2.0) / self.dof)
            return np.array([f * rng.standard_t(self.dof, n) for _ in UNCERTAIN])
        return np.array([rng.standard_normal(n) for _ in UNCERTAIN])

    def draw(self, seed: int, n: int) -> dict[str, np.ndarray]:
        """{parameter: 1 + s z} for every parameter with a spread (scaled by scale[0]); for an
        ABSOLUTE one its offset s z (units of a) instead (`perturb` applies either)."""
        # seeds below 2^32: the stream they always had; larger seeds add their high word
        low, high = int(seed) & 0xFFFFFFFF, int(seed) >> 32
        rng = np.random.default_rng([low, SPREAD_STREAM, *([high] if high else [])])
        z = self.standard(rng, n)
        if self.correlation:
            z = psd_cholesky(self.matrix()) @ z
        s = self.scale[0]
        return {p: (0.0 if p in ABSOLUTE else 1.0) + s * self.spread[p] * z[i] for i, p in enumerate(UNCERTAIN)
                if self.spread.get(p, 0) > 0}

    def apply(self, values: dict, seed: int, n: int, lmin: float) -> dict:
        """The members' l1, l2, c1, c2, m1, m2, m3, height (and lmax1, lmax2 with a gap spread)
        from the nominal values (a laboratory parameter absent: its swarm.model.NOMINAL value)."""
        if not self.active:
            return values
        f = self.draw(seed, n)
        values = {**{k: np.full(n, NOMINAL[k]) for k in LABORATORY if k in f}, **values}
        out = {k: perturb(k, v, f[k]) if k in f else v for k, v in values.items()}
        for s in ("1", "2"):
            if "g" + s in f:
                l_nom = values["l" + s]
                gap = l_nom - values["lmax" + s] if "lmax" + s in values else np.full(n, lmin)
                out["lmax" + s] = out["l" + s] - gap * f["g" + s]
        return out

    @property
    def spread_path(self) -> str:
        """The key of the spreads, for messages ("swimmers[0].spread", "uncertainty.spread")."""
        return self.path if self.path.endswith(".spread") else f"{self.path}.spread"

    def check_heights(self, nominal: np.ndarray, drawn: np.ndarray | None, what: str,
                      remedy: str = "give [environment] wall = { height = ... } or the group's own height"):
        """ScenarioError naming the key when a height spread meets a swimmer without a wall
        (nominal height inf) or a member's drawn height is not above 1 (drawn: None before the draw)."""
        if not self.spread.get("height", 0) > 0:
            return
        key = f"{self.spread_path}.height"
        if not np.all(np.isfinite(nominal)):
            raise ScenarioError(f"{key}: a spread of the height needs a wall, and {what} has none ({remedy})")
        bad = np.flatnonzero(~(drawn > 1.0)) if drawn is not None else []
        if len(bad):
            i = int(bad[0])
            raise ScenarioError(f"{key}: {what} swimmer {i} is drawn at a height of {drawn[i]:.4g} a ({len(bad)} of "
                                f"{drawn.size} members at or below 1, the bead touching the wall); lower the height's "
                                f"standard deviation ({self.scale[0] * self.spread['height']:g} a as drawn) or raise "
                                "the height")

    def group_table(self) -> dict:
        """The group keys of this uncertainty as a TOML table (the same members when read back)."""
        out = {"spread": {k: v for k, v in self.spread.items() if v > 0}, "kind": self.kind}
        if self.dof is not None:
            out["dof"] = self.dof
        if self.correlation:
            out["correlation"] = {f"{p}-{q}": rho for p, q, rho in self.correlation}
        return out

    def to_json(self) -> dict:
        return {"spread": dict(self.spread), "kind": self.kind, "dof": self.dof,
                "correlation": [list(c) for c in self.correlation], "field": {"amplitude": self.amplitude,
                                                                             "slew": self.slew},
                "environment": {"temperature": self.temperature_error, "height": self.height_error},
                "batch": {"m": self.batch_magnetic}, "scale": list(self.scale)}


def perturb(name: str, nominal, factor):
    """A member's parameter from its nominal value and its draw (`Uncertainty.draw`)."""
    return nominal + factor if name in ABSOLUTE else nominal * factor


def psd_cholesky(r: np.ndarray) -> np.ndarray:
    """Lower-triangular L with L L^T = r for a positive semi-definite r; a zero pivot (a
    parameter fully determined by earlier ones, e.g. a shared draw) gives a zero column,
    and then the rest of that column must vanish too. ValueError for any other r."""
    n = r.shape[0]
    L = np.zeros_like(r)
    for j in range(n):
        d = r[j, j] - L[j, :j] @ L[j, :j]
        rest = r[j + 1:, j] - L[j + 1:, :j] @ L[j, :j]
        if d > PSD_TOL:
            L[j, j] = np.sqrt(d)
            L[j + 1:, j] = rest / L[j, j]
        elif d < -PSD_TOL or np.any(np.abs(rest) > PSD_TOL ** 0.5):
            raise ValueError("not positive semi-definite")
    return L


PSD_TOL = 1e-9  # a pivot within this of 0 is a parameter fully determined by the earlier ones


def correlation_problem(correlation: tuple) -> str | None:
    """None when the pairs ((p, q, rho), ...) form a correlation matrix over UNCERTAIN (positive
    semi-definite), else the pairs that cannot hold together: those among the fewest
    parameters whose coefficients are already no correlation matrix, with its smallest
    eigenvalue ("l1-l2 = 1, l1-c1 = 0.5, l2-c1 = -0.5 (smallest eigenvalue -0.366)")."""
    from itertools import combinations

    r = Uncertainty(correlation=correlation).matrix()
    try:
        psd_cholesky(r)
        return None
    except ValueError:
        pass
    used = sorted({UNCERTAIN.index(x) for p, q, _ in correlation for x in (p, q)})
    for size in range(3, len(used) + 1):
        for sub in combinations(used, size):
            m = r[np.ix_(sub, sub)]
            try:
                psd_cholesky(m)
            except ValueError:
                names = {UNCERTAIN[i] for i in sub}
                pairs = ", ".join(f"{p}-{q} = {rho:g}" for p, q, rho in correlation if {p, q} <= names)
                return f"{pairs} (smallest eigenvalue {np.linalg.eigvalsh(m)[0]:.3g})"
    return "the coefficients (not positive semi-definite)"  # not reached: the whole set fails


def _param_names(key: str, path: str) -> tuple:
    if key in SHORTHANDS:
        return SHORTHANDS[key]
    if key in UNCERTAIN:
        return (key,)
    raise ScenarioError(f"{path}: unknown key or parameter {shown(key)} (use {', '.join(UNCERTAIN)} or the "
                        f"shorthands {', '.join(SHORTHANDS)})")


def parse_spread(data, path: str) -> dict[str, float]:
    """{parameter: sd} from a `spread` table (keys UNCERTAIN and SHORTHANDS): relative sds, the
    height's a standard deviation in units of a."""
    t = Table(data, path)
    out = {}
    for k in list(data):
        names = _param_names(k, f"{path}.{k}")
        if k in ABSOLUTE:
            sd = t.take(k, "number", check=lambda x: 0 <= x < MAX_HEIGHT_SPREAD,
                        why=f"must be a standard deviation in units of a in [0, {MAX_HEIGHT_SPREAD:g})")
        else:
            sd = t.take(k, "number", check=lambda x: 0 <= x < MAX_SPREAD,
                        why=f"must be a relative standard deviation in [0, {MAX_SPREAD})")
        for p in names:
            if p in out:
                raise ScenarioError(f"{path}.{k}: {p} is already given by another key of the spread")
            out[p] = float(sd)
    t.done()
    return out


def _correlation(t: Table, path: str) -> tuple:
    pairs = {}
    if t.has("shared"):
        shared = t.take("shared", "array")
        for i, grp in enumerate(shared):
            gp = f"{path}.shared[{i}]"
            if not isinstance(grp, list) or not all(isinstance(p, str) for p in grp):
                raise ScenarioError(f"{gp}: expected a list of two or more parameter names, got {shown(grp)}")
            names = list(dict.fromkeys(q for p in grp for q in _param_names(p, gp)))
            if len(names) < 2:
                raise ScenarioError(f"{gp}: expected a list of two or more parameter names, got {shown(grp)}")
            for a in range(len(names)):
                for b in range(a + 1, len(names)):
                    key = tuple(sorted((names[a], names[b]), key=UNCERTAIN.index))
                    if key[0] != key[1]:
                        pairs[key] = 1.0
    if t.has("correlation"):
        corr = t.take("correlation", "table")
        for k, v in corr.items():
            kp = f"{path}.correlation.{k}"
            parts = str(k).split("-")
            if len(parts) != 2:
                raise ScenarioError(f"{kp}: a pair of parameters joined by '-', e.g. l1-c1 = 0.5")
            a, b = (_param_names(p, kp) for p in parts)
            if len(a) != 1 or len(b) != 1 or a == b:
                raise ScenarioError(f"{kp}: a pair of two different parameters ({', '.join(UNCERTAIN)})")
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not -1 <= v <= 1:
                raise ScenarioError(f"{kp}: a correlation coefficient in [-1, 1], got {shown(v)}")
            key = tuple(sorted((a[0], b[0]), key=UNCERTAIN.index))
            if key in pairs:
                raise ScenarioError(f"{kp}: {key[0]} and {key[1]} are already correlated by shared")
            pairs[key] = float(v)
    out = tuple((p, q, rho) for (p, q), rho in pairs.items())
    bad = correlation_problem(out) if out else None
    if bad:
        key = "correlation" if t.has("correlation") else "shared"
        raise ScenarioError(f"{path}.{key}: these coefficients are no correlation matrix (not positive "
                            f"semi-definite): {bad}; lower some of them")
    return out


def parse_uncertainty(data, path: str = "uncertainty", top: bool = True) -> Uncertainty:
    """An [uncertainty] table (top level: with field and scale) or a group's own."""
    t = Table(data, path)
    spread = parse_spread(t.raw("spread"), f"{path}.spread") if t.has("spread") else {}
    kind = t.take("kind", "string", "normal", choices=KINDS)
    dof = t.take("dof", "number", None, check=lambda x: x > 2, why="must exceed 2 (a finite standard deviation)")
    if kind == "t" and dof is None:
        raise ScenarioError(f"{path}.dof: missing (required for kind = 't', e.g. dof = 3)")
    if kind != "t" and dof is not None:
        raise ScenarioError(f"{path}.dof: only for kind = 't' (kind is {kind!r})")
    corr = _correlation(t, path)
    amp, slew, scale, terr, herr, batch = 0.0, 0.0, (1.0,), 0.0, 0.0, 0.0
    if top:
        if t.has("field"):
            ft = Table(t.take("field", "table"), f"{path}.field")
            amp = ft.take("amplitude", "number", 0.0, check=lambda x: 0 <= x < MAX_SPREAD,
                          why=f"must be a relative error in [0, {MAX_SPREAD})")
            slew = ft.take("slew", "number", 0.0, check=lambda x: 0 <= x < MAX_SPREAD,
                           why=f"must be a relative error in [0, {MAX_SPREAD})")
            ft.done()
        if t.has("environment"):
            et = Table(t.take("environment", "table"), f"{path}.environment")
            terr = et.take("temperature", "number", 0.0, check=lambda x: 0 <= x <= 100,
                           why="must be the temperature's error in K, in [0, 100]")
            herr = et.take("height", "number", 0.0, check=lambda x: 0 <= x < MAX_HEIGHT_SPREAD,
                           why=f"must be the wall height's error in a, in [0, {MAX_HEIGHT_SPREAD:g})")
            et.done()
        if t.has("batch"):
            bt = Table(t.take("batch", "table"), f"{path}.batch")
            batch = bt.take("m", "number", 0.0, check=lambda x: 0 <= x < MAX_SPREAD,
                            why=f"must be the relative sd of a family's common magnetic factor, in [0, {MAX_SPREAD})")
            bt.done()
        if t.has("scale"):
            raw = t.raw("scale")
            vals = raw if isinstance(raw, list) else [raw]
            if not vals or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < 10
                                   for v in vals):
                raise ScenarioError(f"{path}.scale: a number or a list of numbers in (0, 10), got {shown(raw)}")
            scale = tuple(float(v) for v in vals)
    t.done(TOP_KEYS if top else GROUP_KEYS)
    return Uncertainty(spread, kind, dof, corr, float(amp), float(slew), float(terr), float(herr), float(batch),
                       scale, path)
