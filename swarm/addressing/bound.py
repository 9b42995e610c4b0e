"""Feasibility bound of the fraction criterion: before planning, how large a share of each
family any allowed waveform can move at all, and move selectively.

The allowed waveforms are sampled by a grid of clipped triangles inside the safety limits
(h clipped to [0, 1]; hi above 1 gives a plateau at h = 1; dh/dt = 0.59 and every slew
rate of the library), plus the library itself. The steady-state velocity of up to
`members` members per family under every grid waveform is one engine batch. For family g
with target T_g and band b_g, under waveform w (period P_w):

- moves:     member m moves when sign(T_g) v_m(w) >= MOVE_SPEED (0.05 a/tau, a tenth of the
             fastest swimmer's speed; a member that does not collapse drifts ~0.001-0.01);
             moved_g = max_w (share of g's members that move).
- coherent:  c_g(w) = the largest share of g's moving members whose velocities lie within
             the band's relative width of one common value v* (they can land inside the band
             together: n = T_g / (v* P_w) periods bring them all within b_g);
- still:     during those n periods another family h drifts by less than its own band
             when |v_h(w)| n P_w <= b_h; q_h(w) is the share of h's members that do;
             selective_g = max_w min(c_g(w), min_{h != g} q_h(w)).

selective_g bounds the fraction for schedules in which each family is moved by a waveform
of its own while the others keep within their bands (the addressing plan); a schedule
that moves two families together and separates them with another waveform is not
covered, which is why `design.bound = false` skips the check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields.table import H_LIMIT, SLEW_LIMIT
from .library import Library, library, triangle
from .matrix import addressing_matrix
from ..groups import per_group

MOVE_SPEED = 0.05  # a / tau: a member moving slower under a waveform does not count as moved
HI = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5)
LO = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)


def bound_library(lib: Library) -> Library:
    """The grid of allowed triangles (module docstring) and the library's triangles."""
    rates = sorted({SLEW_LIMIT} | {w.params["dbdt"] for w in lib if w.schedulable and w.params["dbdt"] <= SLEW_LIMIT})
    grid = [triangle(hi, lo, d, H_LIMIT) for d in rates for hi in HI for lo in LO if hi - lo >= 0.1 - 1e-12]
    own = [w for w in lib if w.schedulable and not w.field.violations()]
    return library(own + grid)


def coherent_share(v: np.ndarray, rel: float) -> tuple[float, float]:
    """(largest share of v within [x (1 - rel), x (1 + rel)] for one x > 0, that x)."""
    v = np.sort(v[np.isfinite(v) & (v > 0)])
    if v.size == 0:
        return 0.0, float("nan")
    # a window [x(1-rel), x(1+rel)] starting at v_i reaches v_i (1 + rel) / (1 - rel)
    hi = np.searchsorted(v, v * (1 + rel) / (1 - rel), side="right")
    i = int(np.argmax(hi - np.arange(v.size)))
    return float(hi[i] - i), float(v[i] / (1 - rel))


@dataclass
class Bound:
    """Per targeted family: moved and selective shares (0..1), and the waveform that gives
    the selective share (a label of the grid), with how many members were sampled."""

    moved: dict[str, float]
    selective: dict[str, float]
    best: dict[str, str]
    members: int
    waveforms: int
    elapsed_s: float

    def short(self, fraction: float) -> list[str]:
        """The families whose bound is below `fraction`."""
        return [g for g in self.selective if self.selective[g] < fraction - 1e-12]

    def to_json(self) -> dict:
        return {"moved": self.moved, "selective": self.selective, "waveform": self.best, "members": self.members,
                "waveforms": self.waveforms}

    def text(self, fraction: float) -> list[str]:
        out = [f"feasibility bound ({self.waveforms} allowed waveforms, {self.members} members per family): "
               "share of each family moved at all / moved together inside its band while the others keep still"]
        for g in self.selective:
            out.append(f"  {g}: {100 * self.moved[g]:.0f}% / {100 * self.selective[g]:.0f}% (best {self.best[g]})")
        for g in self.short(fraction):
            if self.moved[g] < fraction:
                out.append(f"at most {100 * self.moved[g]:.0f}% of {g} move under any allowed field: "
                           f"{100 * fraction:.0f}% is out of reach")
            else:
                out.append(f"at most {100 * self.selective[g]:.0f}% of {g} can be moved inside its band while the "
                           f"other families keep still under any allowed field: {100 * fraction:.0f}% is out of reach")
        if self.short(fraction):
            out.append("designs whose members sit away from the collapse thresholds exist: see `swarm optimize` with "
                       "objective = \"robust_contrast\"")
        return out


def feasibility_bound(population, groups, targets: dict, bands: dict, lib: Library, settings=None, *,
                      members: int = 64, **run) -> Bound:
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
    P = blib.periods
    moved, selective, best = {}, {}, {}
    for gi, g in enumerate(names):
        if g not in targets:
            continue
        T, b = targets[g], bands[g]
        s = np.sign(T) if T != 0 else 1.0
        vg = s * v[slices[gi]]
        moved[g] = float(np.max(np.mean(np.nan_to_num(vg, nan=-1.0) >= MOVE_SPEED, axis=0)))
        rel = b / abs(T) if T != 0 else 0.0
        sel = np.zeros(len(blib))
        for w in range(len(blib)):
            if T == 0:
                cnt, n = float(np.sum(np.abs(vg[:, w]) * P[w] <= b)), 1.0
            else:
                cnt, vstar = coherent_share(np.where(vg[:, w] >= MOVE_SPEED, vg[:, w], np.nan), rel)
                n = abs(T) / (vstar * P[w]) if np.isfinite(vstar) else np.inf
            share = cnt / max(1, vg.shape[0])
            for hi, h in enumerate(names):
                if h == g or h not in targets or share == 0:
                    continue
                drift = np.abs(v[slices[hi], w]) * n * P[w]
                share = min(share, float(np.mean(np.nan_to_num(drift, nan=np.inf) <= bands[h])))
            sel[w] = share
        j = int(np.argmax(sel))
        selective[g], best[g] = float(sel[j]), blib[j].label
    return Bound(moved, selective, best, int(min(members, max(sl.stop - sl.start for _, sl in groups))),
                 len(blib), m.elapsed_s)
