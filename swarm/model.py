"""Host-side reference of the model (SPEC section 1), array-generic.

The kernels in kernels/model.py are the engine; this module assembles the same terms, generated
from their one declaration (swarm/physics/declaration.py) into swarm/physics/terms.py, for numpy
*and* jax.numpy (pass `xp=jax.numpy`), used where the host needs
the model: the configuration-space curvature (jax autodiff), the tests that check the
device model against it, and the LSODA baseline of the benchmark (its collapsed start and
constants; its right-hand side is written out for speed and tested against `shape_rate`).
`shape` turns bead positions into the shape (x12, x23) wherever the host needs it.
"""

from __future__ import annotations

import numpy as np

from .physics import terms

MOBILITY_SCALE = 1.0e6

PARAMS = ("l1", "l2", "c1", "c2", "lmax1", "lmax2")  # the design parameters, in this order everywhere
# the laboratory's parameters of a swimmer: each bead's magnetic factor (its susceptibility over the
# nominal) and the beads' centre height above a no-slip wall (inf: no wall), with their nominal values
LABORATORY = ("m1", "m2", "m3", "height")
NOMINAL = {"m1": 1.0, "m2": 1.0, "m3": 1.0, "height": float("inf")}
MODEL_PARAMS = PARAMS + LABORATORY  # what the kernels read of each swimmer (kernels/structs.Designs)


def fene_force(x, l, k, lmax):
    """k (x - l) / (1 - ((x - l)/lmax)^2)."""
    return terms.fene_force(x, l, k, lmax)[0]


def dipole_force(x, h2, m=1.0):
    """m h^2 x^-4 (m: the pair's product of magnetic factors)."""
    return terms.dipole_force(x, h2, m)[0]


def pair_forces(x12, x23, h, l1, l2, k1, k2, lmax1, lmax2, m1=1.0, m2=1.0, m3=1.0, height=None):
    """(F12, F23, F13) of SPEC section 1, each dipole force scaled by its pair's magnetic factors."""
    h2 = h * h
    F12 = dipole_force(x12, h2, m1 * m2) + fene_force(x12, l1, k1, lmax1)
    F23 = dipole_force(x23, h2, m2 * m3) + fene_force(x23, l2, k2, lmax2)
    F13 = dipole_force(x12 + x23, h2, m1 * m3)
    return F12, F23, F13


def bead_forces(x12, x23, h, l1, l2, k1, k2, lmax1, lmax2, **laboratory):
    """(F1, F2, F3) = (F12 + F13, F23 - F12, -F23 - F13)."""
    F12, F23, F13 = pair_forces(x12, x23, h, l1, l2, k1, k2, lmax1, lmax2, **laboratory)
    return F12 + F13, F23 - F12, -F23 - F13


def weights(order: int) -> dict:
    """The order's truncation weights w1, w3, w4, w6 (1.0 kept, 0.0 dropped)."""
    return {f"w{n}": 1.0 if order >= n else 0.0 for n in (1, 3, 4, 6)}


def mobility(x12, x23, order: int = 6, xp=np, height=float("inf")):
    """The 3x3 mobility matrix, entries stacked on the last two axes; `height` the beads'
    centre height above a no-slip wall (inf: none)."""
    p, q, r = 1.0 / x12, 1.0 / x23, 1.0 / (x12 + x23)
    w = weights(order)
    u = 1.0 / xp.asarray(height, dtype=float) + 0.0 * p
    wall = terms.wall_self(u, xp=xp)

    def diag(a, b):
        return terms.self_bulk(a, b, w["w4"], w["w6"], xp=xp)[0] + wall

    def off(a, b, c, sgn):
        return terms.pair_bulk(a, b, c, sgn, **w, xp=xp)[0] + w["w1"] * terms.wall_pair(1.0 / a, u, xp=xp)[0]

    M11, M22, M33 = diag(p, r), diag(p, q), diag(r, q)
    M12, M23, M13 = off(p, r, q, 1.0), off(q, p, r, 1.0), off(r, p, q, -1.0)
    rows = [xp.stack([M11, M12, M13], -1), xp.stack([M12, M22, M23], -1), xp.stack([M13, M23, M33], -1)]
    return xp.stack(rows, -2)


def bead_velocities(x12, x23, h, design, order: int = 6, xp=np):
    """10^6 M F for a design dict with l1, l2, k1, k2, lmax1, lmax2 (and optionally the
    laboratory's m1, m2, m3, height)."""
    F = xp.stack(bead_forces(x12, x23, h, **design), -1)
    M = mobility(x12, x23, order, xp, design.get("height", float("inf")))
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
    """The design dict of swimmer i of a Population (k from c / l^5), with its laboratory's
    parameters (m1, m2, m3, height)."""
    return {"l1": float(population.l1[i]), "l2": float(population.l2[i]), "k1": float(population.k1[i]),
            "k2": float(population.k2[i]), "lmax1": float(population.lmax1[i]), "lmax2": float(population.lmax2[i]),
            **{k: float(getattr(population, k)[i]) for k in LABORATORY}}


def collapsed_state(h, l1, l2, k1, k2, lmax1, lmax2, m1=1.0, m2=1.0, m3=1.0, height=None):
    """SPEC section 3: (x1, x2, x3) collapsed at field h, x2 = 0."""
    x12, x23 = terms.collapsed_shape(h * h, l1, l2, k1, k2, lmax1, lmax2, m1 * m2, m2 * m3, m1 * m3)
    return np.array([-x12, 0.0, x23])
