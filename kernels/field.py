"""Evaluation of the shared field h(t) from its piece table (built by swarm.fields.table).

The table is the one encoding of a field, read by the host and by the kernels alike:
pieces on a local time u between knots start[j] and stop[j], each linear
(h = c0 + c1 (u - start[j])) or a cosine (h = c0 + c1 cos(c2 u + c3)). A periodic field
maps t to u = (t + shift) mod period; an aperiodic one uses u = t and its first and last
pieces reach out to -/+ 1e300 holding the end values. Knots are the field's kinks, except
the wrap of a seamless table (one periodic piece smooth across it: a cosine or a
constant). The host guarantees every field at least one piece, finite coefficients, and
pieces long against the resolution of the run's times; the search below is bounded
whatever it is given (at most n + 1 steps past knots) and never leaves the field's pieces.
"""

import warp as wp

from ..fields.table import BIG as _BIG
from ..fields.table import COSINE as _COSINE
from ..fields.table import LINEAR as _LINEAR

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
# the piece kinds and the reach of an aperiodic table's end pieces: swarm.fields.table's values
LINEAR = wp.constant(int(_LINEAR))
COSINE = wp.constant(int(_COSINE))
BIG = wp.constant(wp.float64(_BIG))


@wp.struct
class FieldTable:
    """A bank of fields: the pieces of all fields back to back; field fi owns pieces
    first[fi] .. first[fi] + n[fi] - 1. A single field is a bank of one."""

    start: wp.array(dtype=wp.float64)  # left knot of each piece (local time)
    stop: wp.array(dtype=wp.float64)  # right knot of each piece
    kind: wp.array(dtype=wp.int32)
    coef: wp.array(dtype=wp.vec4d)
    first: wp.array(dtype=wp.int32)  # per field
    n: wp.array(dtype=wp.int32)
    period: wp.array(dtype=wp.float64)  # > 0 periodic, 0 aperiodic
    shift: wp.array(dtype=wp.float64)


@wp.struct
class Piece:
    """The piece a step lives on: its global index and the time at which its local u = 0."""

    j: wp.int32
    origin: wp.float64  # t = origin + u
    end: wp.float64  # global time of the piece's right knot (the next kink)


@wp.func
def local_time(f: FieldTable, fi: int, t: f64) -> wp.vec2d:
    """(u, origin) with t = origin + u; origin is a whole number of periods minus shift."""
    P = f.period[fi]
    if P > f64(0.0):
        origin = wp.floor((t + f.shift[fi]) / P) * P - f.shift[fi]
        return wp.vec2d(t - origin, origin)
    return wp.vec2d(t, f64(0.0))


@wp.func
def seamless(f: FieldTable, fi: int) -> bool:
    """One periodic piece, smooth across the wrap: no kink at period boundaries."""
    j = f.first[fi]
    return f.period[fi] > f64(0.0) and f.n[fi] == 1 and (f.kind[j] == COSINE or f.coef[j][1] == f64(0.0))


@wp.func
def last_start(f: FieldTable, j0: int, last: int, u: f64, hint: int) -> int:
    """The largest j in [j0, last] with start[j] <= u (j0 where there is none): the piece `hint`
    or the one after it where it is one of them (a run moving forward in time finds its piece at
    once), else by halving [j0, last]. The result is the same whatever the hint."""
    if hint >= j0 and hint <= last:
        if f.start[hint] <= u:
            if hint == last:
                return hint
            if f.start[hint + 1] > u:
                return hint
            if hint + 1 == last:
                return last
            if f.start[hint + 2] > u:
                return hint + 1
    lo = j0
    hi = last
    while lo < hi:  # halves [lo, hi] each pass
        mid = (lo + hi + 1) // 2
        if f.start[mid] <= u:
            lo = mid
        else:
            hi = mid - 1
    return lo


@wp.func
def find_piece(f: FieldTable, fi: int, t: f64) -> Piece:
    """The piece of field fi that holds [t, t + dt) for small dt > 0 (a knot at t belongs
    to the piece on its right); p.end is the next kink (BIG for a seamless field)."""
    return find_piece_near(f, fi, t, -1)


@wp.func
def find_piece_near(f: FieldTable, fi: int, t: f64, hint: int) -> Piece:
    """find_piece, looked for first at the piece `hint` (a global piece index, typically the
    piece of an earlier time; any hint gives the same piece) and the one after it."""
    lt = local_time(f, fi, t)
    u = lt[0]
    origin = lt[1]
    j0 = f.first[fi]
    last = j0 + wp.max(f.n[fi], 1) - 1
    j = last_start(f, j0, last, u, hint)
    tol = f64(1.0e-12) * (f64(1.0) + wp.abs(t))
    for _ in range(f.n[fi] + 1):  # step past a knot that t sits on up to rounding
        eps = wp.min(tol, f64(0.25) * (f.stop[j] - f.start[j]))  # never more than a piece
        if origin + f.stop[j] - t > eps:
            break
        if j < last:
            j = j + 1
        elif f.period[fi] > f64(0.0):
            j = j0
            origin = origin + f.period[fi]
        else:
            break
    p = Piece()
    p.j = j
    p.origin = origin
    p.end = origin + f.stop[j]
    if seamless(f, fi):
        p.end = BIG
    return p


@wp.func
def piece_value(f: FieldTable, p: Piece, t: f64) -> f64:
    """h(t) by the formula of piece p (extended smoothly past its ends)."""
    c = f.coef[p.j]
    u = t - p.origin
    if f.kind[p.j] == COSINE:
        return c[0] + c[1] * wp.cos(c[2] * u + c[3])
    return c[0] + c[1] * (u - f.start[p.j])


@wp.func
def piece_rate(f: FieldTable, p: Piece, t: f64) -> f64:
    """dh/dt by the formula of piece p (the non-autonomous term of a Rosenbrock step)."""
    c = f.coef[p.j]
    if f.kind[p.j] == COSINE:
        return -c[1] * c[2] * wp.sin(c[2] * (t - p.origin) + c[3])
    return c[1]


@wp.func
def field_value(f: FieldTable, fi: int, t: f64) -> f64:
    return piece_value(f, find_piece(f, fi, t), t)
