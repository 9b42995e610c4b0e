"""Every term of the swimmer model as a sympy expression: the one declaration from which the
kernels' rates and Jacobian (kernels/terms.py) and the host reference (swarm/physics/terms.py)
are generated (swarm/physics/codegen.py).

Names follow SPEC section 1. Lengths are in units of the bead radius a, mobilities in units
of the single bead's bulk mobility 1/(6 pi eta a). The beads lie on a line parallel to the
wall at one centre height H above it; u = 1/H is the inverse height (u = 0: no wall, every
wall term is then exactly zero).

The bulk mobility is a polynomial in the inverse pair distances; its terms of order n in
those carry the weight w_n (1 or 0: the hydrodynamic order's truncation, SPEC section 1).
"""

from __future__ import annotations

import sympy as sp

# inverse distances: a of the pair itself (or the first of a self term), b and c of the others
a, b, c = sp.symbols("a b c", positive=True)
sgn = sp.Symbol("sgn")  # +1 for M12 and M23, -1 for M13
w1, w3, w4, w6 = sp.symbols("w1 w3 w4 w6")  # the order weights
x, l, k, lmax, h2, m = sp.symbols("x l k lmax h2 m")  # a pair distance, its spring, the field squared, magnetic factor
u = sp.Symbol("u", nonnegative=True)  # the wall's inverse centre height 1/H (0: no wall)


# --- pair forces (positive: the pair pulls together) ----------------------------------

def fene_force():
    """k (x - l) / (1 - ((x - l)/lmax)^2): the tension of one FENE spring."""
    return k * (x - l) / (1 - ((x - l) / lmax) ** 2)


def dipole_force():
    """m h^2 x^-4: the attraction of two induced dipoles at distance x; m = m_i m_j, the
    product of the two beads' magnetic factors (each bead's susceptibility over the nominal)."""
    return m * h2 / x**4


# --- bulk mobility (SPEC section 1) --------------------------------------------------

def self_bulk():
    """M_ii = 1 - 3.75 (a^4 + b^4) + 5.5 (a^6 + b^6), a and b the inverse distances of bead
    i to the two others."""
    return 1 - w4 * sp.Rational(15, 4) * (a**4 + b**4) + w6 * sp.Rational(11, 2) * (a**6 + b**6)


def pair_bulk():
    """M_ij = 1.5 a - a^3 + sgn (-3.75 b^2 c^2 + 6 b^2 c^2 (b^2 + c^2)) - 6.5 b^3 c^3: a the
    inverse distance of the pair, b and c those of the other two pairs (Oseen, Rotne-Prager
    and the three-body reflections)."""
    return (w1 * sp.Rational(3, 2) * a - w3 * a**3
            + sgn * (-w4 * sp.Rational(15, 4) * b**2 * c**2 + w6 * 6 * b**2 * c**2 * (b**2 + c**2))
            - w6 * sp.Rational(13, 2) * b**3 * c**3)


# --- the wall: Rotne-Prager-Blake image terms (Swan and Brady, Phys. Fluids 19, 113306, 2007)

def wall_self():
    """The wall's change of a bead's mobility parallel to it: -(9u - 2u^3 + u^5)/16, u = a/H
    (Swan and Brady's self term; the Faxen series of Faucheux and Libchaber adds -45/256 u^4)."""
    return -(9 * u - 2 * u**3 + u**5) / 16


def wall_pair():
    """The wall's change of the mobility of two beads at one height H and distance x along
    the wall, the component along their line (Swan and Brady, appendix C, M_UF between
    particles, with the image of bead j at depth H below the wall: R = (x, 0, 2H), e = R/|R|,
    h_hat = H / R_z = 1/2). Written in u = 1/H and q = 1/sqrt(u^2 x^2 + 4), so that u = 0 (no
    wall) gives exactly 0: 1/|R| = u q, e_x = u x q, e_z = 2 q (and e_x^2 = 1 - e_z^2)."""
    s, ez2 = u * q, 4 * q**2
    ex2 = 1 - ez2
    hh = sp.Rational(1, 2)
    outer_ee = -sp.Rational(1, 4) * (3 * (1 - 6 * hh * (1 - hh) * ez2) * s - 6 * (1 - 5 * ez2) * s**3
                                     + 10 * (1 - 7 * ez2) * s**5)
    identity = -sp.Rational(1, 4) * (3 * (1 + 2 * hh * (1 - hh) * ez2) * s + 2 * (1 - 3 * ez2) * s**3
                                     - 2 * (1 - 5 * ez2) * s**5)
    # the e e_3, e_3 e and e_3 e_3 parts of the appendix have no component along the wall
    return sp.horner(sp.expand(outer_ee * ex2 + identity), wrt=q)


q = sp.Symbol("q", positive=True)  # 1/sqrt(u^2 x^2 + 4), of the wall's pair term
Q_OF_X = 1 / sp.sqrt(u**2 * x**2 + 4)
DQ_DX = -u**2 * x * q**3  # dq/dx, with q = Q_OF_X


# --- the wall as the kernels evaluate it: what depends on the height alone, once per swimmer

def wall_pair_coefficients():
    """wall_pair is an odd polynomial in q whose coefficients are functions of u alone:
    q (c0 + c1 q^2 + c2 q^4 + ...); [c0, c1, ...]."""
    poly = sp.Poly(sp.expand(wall_pair()), q)
    terms = dict(poly.terms())
    if any(n % 2 == 0 for (n,) in terms):
        raise ValueError("wall_pair: not an odd polynomial in q")
    return [sp.horner(terms.get((2 * k + 1,), sp.S.Zero), wrt=u) for k in range((poly.degree() + 1) // 2)]


u2 = sp.Symbol("u2", nonnegative=True)  # u^2, of the wall's pair series
WALL_SERIES = sp.symbols(f"c0:{len(wall_pair_coefficients())}")  # its coefficients, as arguments


def wall_constants():
    """The wall's terms that depend on the height alone, computed once per swimmer: its self term
    (wall_self), u^2 and the coefficients c_k of its pair term's series in q (wall_pair_series)."""
    return [wall_self(), u**2, *wall_pair_coefficients()]


def wall_pair_series():
    """wall_pair from its coefficients c_k (functions of u alone, wall_constants): q (c0 + c1 q^2
    + c2 q^4 + ...), q = 1/sqrt(u2 x^2 + 4); a root, a division and a polynomial in q^2 per pair."""
    return q * sp.horner(sum(ck * q**(2 * k) for k, ck in enumerate(WALL_SERIES)), wrt=q)


# --- the collapsed start (SPEC section 3) --------------------------------------------

l1, l2, k1, k2, lmax1, lmax2, m12, m23, m13 = sp.symbols("l1 l2 k1 k2 lmax1 lmax2 m12 m23 m13")


def collapsed_shape():
    """(x12, x23) of the collapsed start at field h (h2 = h^2): each spring pulled to its
    shortest length l - lmax less the stretch its FENE tension balances against the dipole
    attraction of the bead pair and of the outer pair (SPEC section 3, with each dipole
    force scaled by its pair's magnetic factor m12, m23, m13)."""
    s1, s2 = l1 - lmax1, l2 - lmax2
    dd = 1 / (s1 + s2) ** 4
    x12 = l1 - lmax1 * (1 - k1 * lmax1 / (2 * h2 * (m12 / s1**4 + m13 * dd) + k1 * lmax1))
    x23 = l2 - lmax2 * (1 - k2 * lmax2 / (2 * h2 * (m23 / s2**4 + m13 * dd) + k2 * lmax2))
    return x12, x23


# --- the assembled rates (the scalar right-hand side of the LSODA baseline, swarm/bench/baseline.py)

x12, x23 = sp.symbols("x12 x23", positive=True)
MOBILITY_SCALE = 10**6  # the single bead's mobility in the time unit (SPEC section 1; swarm.model.MOBILITY_SCALE)


def bulk_shape_rates():
    """(dx12/dt, dx23/dt, dx2/dt) = 10^6 (v2 - v1, v3 - v2, v2), v = M F, of the bulk model, as
    the steps a scalar function takes: the inverse distances, the pair forces, the mobility's
    entries (the terms above), the bead velocities. [(symbol, expression)], then the rates."""
    p, q, r, F12, F23, F13, M11, M22, M33, M12, M23, M13 = sp.symbols(
        "p q r F12 F23 F13 M11 M22 M33 M12 M23 M13")

    def entry(term, values):
        return term.subs(values, simultaneous=True)

    steps = [(p, 1 / x12), (q, 1 / x23), (r, 1 / (x12 + x23)),
             (F12, dipole_force().subs({x: x12, m: 1}) + fene_force().subs({x: x12, l: l1, k: k1, lmax: lmax1})),
             (F23, dipole_force().subs({x: x23, m: 1}) + fene_force().subs({x: x23, l: l2, k: k2, lmax: lmax2})),
             (F13, dipole_force().subs({x: x12 + x23, m: 1})),
             (M11, entry(self_bulk(), {a: p, b: r})), (M22, entry(self_bulk(), {a: p, b: q})),
             (M33, entry(self_bulk(), {a: r, b: q})),
             (M12, entry(pair_bulk(), {a: p, b: r, c: q, sgn: 1})), (M23, entry(pair_bulk(), {a: q, b: p, c: r, sgn: 1})),
             (M13, entry(pair_bulk(), {a: r, b: p, c: q, sgn: -1}))]
    M = sp.Matrix([[M11, M12, M13], [M12, M22, M23], [M13, M23, M33]])
    v = M * sp.Matrix([F12 + F13, F23 - F12, -F23 - F13])
    return steps + [("r12", MOBILITY_SCALE * (v[1] - v[0])), ("r23", MOBILITY_SCALE * (v[2] - v[1])),
                    ("r2", MOBILITY_SCALE * v[1])]


x12, x23 = sp.symbols("x12 x23", positive=True)
MOBILITY_SCALE = 10**6  # the single bead's mobility in the time unit (SPEC section 1; swarm.model.MOBILITY_SCALE)


# --- what the generator emits ----------------------------------------------------------
# name -> (arguments, [(output name, expression)], doc). Derivatives are taken here, once. An
# entry whose name is a symbol is an intermediate the outputs use (assigned first, not returned).

def _with_derivatives(expr, wrt):
    return [("value", expr)] + [(f"d_{v}", sp.diff(expr, v)) for v in wrt]


def _wall_pair_terms():
    """wall_pair's value and d/dx through q(x): its code computes q once (one root, one division)."""
    f = wall_pair()
    return [(q, Q_OF_X), ("value", f), ("d_x", sp.horner(sp.expand(sp.diff(f, x) + sp.diff(f, q) * DQ_DX), wrt=q))]


def _wall_pair_series_terms():
    """wall_pair_series's value and d/dx through q(x) (dq/dx = -u2 x q^3)."""
    f = wall_pair_series()
    dq_dx = DQ_DX.subs(u**2, u2)
    d_x = sp.horner(sp.expand(sp.diff(f, x) + sp.diff(f, q) * dq_dx), wrt=q)
    return [(q, Q_OF_X.subs(u**2, u2)), ("value", f), ("d_x", d_x)]


TERMS = {
    "fene_force": ((x, l, k, lmax), _with_derivatives(fene_force(), (x,)), fene_force.__doc__),
    "dipole_force": ((x, h2, m), _with_derivatives(dipole_force(), (x,)), dipole_force.__doc__),
    "self_bulk": ((a, b, w4, w6), _with_derivatives(self_bulk(), (a, b)), self_bulk.__doc__),
    "pair_bulk": ((a, b, c, sgn, w1, w3, w4, w6), _with_derivatives(pair_bulk(), (a, b, c)), pair_bulk.__doc__),
    "wall_self": ((u,), [("value", wall_self())], wall_self.__doc__),
    "wall_pair": ((x, u), _wall_pair_terms(), wall_pair.__doc__),
    "wall_constants": ((u,), list(zip(("self", "u2", *(c.name for c in WALL_SERIES)), wall_constants())),
                       wall_constants.__doc__),
    "wall_pair_series": ((x, u2, *WALL_SERIES), _wall_pair_series_terms(), wall_pair_series.__doc__),
    "collapsed_shape": ((h2, l1, l2, k1, k2, lmax1, lmax2, m12, m23, m13),
                        list(zip(("x12", "x23"), collapsed_shape())), collapsed_shape.__doc__),
}
# terms of the host alone (swarm/physics/terms.py): the baseline's scalar right-hand side on Python floats
HOST_TERMS = {
    "bulk_shape_rates": ((x12, x23, h2, l1, l2, k1, k2, lmax1, lmax2, w1, w3, w4, w6),
                         bulk_shape_rates(), bulk_shape_rates.__doc__),
}
