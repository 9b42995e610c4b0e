"""Schedule design as a mixed-integer linear program (scipy.optimize.milp).

Data: waveforms j = 1..W with period P_j and steady-state displacement per cycle D_rj of
row r (a group mean, or every swimmer with criterion "every"); the target T_r of the row's
group and its band b_r (tolerance * |T|, or tolerance_abs for a zero target).
Variables: n_j >= 0 whole periods of waveform j, y_j in {0, 1} "waveform j is used".

    minimize    sum_j P_j n_j  +  sigma sum_j y_j                       (total time)
    subject to  T_r - mu b_r  <=  sum_j D_rj n_j  <=  T_r + mu b_r      every targeted row
                y_j <= n_j <= N y_j,   1 <= sum_j y_j <= S              (N = max_periods,
                                                                          S = max_segments)

sigma (switch_cost) is the time charged per waveform used: each segment of a turning-point
schedule adds a joining ramp and a transient (default: half the mean period of the usable
waveforms). mu = margin (default 0.5) plans inside a narrower band, leaving room for the
transients that verification finds; when that is infeasible mu = 1 is tried. A schedule is
played at one slew rate and clip, so the library is split by (dbdt, clip) and the fastest
feasible plan wins; only triangle waveforms take part.

Re-planning around a simulated schedule uses the same program on that schedule's segments
k (in their order) instead of the library: D_rk is then the displacement of row r over a
settled cycle of segment k *in context* (measured by the simulation; it also captures
history-dependent, hysteretic states), the achieved displacement A_r enters as a constant,
and n_k >= 1 keeps every segment:

    T_r - mu b_r  <=  A_r + sum_k D_rk (n_k - n_k^old)  <=  T_r + mu b_r

When no plan meets every band, the closest reachable point is found by a second MILP with
slacks u_r, v_r >= 0 on the bands, minimizing the summed relative excess miss (plus a tiny
multiple of the time):

    minimize    sum_r (u_r + v_r) / (w_r s_r)  +  eps sum_j P_j n_j
    subject to  T_r - b_r - u_r  <=  sum_j D_rj n_j  <=  T_r + b_r + v_r

w_r is the number of rows of the row's group (each group counts once); s_r = max(|T_r|, b_r),
and for a zero target the mean magnitude of the nonzero targets (see `scale`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import Bounds, LinearConstraint

from .milp import milp


@dataclass
class Plan:
    """Whole periods per waveform of the library (0: unused) and what the linear model
    predicts. feasible: every band is met by the model; otherwise this is the closest
    reachable point, `miss` the relative excess miss per row, `reasons` why."""

    counts: np.ndarray
    predicted: np.ndarray  # per row
    feasible: bool
    model_time: float  # sum_j P_j n_j
    margin: float = 1.0
    miss: np.ndarray | None = None
    reasons: list[str] = field(default_factory=list)
    optimal: bool = True
    fractions: dict | None = None  # fraction criterion: model share of each family inside its band
    upper: float = 1.0  # fraction criterion: proven upper bound of the smallest family share (margin band)

    @property
    def used(self) -> np.ndarray:
        return np.flatnonzero(self.counts > 0)


def _link(w: int, nmax: np.ndarray, smax: int, extra: int = 0) -> list[LinearConstraint]:
    """y_j <= n_j <= N_j y_j and 1 <= sum y <= S over variables [n, y, extra...]."""
    eye, z = np.eye(w), np.zeros((w, extra))
    return [LinearConstraint(np.hstack([eye, -np.diag(np.maximum(nmax, 1)), z]), -np.inf, 0.0),
            LinearConstraint(np.hstack([eye, -eye, z]), 0.0, np.inf),
            LinearConstraint(np.concatenate([np.zeros(w), np.ones(w), np.zeros(extra)])[None, :], 1.0, float(smax))]


def solve(D, T, b, periods, usable, *, max_periods: int = 500, max_segments: int | None = None,
          switch_cost: float = 0.0, margin: float = 1.0, min_periods=0, time_limit: float = 30.0) -> Plan | None:
    """The minimum-time plan meeting every row's band scaled by `margin`; None if infeasible.
    min_periods (a number or one per column) bounds n_j from below."""
    D, T, b, P = (np.asarray(a, float) for a in (D, T, b, periods))
    r, w = D.shape
    ok = np.asarray(usable, bool) & np.all(np.isfinite(D), axis=0)
    nmax = np.where(ok, max_periods, 0).astype(float)
    nmin = np.minimum(np.broadcast_to(np.asarray(min_periods, float), (w,)), nmax)
    Dz = np.nan_to_num(D)
    c = np.concatenate([P, np.full(w, switch_cost)])
    slack = margin * b - 1e-9 * (1.0 + np.abs(T))  # strictly inside: a plan on the edge is no plan
    cons = [LinearConstraint(np.hstack([Dz, np.zeros((r, w))]), T - slack, T + slack)]
    cons += _link(w, nmax, max_segments or w)
    lb = np.concatenate([nmin, (nmin > 0).astype(float)])
    res = milp(c, integrality=np.ones(2 * w), bounds=Bounds(lb, np.concatenate([nmax, ok.astype(float)])),
               constraints=cons, options={"time_limit": time_limit})
    if res.x is None or res.status not in (0, 1):
        return None
    n = np.round(res.x[:w]).astype(int)
    return Plan(n, Dz @ n, True, float(P @ n), margin, np.zeros(r), optimal=res.status == 0)


def closest(D, T, b, periods, usable, row_weight, *, max_periods: int = 500, max_segments: int | None = None,
            time_limit: float = 30.0) -> Plan:
    """The reachable point with the least summed relative excess miss (module docstring)."""
    D, T, b, P = (np.asarray(a, float) for a in (D, T, b, periods))
    r, w = D.shape
    ok = np.asarray(usable, bool) & np.all(np.isfinite(D), axis=0)
    nmax = np.where(ok, max_periods, 0).astype(float)
    Dz = np.nan_to_num(D)
    s = scale(T, b) * np.asarray(row_weight, float)
    eps = 1e-4 / max(1.0, float(P.max() * max_periods * w))
    c = np.concatenate([eps * P, np.zeros(w), 1.0 / s, 1.0 / s])
    zw, I = np.zeros((r, w)), np.eye(r)
    cons = [LinearConstraint(np.hstack([Dz, zw, I, np.zeros((r, r))]), T - b, np.inf),
            LinearConstraint(np.hstack([Dz, zw, np.zeros((r, r)), -I]), -np.inf, T + b)]
    cons += _link(w, nmax, max_segments or w, extra=2 * r)
    integ = np.concatenate([np.ones(2 * w), np.zeros(2 * r)])
    ub = np.concatenate([nmax, ok.astype(float), np.full(2 * r, np.inf)])
    res = milp(c, integrality=integ, bounds=Bounds(np.zeros(2 * w + 2 * r), ub), constraints=cons,
               options={"time_limit": time_limit})
    if res.x is None:
        raise RuntimeError(f"closest point: the MILP solver failed ({res.message})")
    n = np.round(res.x[:w]).astype(int)
    pred = Dz @ n
    miss = (np.maximum(0, T - b - pred) + np.maximum(0, pred - T - b)) / scale(T, b)
    return Plan(n, pred, False, float(P @ n), 1.0, miss, optimal=res.status == 0)


def scale(T, b) -> np.ndarray:
    """Per-row scale of a miss: |T|, at least the band; a zero target is measured against
    the mean magnitude of the nonzero targets (so "stay put" misses read as fractions of
    the task), at least its band."""
    T, b = np.abs(np.asarray(T, float)), np.asarray(b, float)
    ref = T[T > 0].mean() if np.any(T > 0) else 1.0
    return np.maximum(np.where(T > 0, T, ref), b)


def reasons(labels, D, T, b, usable, max_periods: int) -> list[str]:
    """Why the rows cannot all be met, per group: a sign no waveform gives, too few
    periods, a band too narrow for whole periods; else the targets conflict."""
    D = np.asarray(D, float)
    ok = np.asarray(usable, bool) & np.all(np.isfinite(D), axis=0)
    out = []
    for g in dict.fromkeys(labels):
        rows = [i for i, lab in enumerate(labels) if lab == g]
        d = D[np.ix_(rows, np.flatnonzero(ok))]
        t, band = T[rows[0]], b[rows[0]]
        if d.size == 0:
            out.append(f"{g}: no usable waveform (none is a triangle with a periodic state for this group)")
            continue
        rng = f"per-cycle displacement from {d.min():+.4g} to {d.max():+.4g}"
        fastest = d.max(axis=1).min() if t > 0 else -d.min(axis=1).max()
        if t > band and fastest <= 0:
            out.append(f"{g}: target {t:+.4g} needs forward motion, but no waveform moves {g} forward ({rng})")
        elif t < -band and fastest <= 0:
            out.append(f"{g}: target {t:+.4g} needs backward motion, but no waveform moves {g} backward ({rng})")
        elif abs(t) > band and fastest * max_periods < abs(t) - band:
            out.append(f"{g}: target {t:+.4g} needs more than max_periods = {max_periods} periods (at best "
                       f"{fastest:.4g} per cycle in that direction; {rng})")
        elif solve(D[rows], T[rows], b[rows], np.ones(D.shape[1]), ok, max_periods=max_periods) is None:
            out.append(f"{g}: no whole number of periods lands within its band {t:+.4g} +/- {band:.3g}, even alone")
    if not out:
        out.append("the targets conflict: each group can be reached alone, but no combination of whole periods "
                   "brings all of them within tolerance at once (the waveforms that move one group move the others)")
        out += _granularity(labels, D[:, ok], b)
    return out


def _granularity(labels, D, b) -> list[str]:
    """Hints where one period of a group's most selective waveform is wider than its band."""
    names = list(dict.fromkeys(labels))
    G = np.array([D[[i for i, lab in enumerate(labels) if lab == g]].mean(axis=0) for g in names])
    out = []
    for i, g in enumerate(names):
        others = np.abs(np.delete(G, i, axis=0))
        leak = others.max(axis=0) if others.size else np.zeros(G.shape[1])
        j = int(np.argmax(np.abs(G[i]) - leak))
        band = b[labels.index(g)]
        if abs(G[i, j]) > 2 * band:
            out.append(f"{g}: one period of its most selective waveform moves it {abs(G[i, j]):.3g}, more than its "
                       f"band width {2 * band:.3g}; loosen design.tolerance or add a waveform that moves {g} slower")
    return out


def adjust(rates, achieved, old, T, b, periods, *, max_periods: int = 500, margin: float = 0.5) -> Plan | None:
    """Re-plan the counts of a simulated schedule's segments (module docstring): rates (R, K)
    per settled cycle in context, achieved (R,), old counts (K,). None if infeasible."""
    rates, old = np.asarray(rates, float), np.asarray(old, float)
    T2 = np.asarray(T, float) - np.asarray(achieved, float) + np.nan_to_num(rates) @ old
    for mu in dict.fromkeys((margin, 1.0)):
        p = solve(rates, T2, b, periods, np.ones(rates.shape[1], bool), max_periods=max_periods, margin=mu,
                  min_periods=1)
        if p is not None:
            return p
    return None


def plan(D, T, b, periods, keys, labels, *, max_periods: int = 500, max_segments: int | None = None,
         switch_cost: float | None = None, margin: float = 0.5, row_weight=None) -> Plan:
    """The fastest plan over the library, split by schedule key (dbdt, clip; None: not
    schedulable). Falls back from `margin` to the full band, then to the closest point."""
    D, T, b, P = (np.asarray(a, float) for a in (D, T, b, periods))
    w = D.shape[1]
    parts = sorted({k for k in keys if k is not None})
    masks = [np.array([k == key for k in keys]) for key in parts]
    opts = dict(max_periods=max_periods, max_segments=max_segments)
    for mu in dict.fromkeys((margin, 1.0)):
        best = None
        for m in masks:
            sc = float(np.mean(P[m]) / 2) if switch_cost is None else switch_cost
            p = solve(D, T, b, P, m, switch_cost=sc, margin=mu, **opts)
            if p is not None and (best is None or p.model_time + sc * p.used.size
                                  < best.model_time + sc * best.used.size):
                best = p
        if best is not None:
            return best
    rw = np.ones(len(T)) if row_weight is None else row_weight
    cands = [closest(D, T, b, P, m, rw, **opts) for m in masks]
    best = min(cands, key=lambda p: (float(np.sum(p.miss * (1.0 / np.asarray(rw)))), p.model_time))
    allowed = np.zeros(w, bool)
    for m in masks:
        allowed |= m
    best.reasons = reasons(labels, D, T, b, allowed, max_periods)
    return best
