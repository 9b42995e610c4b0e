"""Configuration-space curvature (SPEC section 7, paper Fig. 3b).

With U the map x -> (x12, x23, x2) and e = (1, 1, 1), force balance e^T F = 0 reads
alpha^T dx_rel = 0 with alpha^T = e^T M^-1 U^-1, so the centre bead moves by

    dx2 = -(alpha1/alpha3) dx12 - (alpha2/alpha3) dx23,

and over a closed loop in (x12, x23) by the area integral of

    f = -d(alpha2/alpha3)/dx12 + d(alpha1/alpha3)/dx23

over the enclosed area (counter-clockwise loops count positive). M is the mobility of
`swarm.model.mobility`; f comes from it by jax automatic differentiation (float64).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from .. import model
from ..x64 import enable_x64

#: U^-1: x1 = x2 - x12, x2 = x2, x3 = x2 + x23 (columns: x12, x23, x2)
U_INV = np.array([[-1.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 1.0]])


def _alpha(x12, x23, order: int):
    M = model.mobility(x12, x23, order, xp=jnp)
    return jnp.linalg.solve(M, jnp.ones(3)) @ jnp.asarray(U_INV)  # M symmetric: e^T M^-1 = (M^-1 e)^T


def _ratios(q, order: int):
    a = _alpha(q[0], q[1], order)
    return a[:2] / a[2]


@lru_cache(maxsize=None)
def _compiled(order: int):
    def f(x12, x23):
        J = jax.jacfwd(_ratios)(jnp.stack([x12, x23]), order)  # J[i, j] = d(alpha_i/alpha3)/dq_j
        return -J[1, 0] + J[0, 1]

    def form(x12, x23):
        return -_ratios(jnp.stack([x12, x23]), order)

    return jax.jit(jax.vmap(f)), jax.jit(jax.vmap(form)), jax.jit(jax.vmap(lambda a, b: _alpha(a, b, order)))


def _check_order(order: int) -> int:
    if order not in (1, 3, 4, 6):
        raise ValueError(f"order: the curvature needs hydrodynamic interaction, order 1, 3, 4 or 6; got {order!r}")
    return int(order)


_CHUNK = 1 << 14


def _apply(fn, x12, x23):
    """Evaluate a vmapped function on broadcast arrays in chunks of one fixed length (the
    last padded): jit compiles once, whatever the shapes, and memory stays bounded."""
    with enable_x64(True):  # float64 here only, not for the whole process
        return _apply_x64(fn, x12, x23)


def _apply_x64(fn, x12, x23):
    x12, x23 = np.broadcast_arrays(np.asarray(x12, float), np.asarray(x23, float))
    n = x12.size
    a, b = np.full(-(-n // _CHUNK) * _CHUNK, 10.0), np.full(-(-n // _CHUNK) * _CHUNK, 10.0)
    a[:n], b[:n] = x12.ravel(), x23.ravel()
    parts = [np.asarray(fn(jnp.asarray(a[k:k + _CHUNK]), jnp.asarray(b[k:k + _CHUNK])))
             for k in range(0, a.size, _CHUNK)]
    out = np.concatenate(parts)[:n] if parts else np.zeros((0,))
    return out.reshape(x12.shape + out.shape[1:])


def alpha(x12, x23, order: int = 6) -> np.ndarray:
    """alpha = U^-T M^-1 e at each (x12, x23), shape (..., 3)."""
    return _apply(_compiled(_check_order(order))[2], x12, x23)


def displacement_form(x12, x23, order: int = 6) -> np.ndarray:
    """The one-form dx2 = w1 dx12 + w2 dx23: (w1, w2) = -(alpha1, alpha2)/alpha3, shape (..., 2)."""
    return _apply(_compiled(_check_order(order))[1], x12, x23)


def curvature(x12, x23, order: int = 6) -> np.ndarray:
    """f(x12, x23): displacement of the centre bead per unit area of configuration space."""
    return _apply(_compiled(_check_order(order))[0], x12, x23)


@dataclass
class CurvatureMap:
    """f on a grid: x12 (n12,), x23 (n23,), f (n23, n12) (rows x23, columns x12)."""

    x12: np.ndarray
    x23: np.ndarray
    f: np.ndarray
    order: int

    def summary(self) -> dict:
        return {"x12": [float(self.x12[0]), float(self.x12[-1]), int(self.x12.size)],
                "x23": [float(self.x23[0]), float(self.x23[-1]), int(self.x23.size)], "order": self.order,
                "f_min": float(np.min(self.f)), "f_max": float(np.max(self.f))}


BYTES_PER_POINT = 64  # the map, its grid and the mobility terms f is made of, per grid point (measured: ~52)


def curvature_map(x12_range, x23_range, points: int = 200, order: int = 6) -> CurvatureMap:
    """f on a points x points grid over the given (lo, hi) ranges of x12 and x23 (> 2: no overlap)."""
    (a, b), (c, d) = x12_range, x23_range
    if min(a, c) <= 2.0 or b <= a or d <= c:
        raise ValueError(f"curvature map: ranges must be increasing and above 2 (beads overlap), got "
                         f"x12 {x12_range}, x23 {x23_range}")
    x12, x23 = np.linspace(a, b, int(points)), np.linspace(c, d, int(points))
    X, Y = np.meshgrid(x12, x23, indexing="xy")
    return CurvatureMap(x12, x23, curvature(X, Y, order), order)


def _closed(loop) -> np.ndarray:
    p = np.asarray(loop, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"loop: expected (T >= 3, 2) points (x12, x23), got shape {p.shape}")
    return p if np.array_equal(p[0], p[-1]) else np.vstack([p, p[:1]])


def signed_area(loop) -> float:
    """Area enclosed by the loop (shoelace), positive when counter-clockwise."""
    p = _closed(loop)
    return 0.5 * float(np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))


def line_integral(loop, order: int = 6, nodes: int = 4, max_length: float = 0.05) -> float:
    """Net centre-bead displacement along the polygon through the loop's points: the
    integral of dx2 over every straight segment (Gauss-Legendre, `nodes` per piece, long
    segments cut into pieces no longer than `max_length`)."""
    p = _closed(loop)
    dp = np.diff(p, axis=0)
    pieces = np.maximum(1, np.ceil(np.hypot(dp[:, 0], dp[:, 1]) / max_length).astype(int))
    seg = np.repeat(np.arange(dp.shape[0]), pieces)
    k = np.arange(seg.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)  # piece index in its segment
    g, wg = np.polynomial.legendre.leggauss(int(nodes))
    u = (k[:, None] + 0.5 * (g[None, :] + 1.0)) / pieces[seg][:, None]  # (pieces, nodes) in [0, 1]
    pts = p[seg][:, None, :] + u[..., None] * dp[seg][:, None, :]
    w = displacement_form(pts[..., 0], pts[..., 1], order)  # (pieces, nodes, 2)
    step = dp[seg] / pieces[seg][:, None]
    return float(np.sum(0.5 * wg[None, :, None] * w * step[:, None, :]))


def _column_crossings(p: np.ndarray, x12: np.ndarray):
    """Where the closed polygon p crosses each vertical line x12[j]: (column, x23, sign),
    sign +1 for an edge moving to larger x12, -1 for one moving back (half-open rule)."""
    xa, xb, ya, yb = p[:-1, 0], p[1:, 0], p[:-1, 1], p[1:, 1]
    c = np.asarray(x12, float)[:, None]
    right = (xa <= c) & (c < xb)
    left = (xb <= c) & (c < xa)
    col, edge = np.nonzero(right | left)
    s = np.where(right[col, edge], 1, -1)
    y = ya[edge] + (c[col, 0] - xa[edge]) * (yb[edge] - ya[edge]) / (xb[edge] - xa[edge])
    return col, y, s


def winding_numbers(loop, x12, x23) -> np.ndarray:
    """Winding number of the loop around every grid point (x12[j], x23[i]), shape (n23, n12);
    positive inside a counter-clockwise loop."""
    col, y, s = _column_crossings(_closed(loop), x12)
    rows = np.searchsorted(np.asarray(x23, float), y, side="right")
    W = np.zeros((np.size(x12), np.size(x23) + 1), dtype=int)
    np.add.at(W, (col, rows), s)  # a crossing below a point adds its sign
    return np.cumsum(W, axis=1)[:, :-1].T


def area_integral(loop, order: int = 6, columns: int = 800, rows: int = 800) -> float:
    """Integral of f over the area the loop encloses, each point weighted by the loop's
    winding number around it (counter-clockwise positive).

    Column by column (midpoint rule across x12, `columns` columns over the loop's extent):
    along each column the winding number is a step function of x23 that changes where the
    loop crosses, so the column integral is sum_k -s_k F(y_k) with F the running integral
    of f up the column (trapezoid rule on `rows` points, interpolated to the crossings)."""
    p = _closed(loop)
    (a, c), (b, d) = p.min(axis=0), p.max(axis=0)
    if b <= a or d <= c:
        return 0.0
    dx = (b - a) / columns
    x12 = a + dx * (np.arange(columns) + 0.5)
    y = np.linspace(c, d, int(rows))
    X, Y = np.meshgrid(x12, y, indexing="ij")
    f = curvature(X, Y, order)  # (columns, rows)
    F = np.concatenate([np.zeros((columns, 1)), np.cumsum(0.5 * (f[:, 1:] + f[:, :-1]) * np.diff(y), axis=1)], 1)
    col, yk, s = _column_crossings(p, x12)
    j = np.clip(np.searchsorted(y, yk) - 1, 0, y.size - 2)
    w = (yk - y[j]) / (y[j + 1] - y[j])
    Fk = F[col, j] * (1 - w) + F[col, j + 1] * w
    return float(-np.sum(s * Fk) * dx)


def loop_report(cycles, labels, order: int = 6) -> list[dict]:
    """Per swimmer of a `loops.Cycles`: design, status, simulated displacement per cycle,
    the area integral of f over its loop, the line integral of dx2 along it, the signed
    loop area and the relative difference (area integral - displacement) / |displacement|."""
    from ..status import Status

    rows = []
    for i, label in enumerate(labels):
        p = cycles.population
        row = {"label": str(label), **p.design(i),
               "status": Status(int(cycles.status[i])).label, "displacement": float(cycles.displacement[i])}
        if cycles.ok[i]:
            loop = cycles.loop(i)
            row.update(area_integral=area_integral(loop, order), line_integral=line_integral(loop, order),
                       loop_area=signed_area(loop))
            row["relative_difference"] = (row["area_integral"] - row["displacement"]) / max(abs(row["displacement"]),
                                                                                           1e-12)
        rows.append(row)
    return rows
