"""The three-sphere swimmer of SPEC section 1 as Warp functions (float64).

State of one swimmer: the pair distances x12, x23 and the middle bead x2.
Everything here is a pure @wp.func of the state and the design, in the order of the
SPEC: FENE spring and dipolar pair forces, bead forces, the mobility matrix expanded in
inverse distances, the bead velocities, and the shape rates with their Jacobian.
"""

import warp as wp

from ..model import MOBILITY_SCALE as _MOBILITY_SCALE

# `wp.func(inline=True)` inlines a function everywhere (the model's rates and Jacobian at the one call site of
# each run kernel, and the phases of the run kernels, which the CPU compiler would otherwise call with every struct
# they take copied, kernels/machine.py); `wp.func(inline=False)` keeps one out of line (the orbit's next state of
# kernels/periodic.py: on CUDA its working set then is not added to the steady kernel's own registers,
# docs/pages/explanation/gpu.md)
OUT_OF_LINE = {"inline": False}
INLINE = {"inline": True}

wp.set_module_options({"enable_backward": False})

f64 = wp.float64
MOBILITY_SCALE = wp.constant(wp.float64(_MOBILITY_SCALE))  # single-sphere mobility in time units (swarm.model's)


@wp.struct
class Design:
    """One swimmer: rest lengths l, spring constants k = c / l^5, maximal deviations lmax."""

    l1: wp.float64
    l2: wp.float64
    k1: wp.float64
    k2: wp.float64
    lmax1: wp.float64
    lmax2: wp.float64


@wp.func
def make_design(l1: f64, l2: f64, c1: f64, c2: f64, lmax1: f64, lmax2: f64) -> Design:
    d = Design()
    d.l1 = l1
    d.l2 = l2
    d.k1 = c1 / (l1 * l1 * l1 * l1 * l1)
    d.k2 = c2 / (l2 * l2 * l2 * l2 * l2)
    d.lmax1 = lmax1
    d.lmax2 = lmax2
    return d


# --- pair forces -------------------------------------------------------------------


@wp.func
def fene_force(x: f64, l: f64, k: f64, lmax: f64) -> f64:
    """k (x - l) / (1 - ((x - l)/lmax)^2): tension of one FENE spring."""
    e = (x - l) / lmax
    return k * (x - l) / (f64(1.0) - e * e)


@wp.func
def fene_stiffness(x: f64, l: f64, k: f64, lmax: f64) -> f64:
    """d/dx of fene_force: k (1 + e^2) / (1 - e^2)^2 with e = (x - l)/lmax."""
    e = (x - l) / lmax
    g = f64(1.0) - e * e
    return k * (f64(1.0) + e * e) / (g * g)


@wp.func
def dipole_force(x: f64, h2: f64) -> f64:
    """h^2 x^-4: attraction of two induced dipoles at distance x."""
    u = f64(1.0) / x
    return h2 * u * u * u * u


@wp.func
def dipole_stiffness(x: f64, h2: f64) -> f64:
    u = f64(1.0) / x
    return f64(-4.0) * h2 * u * u * u * u * u


@wp.func
def in_domain(x12: f64, x23: f64, d: Design) -> bool:
    """True while both springs are strictly inside the FENE domain |x - l| < lmax."""
    return wp.abs(x12 - d.l1) < d.lmax1 and wp.abs(x23 - d.l2) < d.lmax2


@wp.func
def bead_forces(x12: f64, x23: f64, h2: f64, d: Design) -> wp.vec3d:
    """F1 = F12 + F13, F2 = F23 - F12, F3 = -F23 - F13 (they sum to zero)."""
    F12 = dipole_force(x12, h2) + fene_force(x12, d.l1, d.k1, d.lmax1)
    F23 = dipole_force(x23, h2) + fene_force(x23, d.l2, d.k2, d.lmax2)
    F13 = dipole_force(x12 + x23, h2)
    return wp.vec3d(F12 + F13, F23 - F12, -F23 - F13)


# --- mobility matrix ---------------------------------------------------------------
# Entries are polynomials in the inverse distances p = 1/x12, q = 1/x23, r = 1/x13.
# Each helper returns the value and its partial derivatives in those inverse distances.


@wp.func
def reaches(order: int, n: int) -> f64:
    """1.0 where an expansion truncated at `order` keeps its terms of order n, else 0.0.

    The mobility multiplies each term by its weight instead of branching on the order, so
    every order runs the same straight-line code, which the GPU compiler fits in far fewer
    registers (docs/pages/explanation/gpu.md). The results are bit for bit those of leaving
    the terms out: a term times 1.0 is itself, and a term times 0.0 adds zero, for every
    state in the FENE domain (where the terms are finite)."""
    return wp.where(order >= n, f64(1.0), f64(0.0))


@wp.func
def self_mobility(a: f64, b: f64, order: int) -> wp.vec3d:
    """1 - 3.75 (a^4 + b^4) + 5.5 (a^6 + b^6), truncated at `order`; (value, d/da, d/db)."""
    w4 = reaches(order, 4)
    w6 = reaches(order, 6)
    v = f64(1.0) - w4 * (f64(3.75) * (a * a * a * a + b * b * b * b))
    da = f64(0.0) - w4 * (f64(15.0) * a * a * a)
    db = f64(0.0) - w4 * (f64(15.0) * b * b * b)
    v = v + w6 * (f64(5.5) * (a * a * a * a * a * a + b * b * b * b * b * b))
    da = da + w6 * (f64(33.0) * a * a * a * a * a)
    db = db + w6 * (f64(33.0) * b * b * b * b * b)
    return wp.vec3d(v, da, db)


@wp.func
def pair_mobility(a: f64, b: f64, c: f64, sgn: f64, order: int) -> wp.vec4d:
    """1.5 a - a^3 + sgn (-3.75 b^2 c^2 + 6 b^2 c^2 (b^2 + c^2)) - 6.5 b^3 c^3.

    a is the inverse distance of the pair itself, b and c those of the two other pairs;
    sgn = +1 for M12 and M23, -1 for M13. Returns (value, d/da, d/db, d/dc).
    """
    w1 = reaches(order, 1)
    w3 = reaches(order, 3)
    w4 = reaches(order, 4)
    w6 = reaches(order, 6)
    v = w1 * (f64(1.5) * a)
    da = w1 * f64(1.5)
    v = v - w3 * (a * a * a)
    da = da - w3 * (f64(3.0) * a * a)
    b2 = b * b
    c2 = c * c
    v = v - w4 * (sgn * f64(3.75) * b2 * c2)
    db = f64(0.0) - w4 * (sgn * f64(7.5) * b * c2)
    dc = f64(0.0) - w4 * (sgn * f64(7.5) * b2 * c)
    v = v + w6 * (sgn * f64(6.0) * b2 * c2 * (b2 + c2)) - w6 * (f64(6.5) * b2 * b * c2 * c)
    db = db + w6 * (sgn * f64(6.0) * (f64(4.0) * b2 * b * c2 + f64(2.0) * b * c2 * c2)) - w6 * (f64(19.5) * b2 * c2 * c)
    dc = dc + w6 * (sgn * f64(6.0) * (f64(2.0) * b2 * b2 * c + f64(4.0) * b2 * c2 * c)) - w6 * (f64(19.5) * b2 * b * c2)
    return wp.vec4d(v, da, db, dc)


@wp.func
def mobility(x12: f64, x23: f64, order: int) -> wp.mat33d:
    """The symmetric 3x3 mobility matrix M(x12, x23) of SPEC section 1."""
    p = f64(1.0) / x12
    q = f64(1.0) / x23
    r = f64(1.0) / (x12 + x23)
    M11 = self_mobility(p, r, order)[0]
    M22 = self_mobility(p, q, order)[0]
    M33 = self_mobility(r, q, order)[0]
    M12 = pair_mobility(p, r, q, f64(1.0), order)[0]
    M23 = pair_mobility(q, p, r, f64(1.0), order)[0]
    M13 = pair_mobility(r, p, q, f64(-1.0), order)[0]
    return wp.mat33d(M11, M12, M13, M12, M22, M23, M13, M23, M33)


# the six products of mobility_columns, one per row: M F, dM/dx12 F, M dF12, dM/dx23 F, M dF23, M G
Products = wp.types.matrix(shape=(6, 3), dtype=wp.float64)


@wp.func
def column_products(m: wp.vec3d, a: wp.vec3d, b: wp.vec3d, j: int, F: wp.vec3d, dF12: wp.vec3d, dF23: wp.vec3d,
                    G: wp.vec3d) -> Products:
    """Column j of M, dM/dx12 and dM/dx23 (m, a, b) times entry j of each force vector."""
    return wp.matrix_from_rows(m * F[j], a * F[j], m * dF12[j], b * F[j], m * dF23[j], m * G[j])


@wp.func
def mobility_columns(x12: f64, x23: f64, order: int, F: wp.vec3d, dF12: wp.vec3d, dF23: wp.vec3d,
                     G: wp.vec3d) -> Products:
    """The products of the mobility M(x12, x23) and of dM/dx12, dM/dx23 with bead-force
    vectors (the rows of Products), summed column by column so that no more than one column
    of the three matrices is held at a time, in the order of a matrix-vector product (column
    0 times the vector's first entry, then columns 1 and 2). Derivatives by the chain rule
    dp/dx12 = -p^2, dr/dx12 = dr/dx23 = -r^2."""
    p = f64(1.0) / x12
    q = f64(1.0) / x23
    r = f64(1.0) / (x12 + x23)
    pp = -p * p
    qq = -q * q
    rr = -r * r
    # column 0: M11, M12, M13
    s11 = self_mobility(p, r, order)
    o12 = pair_mobility(p, r, q, f64(1.0), order)
    o13 = pair_mobility(r, p, q, f64(-1.0), order)
    a12 = o12[1] * pp + o12[2] * rr
    a13 = o13[1] * rr + o13[2] * pp
    b12 = o12[2] * rr + o12[3] * qq
    b13 = o13[1] * rr + o13[3] * qq
    P = column_products(wp.vec3d(s11[0], o12[0], o13[0]), wp.vec3d(s11[1] * pp + s11[2] * rr, a12, a13),
                        wp.vec3d(s11[2] * rr, b12, b13), 0, F, dF12, dF23, G)
    # column 1: M12, M22, M23
    s22 = self_mobility(p, q, order)
    o23 = pair_mobility(q, p, r, f64(1.0), order)
    a23 = o23[2] * pp + o23[3] * rr
    b23 = o23[1] * qq + o23[3] * rr
    P = P + column_products(wp.vec3d(o12[0], s22[0], o23[0]), wp.vec3d(a12, s22[1] * pp, a23),
                            wp.vec3d(b12, s22[2] * qq, b23), 1, F, dF12, dF23, G)
    # column 2: M13, M23, M33
    s33 = self_mobility(r, q, order)
    P = P + column_products(wp.vec3d(o13[0], o23[0], s33[0]), wp.vec3d(a13, a23, s33[1] * rr),
                            wp.vec3d(b13, b23, s33[1] * rr + s33[2] * qq), 2, F, dF12, dF23, G)
    return P


# --- equations of motion -----------------------------------------------------------


@wp.func
def bead_velocities(x12: f64, x23: f64, h2: f64, d: Design, order: int) -> wp.vec3d:
    """dx_i/dt = 10^6 sum_j M_ij F_j."""
    return MOBILITY_SCALE * (mobility(x12, x23, order) * bead_forces(x12, x23, h2, d))


@wp.func(**INLINE)
def shape_rate(x12: f64, x23: f64, h2: f64, d: Design, order: int) -> wp.vec3d:
    """(dx12/dt, dx23/dt, dx2/dt) = (v2 - v1, v3 - v2, v2)."""
    v = bead_velocities(x12, x23, h2, d, order)
    return wp.vec3d(v[1] - v[0], v[2] - v[1], v[1])


@wp.func(**INLINE)
def rate_jacobian(x12: f64, x23: f64, h2: f64, d: Design, order: int):
    """Rates (dx12/dt, dx23/dt, dx2/dt), their 3x3 Jacobian in (x12, x23, x2) (the last
    column is zero: nothing depends on x2) and their derivative in h^2 (the rates are affine
    in h^2 through the dipole forces)."""
    F = bead_forces(x12, x23, h2, d)
    s12 = dipole_stiffness(x12, h2) + fene_stiffness(x12, d.l1, d.k1, d.lmax1)
    s23 = dipole_stiffness(x23, h2) + fene_stiffness(x23, d.l2, d.k2, d.lmax2)
    s13 = dipole_stiffness(x12 + x23, h2)
    dF12 = wp.vec3d(s12 + s13, -s12, -s13)
    dF23 = wp.vec3d(s13, s23, -s23 - s13)
    D12 = dipole_force(x12, f64(1.0))
    D23 = dipole_force(x23, f64(1.0))
    D13 = dipole_force(x12 + x23, f64(1.0))
    P = mobility_columns(x12, x23, order, F, dF12, dF23, wp.vec3d(D12 + D13, D23 - D12, -D23 - D13))
    v = MOBILITY_SCALE * P[0]
    w12 = MOBILITY_SCALE * (P[1] + P[2])
    w23 = MOBILITY_SCALE * (P[3] + P[4])
    rate = wp.vec3d(v[1] - v[0], v[2] - v[1], v[1])
    z = f64(0.0)
    J = wp.mat33d(w12[1] - w12[0], w23[1] - w23[0], z, w12[2] - w12[1], w23[2] - w23[1], z, w12[1], w23[1], z)
    g = MOBILITY_SCALE * P[5]
    return rate, J, wp.vec3d(g[1] - g[0], g[2] - g[1], g[1])


@wp.func
def shape_rate_jacobian(x12: f64, x23: f64, h2: f64, d: Design, order: int):
    """Shape rates and their 2x2 Jacobian with respect to (x12, x23)."""
    rate, J, g = rate_jacobian(x12, x23, h2, d, order)
    return rate, wp.mat22d(J[0, 0], J[0, 1], J[1, 0], J[1, 1])


@wp.func
def collapsed_state(h: f64, d: Design) -> wp.vec3d:
    """The collapsed start of SPEC section 3 as (x12, x23, x2) with x2 = 0."""
    h2 = h * h
    s1 = d.l1 - d.lmax1
    s2 = d.l2 - d.lmax2
    dd = f64(1.0) / ((s1 + s2) * (s1 + s2) * (s1 + s2) * (s1 + s2))
    w1 = f64(1.0) / (s1 * s1 * s1 * s1)
    w2 = f64(1.0) / (s2 * s2 * s2 * s2)
    x1 = -d.l1 + d.lmax1 * (f64(1.0) - d.k1 * d.lmax1 / (f64(2.0) * h2 * (w1 + dd) + d.k1 * d.lmax1))
    x3 = d.l2 - d.lmax2 * (f64(1.0) - d.k2 * d.lmax2 / (f64(2.0) * h2 * (w2 + dd) + d.k2 * d.lmax2))
    return wp.vec3d(-x1, x3, f64(0.0))
