"""Feasibility bound of the fraction criterion: before planning, how large a share of each
family any allowed field can move at all, and how large a share of every family any
schedule of allowed waveforms can bring inside its band at once.

The allowed waveforms are sampled by a grid of clipped triangles inside the safety limits
(h clipped to [0, 1]; hi above 1 gives a plateau at h = 1; dh/dt = 0.59 and every slew
rate of the library), plus the library itself. The steady-state displacement per cycle of
up to `members` members per family under every grid waveform is one engine batch. Then:

- moved_g:  the largest share of family g that one allowed waveform moves in the
            direction of its target at MOVE_SPEED (0.05 a/tau, a tenth of the fastest
            swimmer's speed) or faster; a member that never collapses drifts ~0.001-0.01.
            A member that no allowed waveform moves cannot reach a target.
- reach:    the fraction MILP (swarm.addressing.fraction) over the whole grid: the
            largest smallest family share inside the band that any schedule of grid
            waveforms reaches in the steady-state model, with each family's share at that
            optimum and the waveforms used. The solver's dual bound makes it a proven
            upper bound of the model on the grid (`upper`), also when it stops early.

Simulation adds transients at the switches that the steady-state model leaves out, so a
reachable bound is a necessary condition, not a promise; a bound below the requested share
means no schedule of allowed waveforms on the grid can meet it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields.table import H_LIMIT, SLEW_LIMIT
from ..groups import per_group
from .fraction import solve_fraction
from .library import Library, library, triangle
from .matrix import addressing_matrix

MOVE_SPEED = 0.05  # a / tau: a member moving slower under a waveform does not count as moved
HI = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5)
LO = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
SEGMENTS = 4  # at most this many grid waveforms per schedule (unless design.max_segments says otherwise)


def bound_library(lib: Library) -> Library:
    """The grid of allowed triangles (module docstring) and the library's triangles."""
    rates = sorted({SLEW_LIMIT} | {w.params["dbdt"] for w in lib if w.schedulable and w.params["dbdt"] <= SLEW_LIMIT})
    grid = [triangle(hi, lo, d, H_LIMIT) for d in rates for hi in HI for lo in LO if hi - lo >= 0.1 - 1e-12]
    own = [w for w in lib if w.schedulable and not w.field.violations()]
    return library(own + grid)


@dataclass
class Bound:
    """Per targeted family: the share moved at all, the shares of the best grid schedule,
    and the proven upper bound of the smallest share (module docstring)."""

    moved: dict[str, float]
    reach: dict[str, float]
    upper: float
    waveforms: list[str]  # the grid waveforms the best schedule uses (periods x label)
    members: int
    grid: int
    elapsed_s: float

    def short(self, fraction: float) -> list[str]:
        """The families that cannot reach `fraction`: those moved too rarely, or (when the
        proven bound of the smallest share is below it) the ones at that smallest share."""
        out = [g for g, v in self.moved.items() if v < fraction - 1e-12]
        if self.upper < fraction - 1e-12:
            low = min(self.reach.values())
            out += [g for g, v in self.reach.items() if v <= low + 1e-12 and g not in out]
        return out

    def to_json(self) -> dict:
        return {"moved": self.moved, "reach": self.reach, "upper": self.upper, "waveforms": self.waveforms,
                "members": self.members, "grid": self.grid}

    def text(self, fraction: float) -> list[str]:
        out = [f"feasibility bound ({self.grid} allowed waveforms, {self.members} members per family, steady-state "
               "model): share of each family moved at all / inside its band under the best schedule of allowed "
               f"waveforms ({' + '.join(self.waveforms) or 'none'}); smallest share at most {100 * self.upper:.0f}%"]
        for g in self.moved:
            out.append(f"  {g}: {100 * self.moved[g]:.0f}% / {100 * self.reach[g]:.0f}%")
        short = self.short(fraction)
        for g in short:
            if self.moved[g] < fraction:
                out.append(f"at most {100 * self.moved[g]:.0f}% of {g} move under any allowed field: "
                           f"{100 * fraction:.0f}% is out of reach")
        rest = [g for g in short if self.moved[g] >= fraction]
        if self.upper < fraction - 1e-12 and rest:
            out.append(f"no schedule of allowed waveforms puts {100 * fraction:.0f}% of every family inside its band: "
                       f"at most {100 * self.upper:.0f}% of " + " and ".join(rest) + " (closest: " + ", ".join(
                           f"{g} {100 * v:.0f}%" for g, v in self.reach.items()) + ")")
        if short:
            out.append("designs whose members sit away from the collapse thresholds exist: see `swarm optimize` with "
                       "objective = \"robust_contrast\"")
        return out


def feasibility_bound(population, groups, targets: dict, bands: dict, lib: Library, settings=None, *,
                      members: int = 64, max_periods: int = 500, max_segments: int | None = None,
                      **run) -> Bound:
    """The bound of the module docstring for the targeted families of `groups` [(name, slice)]."""
    blib = bound_library(lib)
    sub = per_group([sl for _, sl in groups], members)
    pop = population[sub]
    slices, start = [], 0
    for _, sl in groups:  # each group keeps at least one member, so the slices line up with the names
        m = int(np.sum((sub >= sl.start) & (sub < sl.stop)))
        slices.append(slice(start, start + m))
        start += m
    names = [g for g, _ in groups]
    m = addressing_matrix(pop, list(zip(names, slices)), blib, settings, progress=False, **run)
    v = np.where(m.ok, m.velocity, np.nan)
    D = np.where(m.ok, m.displacement, np.nan)
    moved, rows, labels = {}, [], []
    for gi, g in enumerate(names):
        if g not in targets:
            continue
        s = np.sign(targets[g]) if targets[g] != 0 else 1.0
        moved[g] = float(np.max(np.mean(np.nan_to_num(s * v[slices[gi]], nan=-1.0) >= MOVE_SPEED, axis=0)))
        rows += list(range(slices[gi].start, slices[gi].stop))
        labels += [g] * (slices[gi].stop - slices[gi].start)
    T = np.array([targets[g] for g in labels])
    b = np.array([bands[g] for g in labels])
    usable = np.any(np.isfinite(D[rows]), axis=0)
    p = solve_fraction(D[rows], T, b, blib.periods, usable, labels, max_periods=max_periods,
                       max_segments=max_segments or SEGMENTS, switch_cost=float(np.mean(blib.periods) / 2))
    if p is None:
        reach, upper, used = {g: 0.0 for g in moved}, 0.0, []
    else:
        reach, upper = dict(p.fractions), p.upper
        used = [f"{int(p.counts[j])} x {blib[j].label}" for j in p.used]
    return Bound(moved, reach, upper, used, int(min(members, max(sl.stop - sl.start for _, sl in groups))),
                 len(blib), m.elapsed_s)
