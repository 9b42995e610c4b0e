"""The model contract of the kernels: one swimmer's `Model` (its design, its beads' magnetic
factors, the wall, the hydrodynamic order) behind the rates and their Jacobian (SPEC section 1).

State of one swimmer: the pair distances x12, x23 and the middle bead x2. The terms (pair
forces, bulk mobility, the wall's image terms, the collapsed start) are generated from their
one declaration (swarm/physics/declaration.py) into kernels/terms.py; this module assembles
them: bead forces, the mobility matrix, the bead velocities, the shape rates with their
Jacobian. The methods (kernels/rosenbrock.py, esdirk.py, driver.py, machine.py) see a `Model`
and these functions only, never the model's parts.
"""

import warp as wp

from ..model import MOBILITY_SCALE as _MOBILITY_SCALE
from .variant import LABORATORY
from .terms import (WallConstants, collapsed_shape, dipole_force, fene_force, pair_bulk, self_bulk, wall_constants,
                    wall_pair_series)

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


# The laboratory's terms (each bead's magnetic factor, the wall) are compiled in or out: the kernels package
# loaded as swarm.kernels has them out and runs the bulk model of SPEC section 1 within the GPU's register budget;
# loaded again as swarm.kernels_laboratory (kernels.variant) it has them in. Where they are in and at their
# nominal values (m = 1, no wall) they change nothing, bit for bit: a factor of 1.0 and a wall term of 0.0.
_FIELDS = {"l1": f64, "l2": f64, "k1": f64, "k2": f64, "lmax1": f64, "lmax2": f64}
if LABORATORY:
    _FIELDS.update({"m12": f64, "m23": f64, "m13": f64, "wall": WallConstants})

Model = wp.struct(type("Model", (), {
    "__annotations__": _FIELDS, "__module__": __name__, "__qualname__": "Model",
    "__doc__": "One swimmer's model: rest lengths l, spring constants k = c / l^5, maximal deviations lmax; with "
               "the laboratory's terms, the products of its beads' magnetic factors m12 = m1 m2, m23 = m2 m3, "
               "m13 = m1 m3 and the wall's terms of its inverse centre height u = 1/H alone (wall_constants: its self "
               "term, u^2 and its pair term's coefficients; all 0 at u = 0, no wall)."}))


@wp.func
def make_model(l1: f64, l2: f64, c1: f64, c2: f64, lmax1: f64, lmax2: f64, m1: f64, m2: f64, m3: f64,
               height: f64) -> Model:
    """The model of a design (SPEC names), its beads' magnetic factors m1, m2, m3 (1: nominal) and the
    wall's centre height (infinite: no wall); the last four are read only with the laboratory's terms."""
    d = Model()
    d.l1 = l1
    d.l2 = l2
    d.k1 = c1 / (l1 * l1 * l1 * l1 * l1)
    d.k2 = c2 / (l2 * l2 * l2 * l2 * l2)
    d.lmax1 = lmax1
    d.lmax2 = lmax2
    if wp.static(LABORATORY):
        d.m12 = m1 * m2
        d.m23 = m2 * m3
        d.m13 = m1 * m3
        d.wall = wall_constants(f64(1.0) / height)
    return d


@wp.func
def magnetic(d: Model) -> wp.vec3d:
    """The pairs' magnetic factors (m12, m23, m13): 1 without the laboratory's terms."""
    if wp.static(LABORATORY):
        return wp.vec3d(d.m12, d.m23, d.m13)
    return wp.vec3d(f64(1.0), f64(1.0), f64(1.0))


# --- pair forces -------------------------------------------------------------------


@wp.func
def in_domain(x12: f64, x23: f64, d: Model) -> bool:
    """True while both springs are strictly inside the FENE domain |x - l| < lmax."""
    return wp.abs(x12 - d.l1) < d.lmax1 and wp.abs(x23 - d.l2) < d.lmax2


@wp.func
def pair_forces(x12: f64, x23: f64, h2: f64, d: Model):
    """(F12, F23, F13) with their derivatives in their own distance: each a vec2d (value, d/dx)."""
    m = magnetic(d)
    F12 = dipole_force(x12, h2, m[0]) + fene_force(x12, d.l1, d.k1, d.lmax1)
    F23 = dipole_force(x23, h2, m[1]) + fene_force(x23, d.l2, d.k2, d.lmax2)
    F13 = dipole_force(x12 + x23, h2, m[2])
    return F12, F23, F13


@wp.func
def bead_forces(x12: f64, x23: f64, h2: f64, d: Model) -> wp.vec3d:
    """F1 = F12 + F13, F2 = F23 - F12, F3 = -F23 - F13 (they sum to zero)."""
    F12, F23, F13 = pair_forces(x12, x23, h2, d)
    return wp.vec3d(F12[0] + F13[0], F23[0] - F12[0], -F23[0] - F13[0])


# --- mobility matrix ---------------------------------------------------------------
# The bulk entries are polynomials in the inverse distances p = 1/x12, q = 1/x23, r = 1/x13
# (their terms weighted by the order's truncation); the wall adds its image terms, in the
# distances themselves, at every order from 1 on (its self term at every order).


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
def self_entry(a: f64, b: f64, d: Model, order: int) -> wp.vec3d:
    """A diagonal entry: (value, d/da, d/db), a and b the inverse distances to the two others."""
    s = self_bulk(a, b, reaches(order, 4), reaches(order, 6))
    if wp.static(LABORATORY):
        return wp.vec3d(s[0] + d.wall[0], s[1], s[2])
    return s


@wp.func
def pair_entry(x: f64, a: f64, b: f64, c: f64, sgn: f64, d: Model, order: int) -> wp.vec4d:
    """An off-diagonal entry: (value, d/da, d/db, d/dc), x the pair's distance and a = 1/x its inverse,
    b and c the others' inverse distances (sgn: +1 for M12 and M23, -1 for M13). The wall's term is a
    function of x (its series, with the swimmer's coefficients); its derivative enters d/da by the chain rule
    dx/da = -1/a^2 = -x^2."""
    o = pair_bulk(a, b, c, sgn, reaches(order, 1), reaches(order, 3), reaches(order, 4), reaches(order, 6))
    if wp.static(LABORATORY):
        wc = d.wall
        if wc[1] > f64(0.0):  # a wall (u^2 > 0); without one its terms are exact zeros, not evaluated
            w = reaches(order, 1) * wall_pair_series(x, wc[1], wc[2], wc[3], wc[4], wc[5], wc[6])
            return wp.vec4d(o[0] + w[0], o[1] - w[1] * (x * x), o[2], o[3])
    return o


@wp.func
def symmetric(M11: f64, M22: f64, M33: f64, M12: f64, M23: f64, M13: f64) -> wp.mat33d:
    """The symmetric 3x3 matrix of its diagonal and upper entries."""
    return wp.mat33d(M11, M12, M13, M12, M22, M23, M13, M23, M33)


@wp.func
def mobility(x12: f64, x23: f64, d: Model, order: int) -> wp.mat33d:
    """The symmetric 3x3 mobility matrix M(x12, x23) of SPEC section 1, with the wall's terms."""
    x13 = x12 + x23
    p = f64(1.0) / x12
    q = f64(1.0) / x23
    r = f64(1.0) / x13
    M11 = self_entry(p, r, d, order)[0]
    M22 = self_entry(p, q, d, order)[0]
    M33 = self_entry(r, q, d, order)[0]
    M12 = pair_entry(x12, p, r, q, f64(1.0), d, order)[0]
    M23 = pair_entry(x23, q, p, r, f64(1.0), d, order)[0]
    M13 = pair_entry(x13, r, p, q, f64(-1.0), d, order)[0]
    return symmetric(M11, M22, M33, M12, M23, M13)


# the four products of mobility_terms, one per row: M F, dM/dx12 F + M dF12, dM/dx23 F + M dF23, M G
Products = wp.types.matrix(shape=(4, 3), dtype=wp.float64)

# the bead-coordinate directions of x12 = x2 - x1 and x23 = x3 - x2: d/dx1 = -d/dx12, d/dx2 = d/dx12 - d/dx23,
# d/dx3 = d/dx23, so div M = dM/dx12 E12 + dM/dx23 E23 (the Ito drift's thermal term kT div M)
E12 = wp.constant(wp.vec3d(-1.0, 1.0, 0.0))
E23 = wp.constant(wp.vec3d(0.0, -1.0, 1.0))


@wp.func
def column_products(m: wp.vec3d, a: wp.vec3d, b: wp.vec3d, j: int, F: wp.vec3d, dF12: wp.vec3d, dF23: wp.vec3d,
                    G: wp.vec3d) -> Products:
    """Column j of M, dM/dx12 and dM/dx23 (m, a, b) times entry j of each force vector."""
    return wp.matrix_from_rows(m * F[j], a * F[j] + m * dF12[j], b * F[j] + m * dF23[j], m * G[j])


@wp.func(**INLINE)
def mobility_terms(x12: f64, x23: f64, d: Model, order: int, F: wp.vec3d, dF12: wp.vec3d, dF23: wp.vec3d,
                   G: wp.vec3d):
    """From one evaluation of the mobility's entries and their derivatives: the products of the
    mobility M(x12, x23) and of dM/dx12, dM/dx23 with bead-force vectors (the rows of Products),
    the matrix M itself and its divergence in the bead coordinates, dM/dx12 E12 + dM/dx23 E23
    (each summed on its own, column by column). The products are summed column by column so that
    no more than one column of the three matrices is held at a time, in the order of a
    matrix-vector product (column 0 times the vector's first entry, then columns 1 and 2).
    Derivatives by the chain rule dp/dx12 = -p^2, dr/dx12 = dr/dx23 = -r^2. (Products, M, div M)."""
    x13 = x12 + x23
    p = f64(1.0) / x12
    q = f64(1.0) / x23
    r = f64(1.0) / x13
    pp = -p * p
    qq = -q * q
    rr = -r * r
    # column 0: M11, M12, M13
    s11 = self_entry(p, r, d, order)
    o12 = pair_entry(x12, p, r, q, f64(1.0), d, order)
    o13 = pair_entry(x13, r, p, q, f64(-1.0), d, order)
    a12 = o12[1] * pp + o12[2] * rr
    a13 = o13[1] * rr + o13[2] * pp
    b12 = o12[2] * rr + o12[3] * qq
    b13 = o13[1] * rr + o13[3] * qq
    a = wp.vec3d(s11[1] * pp + s11[2] * rr, a12, a13)
    b = wp.vec3d(s11[2] * rr, b12, b13)
    P = column_products(wp.vec3d(s11[0], o12[0], o13[0]), a, b, 0, F, dF12, dF23, G)
    D12 = a * E12[0]
    D23 = b * E23[0]
    # column 1: M12, M22, M23
    s22 = self_entry(p, q, d, order)
    o23 = pair_entry(x23, q, p, r, f64(1.0), d, order)
    a23 = o23[2] * pp + o23[3] * rr
    b23 = o23[1] * qq + o23[3] * rr
    a = wp.vec3d(a12, s22[1] * pp, a23)
    b = wp.vec3d(b12, s22[2] * qq, b23)
    P = P + column_products(wp.vec3d(o12[0], s22[0], o23[0]), a, b, 1, F, dF12, dF23, G)
    D12 = D12 + a * E12[1]
    D23 = D23 + b * E23[1]
    # column 2: M13, M23, M33
    s33 = self_entry(r, q, d, order)
    a = wp.vec3d(a13, a23, s33[1] * rr)
    b = wp.vec3d(b13, b23, s33[1] * rr + s33[2] * qq)
    P = P + column_products(wp.vec3d(o13[0], o23[0], s33[0]), a, b, 2, F, dF12, dF23, G)
    D12 = D12 + a * E12[2]
    D23 = D23 + b * E23[2]
    return P, symmetric(s11[0], s22[0], s33[0], o12[0], o23[0], o13[0]), D12 + D23


# --- equations of motion -----------------------------------------------------------


@wp.func
def bead_velocities(x12: f64, x23: f64, h2: f64, d: Model, order: int) -> wp.vec3d:
    """dx_i/dt = 10^6 sum_j M_ij F_j."""
    return MOBILITY_SCALE * (mobility(x12, x23, d, order) * bead_forces(x12, x23, h2, d))


@wp.func(**INLINE)
def shape_rate(x12: f64, x23: f64, h2: f64, d: Model, order: int) -> wp.vec3d:
    """(dx12/dt, dx23/dt, dx2/dt) = (v2 - v1, v3 - v2, v2)."""
    v = bead_velocities(x12, x23, h2, d, order)
    return wp.vec3d(v[1] - v[0], v[2] - v[1], v[1])


@wp.func(**INLINE)
def rate_jacobian_mobility(x12: f64, x23: f64, h2: f64, d: Model, order: int):
    """Rates (dx12/dt, dx23/dt, dx2/dt), their 3x3 Jacobian in (x12, x23, x2) (the last
    column is zero: nothing depends on x2), their derivative in h^2 (the rates are affine
    in h^2 through the dipole forces), and from the same evaluation of the mobility the matrix M
    and its divergence div M, which the thermal noise needs (its drift kT div M)."""
    F = bead_forces(x12, x23, h2, d)
    m = magnetic(d)
    s12 = dipole_force(x12, h2, m[0])[1] + fene_force(x12, d.l1, d.k1, d.lmax1)[1]
    s23 = dipole_force(x23, h2, m[1])[1] + fene_force(x23, d.l2, d.k2, d.lmax2)[1]
    s13 = dipole_force(x12 + x23, h2, m[2])[1]
    dF12 = wp.vec3d(s12 + s13, -s12, -s13)
    dF23 = wp.vec3d(s13, s23, -s23 - s13)
    D12 = dipole_force(x12, f64(1.0), m[0])[0]
    D23 = dipole_force(x23, f64(1.0), m[1])[0]
    D13 = dipole_force(x12 + x23, f64(1.0), m[2])[0]
    P, M, div = mobility_terms(x12, x23, d, order, F, dF12, dF23, wp.vec3d(D12 + D13, D23 - D12, -D23 - D13))
    v = MOBILITY_SCALE * P[0]
    w12 = MOBILITY_SCALE * P[1]
    w23 = MOBILITY_SCALE * P[2]
    rate = wp.vec3d(v[1] - v[0], v[2] - v[1], v[1])
    z = f64(0.0)
    J = wp.mat33d(w12[1] - w12[0], w23[1] - w23[0], z, w12[2] - w12[1], w23[2] - w23[1], z, w12[1], w23[1], z)
    g = MOBILITY_SCALE * P[3]
    return rate, J, wp.vec3d(g[1] - g[0], g[2] - g[1], g[1]), M, div


@wp.func(**INLINE)
def rate_jacobian(x12: f64, x23: f64, h2: f64, d: Model, order: int):
    """Rates, their Jacobian and their derivative in h^2 (rate_jacobian_mobility's first three)."""
    rate, J, g, M, div = rate_jacobian_mobility(x12, x23, h2, d, order)
    return rate, J, g


@wp.func
def shape_rate_jacobian(x12: f64, x23: f64, h2: f64, d: Model, order: int):
    """Shape rates and their 2x2 Jacobian with respect to (x12, x23)."""
    rate, J, g = rate_jacobian(x12, x23, h2, d, order)
    return rate, wp.mat22d(J[0, 0], J[0, 1], J[1, 0], J[1, 1])


@wp.func
def bead_positions(x: wp.vec3d) -> wp.vec3d:
    """The shape (x12, x23, x2) -> the bead positions (x1, x2, x3)."""
    return wp.vec3d(x[2] - x[0], x[2], x[2] + x[1])


@wp.func
def start_state(x0: wp.array2d(dtype=f64), i: int, collapsed: int, h: f64, d: Model) -> wp.vec3d:
    """Swimmer i's start as (x12, x23, x2): collapsed at the field h (collapsed != 0), else its
    bead positions x0[i]."""
    if collapsed != 0:
        return collapsed_state(h, d)
    return wp.vec3d(x0[i, 1] - x0[i, 0], x0[i, 2] - x0[i, 1], x0[i, 1])


@wp.func
def collapsed_state(h: f64, d: Model) -> wp.vec3d:
    """The collapsed start of SPEC section 3 as (x12, x23, x2) with x2 = 0."""
    m = magnetic(d)
    s = collapsed_shape(h * h, d.l1, d.l2, d.k1, d.k2, d.lmax1, d.lmax2, m[0], m[1], m[2])
    return wp.vec3d(s[0], s[1], f64(0.0))

