"""The addressing matrix: the steady-state velocity of every swimmer under every waveform
of a library, computed as ONE batch on the engine (the population repeated once per
waveform, each copy under its own field of a field bank: `steady_state(pop.repeat(W),
fields, field_index=...)`), then reduced to group means and spreads.

Selectivity metric (per group g and waveform w, with V the group-mean velocity):

    speed   s_gw = |V_gw|
    leak    l_gw = max over the other groups h of |V_hw|     (0 with a single group)
    margin  m_gw = s_gw - l_gw                               (units of a / tau)
    ratio   r_gw = l_gw / s_gw                               (leakage, lower is better)

The selective waveform of g is the one with the largest margin: it moves g fastest while
the others move least, in the sense that g outruns the fastest other group by m. With
manufacturing spread the worst case replaces the means: the slowest member of g against
the fastest member of any other group (`robust margin` and `robust ratio`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .. import frames
from ..population import Population
from ..selectivity import margin
from ..engine import steady_state
from ..solve import Settings
from ..status import Status, warn_failed
from ..units import DEFAULT_UNITS, Units
from .library import Library


@dataclass
class AddressingMatrix:
    """Per-swimmer steady-state results under every waveform (arrays of shape (N, W)).

    groups: names; slices: population slices of the groups; velocity in a / tau;
    displacement per cycle (velocity * period), both NaN where the status is not ok; status:
    swarm.Status codes; population: the designs (rows), units: the physical units (what
    columns() joins)."""

    groups: list[str]
    slices: list[slice]
    library: Library
    velocity: np.ndarray
    displacement: np.ndarray
    status: np.ndarray
    cycles: np.ndarray
    elapsed_s: float
    population: Population | None = None
    units: Units = field(default=DEFAULT_UNITS)

    def __repr__(self) -> str:
        n, w = self.velocity.shape
        return (f"AddressingMatrix({n} swimmers in {len(self.groups)} groups ({', '.join(self.groups)}) x {w} "
                f"waveforms, {int(self.ok.sum())} of {n * w} runs ok, {self.elapsed_s:.3g} s)")

    def columns(self) -> dict[str, np.ndarray]:
        """Long format, one row per (swimmer, waveform), swimmer-major: swimmer, group, (label,)
        design parameters, waveform (its library index) and waveform_label, status and
        status_name, velocity and velocity_um_s, displacement and displacement_um, period,
        period_s and frequency_hz, cycles."""
        n, w = self.velocity.shape
        swimmer, wave = np.repeat(np.arange(n), w), np.tile(np.arange(w), n)
        group = np.empty(n, dtype=object)
        for name, sl in zip(self.groups, self.slices):
            group[sl] = name
        out = frames.swimmer_columns(n, self.population, swimmer)
        out = {"swimmer": out.pop("swimmer"), "group": group[swimmer], **out, "waveform": wave,
               "waveform_label": np.asarray([wf.label for wf in self.library], dtype=object)[wave]}
        out.update(frames.status_columns(self.status.ravel()))
        v, d = self.velocity.ravel(), self.displacement.ravel()
        out.update({"velocity": v, "velocity_um_s": self.units.velocity_um_s(v), "displacement": d,
                    "displacement_um": self.units.length_um(d),
                    **frames.period_columns(np.asarray(self.periods, float)[wave], self.units),
                    "cycles": self.cycles.ravel()})
        return out

    def to_dataframe(self):
        """`columns()` as a pandas DataFrame (pandas: pip install 'swarm-swimmers[notebook]')."""
        return frames.dataframe(self.columns())

    @property
    def periods(self) -> np.ndarray:
        return self.library.periods

    @property
    def ok(self) -> np.ndarray:
        return self.status == Status.OK

    def _reduce(self, values: np.ndarray, how) -> np.ndarray:
        out = np.full((len(self.groups), values.shape[1]), np.nan)
        for g, sl in enumerate(self.slices):
            v, ok = values[sl], self.ok[sl]
            for w in range(values.shape[1]):
                if ok[:, w].any():
                    out[g, w] = how(v[ok[:, w], w])
        return out

    def group_velocity(self) -> np.ndarray:
        """(G, W) mean velocity over the swimmers of each group that reached a periodic state."""
        return self._reduce(self.velocity, np.mean)

    def group_displacement(self) -> np.ndarray:
        """(G, W) mean displacement per cycle."""
        return self._reduce(self.displacement, np.mean)

    def group_spread(self) -> np.ndarray:
        """(G, W) standard deviation of the velocity within each group."""
        return self._reduce(self.velocity, np.std)

    def group_extremes(self) -> tuple[np.ndarray, np.ndarray]:
        """(G, W) smallest and largest |velocity| within each group."""
        a = np.abs(self.velocity)
        return self._reduce(a, np.min), self._reduce(a, np.max)

    def failures(self) -> dict[tuple[str, int], int]:
        """(group, waveform) -> number of swimmers without a periodic state there."""
        out = {}
        for g, sl in zip(self.groups, self.slices):
            bad = (~self.ok[sl]).sum(axis=0)
            for w in np.flatnonzero(bad):
                out[(g, int(w))] = int(bad[w])
        return out

    def to_json(self) -> dict:
        """The `matrix` object of `swarm design --json`: groups, waveforms, group-mean velocity."""
        v = self.group_velocity()
        return {"groups": list(self.groups), "waveforms": self.library.describe(),
                "velocity": [[None if not np.isfinite(x) else float(x) for x in row] for row in v]}


def addressing_matrix(population: Population, groups, lib: Library, settings: Settings | None = None, *,
                      progress: bool | None = None, allow_unsafe: bool = False, coils=None,
                      **overrides) -> AddressingMatrix:
    """Steady-state velocity of every swimmer of `population` under every waveform of `lib`.

    groups: [(name, slice)] covering the population (None: one group "swimmers"). All
    N x W runs go to the engine in one steady_state call over a field bank, with `settings`
    and keyword overrides as for swarm.steady_state. `coils`: (keys, index) as for
    swarm.addressing.verify.evaluate: swimmer m hears every waveform played by coils
    keys[index[m]] = (gain, slew) (schedulable waveforms only). Runs that do not finish ok
    keep their status, their numbers are NaN, and one FailedSwimmersWarning counts them."""
    if groups is None:
        groups = [("swimmers", slice(0, population.size))]
    names = [g[0] for g in groups]
    slices = [g[1] if isinstance(g[1], slice) else slice(int(g[1][0]), int(g[1][-1]) + 1) for g in groups]
    n, w = population.size, len(lib)
    start = time.perf_counter()
    fields, fidx = lib.fields, np.tile(np.arange(w, dtype=np.int32), n)
    if coils is not None and len(coils[0]) > 1:
        from .verify import played

        keys, play = coils
        fields = [played(f, *key) for key in keys for f in lib.fields]
        fidx = (np.repeat(np.asarray(play), w) * w + fidx).astype(np.int32)
        allow_unsafe = True  # coils with an error may play beyond the limits
    r = steady_state(population.repeat(w), fields, settings=settings, field_index=fidx, progress=progress,
                     allow_unsafe=allow_unsafe, **overrides)
    shape = (n, w)
    warn_failed(r.status, "their velocity and displacement are", noun="run")  # a run: a swimmer under a waveform
    return AddressingMatrix(names, slices, lib, r.velocity.reshape(shape), r.displacement.reshape(shape),
                            r.status.reshape(shape), r.cycles.reshape(shape), time.perf_counter() - start,
                            population, r.units)


@dataclass(frozen=True)
class Selectivity:
    """The selective waveform of one group (see the module docstring for the metric)."""

    group: str
    waveform: int
    speed: float
    leak: float
    margin: float
    ratio: float
    robust_margin: float
    robust_ratio: float

    def to_json(self) -> dict:
        return {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in self.__dict__.items()}


def margins(matrix: AddressingMatrix) -> tuple[np.ndarray, np.ndarray]:
    """(G, W) nominal margin s - l from group means and the robust margin from the worst
    members (slowest of the group against the fastest of all other groups). Groups
    without a periodic state under a waveform count as still there (see failures())."""
    s = np.abs(matrix.group_velocity())
    lo, hi = matrix.group_extremes()
    return margin(s, s), margin(lo, hi)


def selectivity(matrix: AddressingMatrix) -> list[Selectivity]:
    """For each group the waveform with the largest selectivity margin."""
    s = np.abs(matrix.group_velocity())
    lo, _ = matrix.group_extremes()
    m, rm = margins(matrix)
    rows = []
    for i, name in enumerate(matrix.groups):
        mi = np.where(np.isfinite(m[i]), m[i], -np.inf)
        w = int(np.argmax(mi))
        leak = s[i, w] - m[i, w]
        rleak = lo[i, w] - rm[i, w]
        ratio = leak / s[i, w] if s[i, w] > 0 else np.inf
        rratio = rleak / lo[i, w] if lo[i, w] > 0 else np.inf
        rows.append(Selectivity(name, w, float(s[i, w]), float(leak), float(m[i, w]), float(ratio),
                                float(rm[i, w]), float(rratio)))
    return rows
