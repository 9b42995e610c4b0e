"""Host-side reference of the model (SPEC section 1), array-generic.

The kernels in kernels/model.py are the engine; this module is the same set of equations
written once for numpy *and* jax.numpy (pass `xp=jax.numpy`), used where the host needs
the model: the configuration-space curvature (jax autodiff), the tests that check the
device model against it, and the LSODA baseline of the benchmark (its collapsed start and
constants; its right-hand side is written out for speed and tested against `shape_rate`).
`shape` turns bead positions into the shape (x12, x23) wherever the host needs it.
"""

from __future__ import annotations

import numpy as np

MOBILITY_SCALE = 1.0e6


def fene_force(x, l, k, lmax):
    """k (x - l) / (1 - ((x - l)/lmax)^2)."""
    e = (x - l) / lmax
    return k * (x - l) / (1.0 - e * e)


def dipole_force(x, h2):
    """h^2 x^-4."""
    return h2 / x**4


def pair_forces(x12, x23, h, l1, l2, k1, k2, lmax1, lmax2):
    """(F12, F23, F13) of SPEC section 1."""
    h2 = h * h
    F12 = dipole_force(x12, h2) + fene_force(x12, l1, k1, lmax1)
    F23 = dipole_force(x23, h2) + fene_force(x23, l2, k2, lmax2)
    F13 = dipole_force(x12 + x23, h2)
    return F12, F23, F13


def bead_forces(x12, x23, h, l1, l2, k1, k2, lmax1, lmax2):
    """(F1, F2, F3) = (F12 + F13, F23 - F12, -F23 - F13)."""
    F12, F23, F13 = pair_forces(x12, x23, h, l1, l2, k1, k2, lmax1, lmax2)
    return F12 + F13, F23 - F12, -F23 - F13


def mobility(x12, x23, order: int = 6, xp=np):
    """The 3x3 mobility matrix, entries stacked on the last two axes."""
    p, q, r = 1.0 / x12, 1.0 / x23, 1.0 / (x12 + x23)
    one = xp.ones_like(p)

    def diag(a, b):
        v = one
        if order >= 4:
            v = v - 3.75 * (a**4 + b**4)
        if order >= 6:
            v = v + 5.5 * (a**6 + b**6)
        return v

    def off(a, b, c, sgn):
        v = 0.0 * one
        if order >= 1:
            v = v + 1.5 * a
        if order >= 3:
            v = v - a**3
        if order >= 4:
            v = v - sgn * 3.75 * b**2 * c**2
        if order >= 6:
            v = v + sgn * 6.0 * b**2 * c**2 * (b**2 + c**2) - 6.5 * b**3 * c**3
        return v

    M11, M22, M33 = diag(p, r), diag(p, q), diag(r, q)
    M12, M23, M13 = off(p, r, q, 1.0), off(q, p, r, 1.0), off(r, p, q, -1.0)
    rows = [xp.stack([M11, M12, M13], -1), xp.stack([M12, M22, M23], -1), xp.stack([M13, M23, M33], -1)]
    return xp.stack(rows, -2)


def bead_velocities(x12, x23, h, design, order: int = 6, xp=np):
    """10^6 M F for a design dict with l1, l2, k1, k2, lmax1, lmax2."""
    F = xp.stack(bead_forces(x12, x23, h, **design), -1)
    M = mobility(x12, x23, order, xp)
    return MOBILITY_SCALE * xp.einsum("...ij,...j->...i", M, F)


def shape(x):
    """Bead positions (..., 3) -> the shape (x12, x23) = (x2 - x1, x3 - x2); of velocities,
    the shape rate. The one place the host turns beads into a shape."""
    return x[..., 1] - x[..., 0], x[..., 2] - x[..., 1]


def shape_rate(x12, x23, h, design, order: int = 6, xp=np):
    """(dx12/dt, dx23/dt, dx2/dt)."""
    v = bead_velocities(x12, x23, h, design, order, xp)
    return (*shape(v), v[..., 1])


def design_of(population, i: int) -> dict:
    """The design dict of swimmer i of a Population (k from c / l^5)."""
    return {"l1": float(population.l1[i]), "l2": float(population.l2[i]), "k1": float(population.k1[i]),
            "k2": float(population.k2[i]), "lmax1": float(population.lmax1[i]), "lmax2": float(population.lmax2[i])}


def collapsed_state(h, l1, l2, k1, k2, lmax1, lmax2):
    """SPEC section 3: (x1, x2, x3) collapsed at field h, x2 = 0."""
    d = ((l1 - lmax1) + (l2 - lmax2)) ** -4
    x1 = -l1 + lmax1 * (1 - k1 * lmax1 / (2 * h**2 * ((l1 - lmax1) ** -4 + d) + k1 * lmax1))
    x3 = l2 - lmax2 * (1 - k2 * lmax2 / (2 * h**2 * ((l2 - lmax2) ** -4 + d) + k2 * lmax2))
    return np.array([x1, 0.0, x3])
