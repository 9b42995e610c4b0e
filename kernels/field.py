"""Evaluation of the shared field h(t) from its piece table (built by swarm.fields.table).

The table is the one encoding of a field, read by the host and by the kernels alike:
pieces on a local time u between knots[j] and knots[j+1], each linear
(h = c0 + c1 (u - knots[j])) or a cosine (h = c0 + c1 cos(c2 u + c3)). A periodic field
maps t to u = (t + shift) mod period; an aperiodic one uses u = t and its first and last
pieces reach out to -/+ 1e300 holding the end values. Knots are the field's kinks.
"""

import warp as wp

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
LINEAR = wp.constant(0)
COSINE = wp.constant(1)


@wp.struct
class FieldTable:
    knots: wp.array(dtype=wp.float64)  # n + 1 piece boundaries in local time
    kind: wp.array(dtype=wp.int32)  # n piece kinds
    coef: wp.array(dtype=wp.vec4d)  # n piece coefficients
    n: wp.int32
    period: wp.float64  # > 0 periodic, 0 aperiodic
    shift: wp.float64


@wp.struct
class Piece:
    """The piece a step lives on: its index and the global time at which its local u = 0."""

    j: wp.int32
    origin: wp.float64  # t = origin + u
    end: wp.float64  # global time of the piece's right knot (the next kink)


@wp.func
def local_time(f: FieldTable, t: f64) -> wp.vec2d:
    """(u, origin) with t = origin + u; origin is a whole number of periods minus shift."""
    if f.period > f64(0.0):
        s = t + f.shift
        m = wp.floor(s / f.period)
        origin = m * f.period - f.shift
        return wp.vec2d(t - origin, origin)
    return wp.vec2d(t, f64(0.0))


@wp.func
def find_piece(f: FieldTable, t: f64) -> Piece:
    """The piece that holds [t, t + dt) for small dt > 0: a knot at t belongs to the right."""
    lt = local_time(f, t)
    u = lt[0]
    origin = lt[1]
    lo = int(0)
    hi = f.n - 1
    while lo < hi:  # largest j with knots[j] <= u
        mid = (lo + hi + 1) // 2
        if f.knots[mid] <= u:
            lo = mid
        else:
            hi = mid - 1
    j = lo
    eps = f64(1.0e-12) * (f64(1.0) + wp.abs(t))
    # step past a knot that t sits on up to rounding
    while origin + f.knots[j + 1] - t <= eps:
        j = j + 1
        if j >= f.n:
            if f.period > f64(0.0):
                j = 0
                origin = origin + f.period
            else:
                j = f.n - 1
                break
    p = Piece()
    p.j = j
    p.origin = origin
    p.end = origin + f.knots[j + 1]
    return p


@wp.func
def piece_value(f: FieldTable, p: Piece, t: f64) -> f64:
    """h(t) by the formula of piece p (extended smoothly past its ends)."""
    c = f.coef[p.j]
    u = t - p.origin
    if f.kind[p.j] == COSINE:
        return c[0] + c[1] * wp.cos(c[2] * u + c[3])
    return c[0] + c[1] * (u - f.knots[p.j])


@wp.func
def field_value(f: FieldTable, t: f64) -> f64:
    return piece_value(f, find_piece(f, t), t)
