"""Phase diagram of the displacement per cycle over (c1/c2, l1/l2) (paper Fig. 3a).

Every grid point is one swimmer with l1 = (l1/l2) l2, c1 = (c1/c2) c2, lmax_i = l_i - lmin,
and the whole grid is one batch of the engine. Each point is also sorted into the dynamical
regime its cycle follows, from the order in which the two springs separate (field falling)
and collapse (field rising); the paper's desired order is
h_separate23 < h_separate12 <= h_collapse12 < h_collapse23 (Sec. II B):

- "full loop" (paper: red diamond): the pair that separates first also collapses first, 12
  before 23; the loop in (x12, x23) encloses a large area.
- "late detachment" (orange circle, smaller c1/c2): pair 12 separates after pair 23.
- "early collapse" (pink triangle, smaller l1/l2): pair 23 collapses before pair 12.
- "reversed loop": 23 first both times, the mirror image of the full loop (l1 > l2).
- "incomplete": a spring does not collapse within the cycle (its length changes by less
  than half of lmax).
"""

from __future__ import annotations

from dataclasses import dataclass, field as dc_field

import numpy as np

from ..fields import Field
from ..population import PARAMS, Population
from ..solve import Settings
from ..status import Status, status_labels
from ..units import DEFAULT_UNITS, Units
from .loops import Cycles, cycle_events, iter_cycle_events, iter_cycles, quasi_static_field

REGIMES = ("full loop", "late detachment", "early collapse", "reversed loop", "incomplete")
FULL_LOOP, LATE_DETACHMENT, EARLY_COLLAPSE, REVERSED_LOOP, INCOMPLETE = range(5)
#: the paper's markers for its three regimes (colours: swarm.outputs.palette.REGIMES)
MARKERS = {FULL_LOOP: ("D", "red", "diamond"), LATE_DETACHMENT: ("o", "orange", "circle"),
           EARLY_COLLAPSE: ("^", "pink", "triangle")}
PAPER_BASE = {"l2": 25.0, "c2": 10.0, "lmin": 4.0}
DEFAULT_C_RANGE = (0.1, 2.0)  # c1 from 1 to 20 (the paper's design bounds)
DEFAULT_L_RANGE = (0.2, 1.0)  # l1 from 5 to l2
EVENT_KEYS = ("h_separate12", "h_separate23", "h_collapse12", "h_collapse23")

MIN_CHUNK = 64  # swimmers integrated together at least, whatever the samples per period


def grid_population(c_ratio, l_ratio, l2: float = 25.0, c2: float = 10.0, lmin: float = 4.0) -> Population:
    """One swimmer per (l1/l2, c1/c2) pair, row-major: index = i_l * len(c_ratio) + i_c."""
    C, L = np.meshgrid(np.asarray(c_ratio, float), np.asarray(l_ratio, float), indexing="xy")
    return Population(l1=L.ravel() * l2, l2=l2, c1=C.ravel() * c2, c2=c2, lmin=lmin)


def grid_of(population: Population, rtol: float = 1e-9):
    """Recover (c_ratio, l_ratio, index) from a population that covers a product grid of
    c1/c2 and l1/l2 exactly once; index (n_l, n_c) maps grid cells to swimmers.
    ValueError if it does not form such a grid."""
    cr, lr = population.c1 / population.c2, population.l1 / population.l2

    def levels(v):
        u = np.unique(np.round(v / rtol) * rtol)
        return u, np.searchsorted(u, np.round(v / rtol) * rtol)

    cu, ci = levels(cr)
    lu, li = levels(lr)
    index = np.full((lu.size, cu.size), -1)
    index[li, ci] = np.arange(population.size)
    if lu.size * cu.size != population.size or np.any(index < 0) or cu.size < 2 or lu.size < 2:
        raise ValueError(f"swimmers: {population.size} swimmers do not form a grid over c1/c2 x l1/l2 "
                         f"({cu.size} distinct c1/c2, {lu.size} distinct l1/l2); use linspace grid keys")
    return cu, lu, index


def classify(events: dict[str, np.ndarray], lmax1, lmax2) -> np.ndarray:
    """Regime codes (indices into REGIMES) from `cycle_events` output."""
    first_sep12 = events["t_separate12"] <= events["t_separate23"]
    first_col12 = events["t_collapse12"] <= events["t_collapse23"]
    reg = np.where(first_sep12 & first_col12, FULL_LOOP,
                   np.where(~first_sep12 & first_col12, LATE_DETACHMENT,
                            np.where(first_sep12, EARLY_COLLAPSE, REVERSED_LOOP)))
    missing = np.zeros(reg.shape, bool)
    for k in ("t_separate12", "t_separate23", "t_collapse12", "t_collapse23"):
        missing |= ~np.isfinite(events[k])
    incomplete = missing | (events["range12"] < 0.5 * lmax1) | (events["range23"] < 0.5 * lmax2)
    return np.where(incomplete, INCOMPLETE, reg)


@dataclass
class PhaseDiagram:
    """Displacement per cycle on the grid: arrays indexed [i_l, i_c] (rows l1/l2, columns c1/c2).

    c_ratio (n_c,), l_ratio (n_l,); displacement, velocity, cycles, status, regime (n_l, n_c);
    events: field values h at which each spring separates / collapses (n_l, n_c each);
    population: the batch, swimmer index[i_l, i_c]."""

    c_ratio: np.ndarray
    l_ratio: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    status: np.ndarray
    regime: np.ndarray
    events: dict
    population: Population
    index: np.ndarray
    field: Field
    cycles: Cycles | None = None
    units: Units = dc_field(default=DEFAULT_UNITS)

    def point(self, il: int, ic: int) -> dict:
        """The design, result and regime of grid cell (il, ic)."""
        i = int(self.index[il, ic])
        p = self.population
        return {"c_ratio": float(self.c_ratio[ic]), "l_ratio": float(self.l_ratio[il]),
                "l1": float(p.l1[i]), "l2": float(p.l2[i]), "c1": float(p.c1[i]), "c2": float(p.c2[i]),
                "displacement": float(self.displacement[il, ic]),
                "displacement_um": float(self.units.length_um(self.displacement[il, ic])),
                "velocity": float(self.velocity[il, ic]), "regime": REGIMES[int(self.regime[il, ic])],
                "status": Status(int(self.status[il, ic])).label}

    def extremum(self, kind: str = "max") -> dict:
        """The grid cell with the largest ("max") or smallest ("min") displacement among OK swimmers."""
        d = np.where(self.status == Status.OK, self.displacement, np.nan)
        if not np.any(np.isfinite(d)):
            raise ValueError("phase diagram: no swimmer reached a periodic state")
        flat = np.nanargmax(d) if kind == "max" else np.nanargmin(d)
        return self.point(*np.unravel_index(flat, d.shape))

    def representatives(self) -> dict[str, dict]:
        """One swimmer per paper regime, placed like the paper's markers: the maximum (full
        loop); from it, lowering c1/c2 along its row into "late detachment" and lowering
        l1/l2 along its column into "early collapse" (the middle of the first run of cells
        of that regime). Regimes that do not occur there are left out."""
        mx = self.extremum("max")
        il = int(np.argmin(np.abs(self.l_ratio - mx["l_ratio"])))
        ic = int(np.argmin(np.abs(self.c_ratio - mx["c_ratio"])))
        out = {REGIMES[FULL_LOOP]: {**mx, "il": il, "ic": ic}}
        for code, line, fixed in ((LATE_DETACHMENT, self.regime[il, ic::-1], il),
                                  (EARLY_COLLAPSE, self.regime[il::-1, ic], ic)):
            hits = np.flatnonzero(line == code)
            if not hits.size:
                continue
            run_end = hits[0]
            while run_end + 1 < line.size and line[run_end + 1] == code:
                run_end += 1
            k = (hits[0] + run_end) // 2
            cell = (il, ic - k) if code == LATE_DETACHMENT else (il - k, ic)
            out[REGIMES[code]] = {**self.point(*cell), "il": cell[0], "ic": cell[1]}
        return out

    def regime_counts(self) -> dict[str, int]:
        return {name: int(np.sum(self.regime == k)) for k, name in enumerate(REGIMES) if np.any(self.regime == k)}

    def status_counts(self) -> dict[str, int]:
        from ..status import status_counts

        return status_counts(self.status)

    def summary(self) -> dict:
        """JSON-ready: grid, field, maximum, minimum, representatives, counts."""
        strip = lambda d: {k: v for k, v in d.items() if k not in ("il", "ic")}  # noqa: E731
        return {"grid": {"c_ratio": [float(self.c_ratio[0]), float(self.c_ratio[-1]), int(self.c_ratio.size)],
                         "l_ratio": [float(self.l_ratio[0]), float(self.l_ratio[-1]), int(self.l_ratio.size)],
                         "swimmers": int(self.population.size)},
                "field": self.field.describe(), "max": self.extremum("max"), "min": self.extremum("min"),
                "regimes": {k: strip(v) for k, v in self.representatives().items()},
                "regime_counts": self.regime_counts(), "status": self.status_counts()}

    header = ["c_ratio", "l_ratio", *PARAMS, "displacement", "velocity",
              "velocity_um_s", "status", "regime", *EVENT_KEYS]

    def rows(self):
        """CSV rows in grid order (l1/l2 slowest), matching `header`."""
        p = self.population
        labels = status_labels(self.status)
        for il in range(self.l_ratio.size):
            for ic in range(self.c_ratio.size):
                i = int(self.index[il, ic])
                yield [float(self.c_ratio[ic]), float(self.l_ratio[il]), *p.design(i).values(),
                       float(self.displacement[il, ic]), float(self.velocity[il, ic]),
                       float(self.units.velocity_um_s(self.velocity[il, ic])), labels[il * self.c_ratio.size + ic],
                       REGIMES[int(self.regime[il, ic])], *(float(self.events[k][il, ic]) for k in EVENT_KEYS)]


def phase_diagram(resolution: int | tuple[int, int] = 64, c_range=DEFAULT_C_RANGE, l_range=DEFAULT_L_RANGE, *,
                  l2: float = 25.0, c2: float = 10.0, lmin: float = 4.0, population: Population | None = None,
                  field: Field | None = None, samples: int = 2001, settings: Settings | None = None,
                  keep_cycles: bool = False, chunk: int | None = None, progress=None,
                  allow_unsafe: bool = False, units: Units = DEFAULT_UNITS, **overrides) -> PhaseDiagram:
    """Displacement per cycle and regime on a (c1/c2) x (l1/l2) grid.

    resolution: N (N x N) or (n_c, n_l); c_range, l_range: the ratio intervals (ends
    included). `population` instead gives the grid directly (it must cover a product grid,
    see `grid_of`). field: default the quasi-static triangle(1, 0, 1e-3). `samples` per
    period are used to order the collapse events, `chunk` swimmers at a time (default: as
    many as fit in about 128 MB, samples x chunk x 3 doubles, and at least MIN_CHUNK); `keep_cycles` keeps every
    sampled cycle (samples x N x 3 doubles). How the swimmers are integrated is `settings`
    (swarm.Settings, default Settings()) with keyword overrides (tol=, hydro_order=, ...)."""
    field = field or quasi_static_field()
    if population is None:
        n_c, n_l = (resolution, resolution) if np.isscalar(resolution) else resolution
        if int(n_c) < 2 or int(n_l) < 2:
            raise ValueError(f"resolution: need at least 2 points per axis, got {resolution!r}")
        c_ratio = np.linspace(*c_range, int(n_c))
        l_ratio = np.linspace(*l_range, int(n_l))
        population = grid_population(c_ratio, l_ratio, l2=l2, c2=c2, lmin=lmin)
        index = np.arange(population.size).reshape(l_ratio.size, c_ratio.size)
    else:
        c_ratio, l_ratio, index = grid_of(population)
    chunk = chunk or max(MIN_CHUNK, int(128e6 // (24 * samples)))
    engine = dict(settings=settings, progress=progress, allow_unsafe=allow_unsafe, **overrides)
    kept = []
    if keep_cycles:
        ss, parts = iter_cycles(population, field, samples, **engine)
        (_, cyc), = parts
        status, ev = np.array(cyc.status), cycle_events(cyc)
        kept.append(cyc)
    else:  # the samples are reduced to events where they are integrated (on a cluster: on the workers)
        ss, ev, status = iter_cycle_events(population, field, samples, chunk=chunk, **engine)
    regime = classify(ev, population.lmax1, population.lmax2)
    grid = lambda a: np.asarray(a)[index]  # noqa: E731
    return PhaseDiagram(c_ratio, l_ratio, grid(ss.displacement), grid(ss.velocity), grid(status), grid(regime),
                        {k: grid(ev[k]) for k in EVENT_KEYS}, population, index, field,
                        kept[0] if kept else None, units)
