"""The piece table: the single encoding of a field, evaluated here on the host and by
kernels/field.py on the device (same layout, same rules).

Pieces live on a local time u in [knots[j], knots[j+1]). kind 0 is linear,
h = c0 + c1 (u - knots[j]); kind 1 is a cosine, h = c0 + c1 cos(c2 u + c3). A periodic
table spans u in [0, period) and is read at u = (t + shift) mod period; an aperiodic one
is read at u = t, with first and last pieces reaching out to -/+ BIG.

A table always has at least one piece, finite strictly increasing knots and finite
coefficients (checked on construction), so the kernels never read outside a field's
pieces. Points closer in time than float64 can step between are merged; a field that
changes by more than H_MERGE within such a span is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LINEAR, COSINE = 0, 1
BIG = 1e300
H_MERGE = 1e-9  # largest change of h that merging too-close points may hide
H_LIMIT = 1.0  # |h| <= 1       (Hmax = 1000 Oe)
SLEW_LIMIT = 0.59  # |dh/dt| <= 0.59 (2.7e4 Oe/s)


class FieldError(ValueError):
    """A field that cannot be built; the message names the parameter."""


@dataclass(frozen=True)
class PieceTable:
    knots: np.ndarray  # (n + 1,)
    kind: np.ndarray  # (n,) int32
    coef: np.ndarray  # (n, 4)
    period: float  # 0 for aperiodic
    shift: float = 0.0

    def __post_init__(self):
        knots = np.asarray(self.knots, float).ravel()
        kind = np.asarray(self.kind).ravel()
        coef = np.asarray(self.coef, float)
        if not (np.isfinite(self.period) and self.period >= 0):
            raise FieldError(f"field period: must be a finite number >= 0, got {self.period!r}")
        if not np.isfinite(self.shift):
            raise FieldError(f"field phase shift: must be finite, got {self.shift!r}")
        if kind.size < 1 or knots.size != kind.size + 1 or coef.shape != (kind.size, 4):
            raise FieldError(f"field table: need n >= 1 pieces with n + 1 knots and (n, 4) coefficients, got "
                             f"{knots.size} knots, {kind.size} kinds, coefficients of shape {coef.shape}")
        if not np.all(np.isin(kind, (LINEAR, COSINE))):
            raise FieldError(f"field table: piece kinds must be {LINEAR} (linear) or {COSINE} (cosine)")
        if not np.all(np.isfinite(knots)) or np.any(np.abs(knots) > BIG):
            raise FieldError(f"field table: knots must be finite, got {knots.tolist()}")
        if np.any(np.diff(knots) <= 0):
            raise FieldError("field table: knots must increase strictly")
        if not np.all(np.isfinite(coef)):
            bad = int(np.flatnonzero(~np.all(np.isfinite(coef), axis=1))[0])
            raise FieldError(f"field table: piece {bad} has non-finite coefficients {coef[bad].tolist()}")
        if self.period > 0 and (knots[0] != 0 or not np.isclose(knots[-1], self.period, rtol=1e-12, atol=0)):
            raise FieldError(f"field table: a periodic table spans [0, period], got [{float(knots[0])!r}, {float(knots[-1])!r}] "
                             f"for period {self.period!r}")
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "kind", kind.astype(np.int32))
        object.__setattr__(self, "coef", coef)
        object.__setattr__(self, "period", float(self.period))
        object.__setattr__(self, "shift", float(self.shift))

    @property
    def n(self) -> int:
        return self.kind.size

    @property
    def seamless(self) -> bool:
        """A periodic table of one piece that is smooth across its wrap (a cosine or a
        constant): it has no kinks, so the kernels need not stop at period boundaries."""
        return self.period > 0 and self.n == 1 and (self.kind[0] == COSINE or self.coef[0, 1] == 0)

    def shortest_piece(self, t0: float = -np.inf, t1: float = np.inf) -> float:
        """Length of the shortest piece that a run over [t0, t1] steps through: every piece
        of a periodic table, the pieces of an aperiodic one that overlap [t0, t1]; inf for
        a constant field (no piece boundary matters)."""
        if np.all(self.coef[:, 1] == 0) and np.all(self.kind == LINEAR) and np.ptp(self.coef[:, 0]) == 0:
            return np.inf
        a, b = self.knots[:-1], self.knots[1:]
        if self.period == 0:
            use = (b >= t0) & (a <= t1)
            a, b = a[use], b[use]
        return float(np.min(b - a)) if a.size else np.inf

    # --- host evaluation (mirrors kernels/field.py) ----------------------------------

    def local(self, t):
        t = np.asarray(t, float)
        if self.period > 0:
            s = t + self.shift
            origin = np.floor(s / self.period) * self.period - self.shift
            return t - origin, origin
        return t, np.zeros_like(t)

    def piece_index(self, u):
        return np.clip(np.searchsorted(self.knots, u, side="right") - 1, 0, self.n - 1)

    def __call__(self, t):
        """h(t), vectorized."""
        u, _ = self.local(t)
        j = self.piece_index(u)
        c = self.coef[j]
        lin = c[..., 0] + c[..., 1] * (u - self.knots[j])
        cos = c[..., 0] + c[..., 1] * np.cos(c[..., 2] * u + c[..., 3])
        return np.where(self.kind[j] == COSINE, cos, lin)

    def slope(self, t):
        """dh/dt(t) (right derivative at kinks), vectorized."""
        u, _ = self.local(t)
        j = self.piece_index(u)
        c = self.coef[j]
        return np.where(self.kind[j] == COSINE, -c[..., 1] * c[..., 2] * np.sin(c[..., 2] * u + c[..., 3]), c[..., 1])

    def kinks(self, t0: float, t1: float) -> np.ndarray:
        """All kink times in [t0, t1]: interior knots, repeated every period."""
        inner = self.knots[1:-1] if self.period == 0 else self.knots[:-1]
        if self.period == 0:
            k = inner
        else:
            m0 = np.floor((t0 + self.shift) / self.period) - 1
            m1 = np.ceil((t1 + self.shift) / self.period) + 1
            cycles = np.arange(m0, m1 + 1) * self.period - self.shift
            k = (cycles[:, None] + inner[None, :]).ravel()
        k = np.unique(k[(k >= t0) & (k <= t1) & (np.abs(k) < BIG)])
        if self.period > 0:  # knot 0 is a kink only if the field is not smooth there
            u = (k + self.shift) % self.period
            at_wrap = np.isclose(u, 0.0) | np.isclose(u, self.period)
            if np.all(self.kind == COSINE) or self.seamless:
                k = k[~at_wrap]
        return k

    # --- safety (ICNIRP) -------------------------------------------------------------

    def violations(self, h_limit: float = H_LIMIT, slew_limit: float = SLEW_LIMIT) -> list[str]:
        """Human-readable list of every place the field exceeds |h| <= 1 or |dh/dt| <= 0.59; for a
        periodic field as intervals within one period [0, P), adjacent ones merged."""
        found = []  # (what, t0, t1, value)
        for j in range(self.n):
            a, b = self.knots[j], self.knots[j + 1]
            c = self.coef[j]
            if self.kind[j] == COSINE:
                hmax, slew = abs(c[0]) + abs(c[1]), abs(c[1] * c[2])
            else:
                ends = [c[0]] if not np.isfinite(b - a) or abs(b - a) >= BIG else [c[0], c[0] + c[1] * (b - a)]
                hmax, slew = max(abs(e) for e in ends), abs(c[1])
            lo = -np.inf if a <= -BIG else a - self.shift
            hi = np.inf if b >= BIG else b - self.shift
            if hmax > h_limit * (1 + 1e-9):
                found += [("h", *span, hmax) for span in self._in_period(lo, hi)]
            if slew > slew_limit * (1 + 1e-9):
                found += [("slew", *span, slew) for span in self._in_period(lo, hi)]
        out = []
        for what, lo, hi, value in _merged(found, 1e-9 * max(self.period, 1.0)):
            where = f"t in [{lo:.6g}, {hi:.6g}]"
            if self.period > 0:
                whole = lo <= 0 and hi >= self.period * (1 - 1e-9)
                where = f"t in [0, {self.period:.6g}) (the whole period)" if whole else \
                    f"t in [{lo:.6g}, {hi:.6g}] (every period {self.period:.6g})"
            limit = f"|h| reaches {value:.6g} > {h_limit:g}" if what == "h" else \
                f"|dh/dt| = {value:.6g} > {slew_limit:g}"
            out.append(f"{where}: {limit}")
        return out

    def _in_period(self, lo: float, hi: float) -> list[tuple[float, float]]:
        """[lo, hi] as spans within [0, P) (split where it wraps); unchanged for aperiodic fields."""
        P = self.period
        if P <= 0 or not (np.isfinite(lo) and np.isfinite(hi)):
            return [(lo, hi)]
        if hi - lo >= P:
            return [(0.0, P)]
        a = lo % P
        b = a + (hi - lo)
        return [(a, b)] if b <= P * (1 + 1e-12) else [(a, P), (0.0, b - P)]


def _merged(found, eps: float):
    """Spans of the same violation (kind and value) that touch or overlap, merged."""
    out = []
    for what in ("h", "slew"):
        spans = sorted((lo, hi, v) for w, lo, hi, v in found if w == what)
        for lo, hi, v in spans:
            if out and out[-1][0] == what and lo <= out[-1][2] + eps and abs(v - out[-1][3]) <= 1e-9 * abs(v):
                w, a, b, u = out[-1]
                out[-1] = (w, a, max(b, hi), u)
            else:
                out.append((what, lo, hi, v))
    return sorted(out, key=lambda r: (r[1], r[0]))


def linear_table(t, h, period: float = 0.0, shift: float = 0.0, hold: bool = True) -> PieceTable:
    """Pieces through the points (t_k, h_k). Aperiodic tables (`period` 0) hold the end
    values before t_0 and after t_end (when `hold`)."""
    t = np.asarray(t, float)
    h = np.asarray(h, float)
    if t.size < 2 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(h))) or np.any(np.diff(t) <= 0):
        raise FieldError("field: a polyline needs two or more finite points at increasing times")
    slopes = np.diff(h) / np.diff(t)
    coef = np.zeros((t.size - 1, 4))
    coef[:, 0], coef[:, 1] = h[:-1], slopes
    knots = t
    if period == 0 and hold:
        knots = np.concatenate([[-BIG], t, [BIG]])
        coef = np.vstack([[h[0], 0, 0, 0], coef, [h[-1], 0, 0, 0]])
    return PieceTable(knots, np.zeros(coef.shape[0], np.int32), coef, float(period), float(shift))


def clip_polyline(t, h, lo: float, hi: float):
    """Insert the points where a polyline crosses lo or hi, then clip it to [lo, hi]:
    the result is piecewise linear again, its kinks exactly at the crossings."""
    t = np.asarray(t, float)
    h = np.asarray(h, float)
    with np.errstate(all="ignore"):  # non-finite inputs are refused by merge_close
        ts, hs = _with_crossings(t, h, lo, hi)
    return merge_close(np.array(ts), np.clip(np.array(hs), lo, hi))


def _with_crossings(t, h, lo: float, hi: float):
    ts, hs = [t[0]], [h[0]]
    for k in range(t.size - 1):
        t0, t1, h0, h1 = t[k], t[k + 1], h[k], h[k + 1]
        cross = []
        for level in (lo, hi):
            if (h0 - level) * (h1 - level) < 0:
                cross.append(t0 + (level - h0) / (h1 - h0) * (t1 - t0))
        for tc in sorted(cross):
            ts.append(tc)
            hs.append(h0 + (h1 - h0) * (tc - t0) / (t1 - t0))
        ts.append(t1)
        hs.append(h1)
    return ts, hs


def merge_close(t, h):
    """Drop points closer in time to the previous kept point than float64 steps resolve
    (1e-14 (1 + |t|)), always keeping the first and the last: the polyline keeps at least
    one piece. Refuses (FieldError) when a dropped point changes h by more than H_MERGE."""
    t, h = np.asarray(t, float), np.asarray(h, float)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(h))):
        raise FieldError("field: its times and values must be finite (an amplitude, slew rate or period "
                         "out of the float64 range?)")
    keep = [0]
    for k in range(1, t.size):
        if t[k] - t[keep[-1]] > 1e-14 * (1 + abs(t[k])):
            keep.append(k)
    if keep[-1] != t.size - 1:  # the end is kept, the kept point too close before it dropped
        if len(keep) > 1:
            keep.pop()
        keep.append(t.size - 1)
    if len(keep) == 1:
        raise FieldError(f"field: its duration {t[-1] - t[0]:.3g} is too short to step through in float64")
    dropped = np.setdiff1d(np.arange(t.size), keep)
    if dropped.size:
        ref = np.interp(t[dropped], t[keep], h[keep])
        worst = float(np.max(np.abs(h[dropped] - ref)))
        if worst > H_MERGE:
            span = float(np.min(np.diff(t)))
            raise FieldError(f"field: h changes by {worst:.3g} within {span:.3g} tau, faster than float64 "
                             "time can resolve (slew rate or amplitude too large for its period?)")
    return t[keep], h[keep]
