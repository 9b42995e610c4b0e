"""Two-sphere hysteresis (SPEC section 6): the equilibria of

    U2(r) = -(eps^2/2) ln(1 - (r - 1)^2/eps^2) - beta^2/(3 r^3)

for a pair of magnetic beads joined by a FENE spring (r = x/l, extensibility eps = lmax/l,
rescaled field beta), their stability, and the saddle-node bifurcations at which the pair
collapses (field increasing) and detaches again (field decreasing).

Equilibria are the physical roots, r in (1 - eps, 1 + eps), of the quintic

    r^5 - r^4 + (beta^2/eps^2)(eps^2 - (r - 1)^2) = 0,

and the bifurcations are the physical roots of the cubic dbeta/dr = 0 along the branch

    3 r^3 - 10 r^2 + (11 - 5 eps^2) r + 4 (eps^2 - 1) = 0.

In swimmer units a spring with stiffness parameter c = k l^5 has beta = h / sqrt(c).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CUSP_EPS = 1.0 / np.sqrt(3.0)  # below this extensibility there is no hysteresis
CUSP_R = 2.0 / 3.0
CUSP_BETA = 2.0 * np.sqrt(2.0) / 9.0
_ROOT_IMAG = 1e-7  # imaginary parts below this are taken as real roots


def check_eps(eps: float) -> float:
    """eps as a float in (0, 1); ValueError otherwise."""
    eps = float(eps)
    if not (np.isfinite(eps) and 0.0 < eps < 1.0):
        raise ValueError(f"eps: the extensibility lmax/l must lie in (0, 1), got {eps!r}")
    return eps


def potential(r, eps, beta):
    """U2(r) in units of k l^2; +inf outside the FENE domain |r - 1| < eps."""
    r = np.asarray(r, dtype=float)
    arg = 1.0 - (r - 1.0) ** 2 / eps**2
    with np.errstate(divide="ignore", invalid="ignore"):
        u = -0.5 * eps**2 * np.log(arg) - beta**2 / (3.0 * r**3)
    return np.where(arg > 0, u, np.inf)


def dpotential(r, eps, beta):
    """dU2/dr = eps^2 (r - 1)/(eps^2 - (r - 1)^2) + beta^2/r^4 (minus the force)."""
    r = np.asarray(r, dtype=float)
    return eps**2 * (r - 1.0) / (eps**2 - (r - 1.0) ** 2) + beta**2 / r**4


def stiffness(r, eps, beta):
    """d2U2/dr2 = eps^2 (eps^2 + (r - 1)^2)/(eps^2 - (r - 1)^2)^2 - 4 beta^2/r^5; > 0 at a minimum."""
    r = np.asarray(r, dtype=float)
    d = eps**2 - (r - 1.0) ** 2
    return eps**2 * (eps**2 + (r - 1.0) ** 2) / d**2 - 4.0 * beta**2 / r**5


def beta_on_branch(r, eps):
    """The field beta >= 0 for which r is an equilibrium, r in (1 - eps, 1]:
    beta^2 = eps^2 r^4 (1 - r) / (eps^2 - (r - 1)^2)."""
    r = np.asarray(r, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        b2 = eps**2 * r**4 * (1.0 - r) / (eps**2 - (r - 1.0) ** 2)
        ok = (r > 1.0 - eps) & (r <= 1.0) & (b2 >= 0)
        return np.where(ok, np.sqrt(np.where(ok, b2, 0.0)), np.nan)


def _physical_real_roots(coeffs, lo: float, hi: float) -> np.ndarray:
    roots = np.roots(coeffs)
    real = roots[np.abs(roots.imag) <= _ROOT_IMAG * max(1.0, np.max(np.abs(roots)))].real
    return np.sort(real[(real > lo) & (real < hi)])


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium separation r = x/l of the pair; stable where U2'' > 0 (a minimum)."""

    r: float
    stable: bool
    energy: float


def equilibria(eps: float, beta: float) -> list[Equilibrium]:
    """All physical equilibria for (eps, beta), sorted by r: roots of the quintic in
    (1 - eps, 1 + eps), each with its stability."""
    eps = check_eps(eps)
    beta = float(beta)
    b = beta**2 / eps**2
    # r^5 - r^4 + 0 r^3 - b r^2 + 2 b r + b (eps^2 - 1)
    roots = _physical_real_roots([1.0, -1.0, 0.0, -b, 2.0 * b, b * (eps**2 - 1.0)], 1.0 - eps, 1.0 + eps)
    return [Equilibrium(float(r), bool(stiffness(r, eps, beta) > 0), float(potential(r, eps, beta))) for r in roots]


def minima(eps: float, beta: float) -> list[float]:
    """The stable equilibria r (local minima of U2), sorted."""
    return [e.r for e in equilibria(eps, beta) if e.stable]


def discriminant(eps):
    """Discriminant of the bifurcation cubic, 4 eps^2 (3 eps^2 - 1)(125 eps^2 + 1)."""
    eps = np.asarray(eps, dtype=float)
    return 4.0 * eps**2 * (3.0 * eps**2 - 1.0) * (125.0 * eps**2 + 1.0)


def cubic(eps: float) -> list[float]:
    """Coefficients of 3 r^3 - 10 r^2 + (11 - 5 eps^2) r + 4 (eps^2 - 1), highest power first."""
    return [3.0, -10.0, 11.0 - 5.0 * eps**2, 4.0 * (eps**2 - 1.0)]


@dataclass(frozen=True)
class SaddleNode:
    """A saddle-node bifurcation at separation r and field beta."""

    r: float
    beta: float

    def to_dict(self) -> dict:
        return {"r": self.r, "beta": self.beta}


@dataclass(frozen=True)
class Bifurcations:
    """The two saddle nodes of the branch for one eps, or None where there are none.

    collapse: where the extended minimum vanishes as beta grows (a local maximum of beta
    along the branch); detach: where the collapsed minimum vanishes as beta falls (a local
    minimum of beta), at smaller r."""

    eps: float
    collapse: SaddleNode | None
    detach: SaddleNode | None

    @property
    def hysteretic(self) -> bool:
        return self.collapse is not None

    def to_dict(self) -> dict:
        return {"eps": self.eps, "collapse": self.collapse and self.collapse.to_dict(),
                "detach": self.detach and self.detach.to_dict()}


def saddle_nodes(eps: float) -> Bifurcations:
    """The saddle-node bifurcations for extensibility eps: roots of the cubic on the
    physical branch r in (1 - eps, 1), classified by the sign of beta'' there."""
    eps = check_eps(eps)
    roots = _physical_real_roots(cubic(eps), 1.0 - eps, 1.0)
    if roots.size < 2:
        return Bifurcations(eps, None, None)
    lo, hi = roots[0], roots[-1]
    return Bifurcations(eps, SaddleNode(float(hi), float(beta_on_branch(hi, eps))),
                        SaddleNode(float(lo), float(beta_on_branch(lo, eps))))


@dataclass
class BranchDiagram:
    """The equilibrium branch r against beta for one eps (arrays along r), with stability."""

    eps: float
    r: np.ndarray
    beta: np.ndarray
    stable: np.ndarray
    bifurcations: Bifurcations


def bifurcation_diagram(eps: float, points: int = 2000, beta_max: float | None = None) -> BranchDiagram:
    """Sample the branch beta(r) for r from just above 1 - eps to 1. Points where beta
    exceeds `beta_max` (default three times the collapse field, or 1) are dropped."""
    eps = check_eps(eps)
    bif = saddle_nodes(eps)
    # dense near r = 1 - eps, where beta diverges
    s = np.linspace(0.0, 1.0, points)
    r = (1.0 - eps) + eps * (1e-6 + (1.0 - 1e-6) * s**1.5)
    beta = beta_on_branch(r, eps)
    if beta_max is None:
        beta_max = 3.0 * bif.collapse.beta if bif.hysteretic else max(1.0, 3.0 * CUSP_BETA)
    keep = np.isfinite(beta) & (beta <= beta_max)
    r, beta = r[keep], beta[keep]
    return BranchDiagram(eps, r, beta, stiffness(r, eps, beta) > 0, bif)


@dataclass
class Locations:
    """Bifurcation locations against eps (NaN where eps has none)."""

    eps: np.ndarray
    r_collapse: np.ndarray
    beta_collapse: np.ndarray
    r_detach: np.ndarray
    beta_detach: np.ndarray

    def rows(self):
        return zip(self.eps, self.r_collapse, self.beta_collapse, self.r_detach, self.beta_detach)

    header = ["eps", "r_collapse", "beta_collapse", "r_detach", "beta_detach"]


def bifurcation_locations(eps_values) -> Locations:
    """Both saddle-node branches (collapse and detach) for each eps in `eps_values`."""
    eps_values = np.asarray(eps_values, dtype=float).ravel()
    out = np.full((4, eps_values.size), np.nan)
    for i, e in enumerate(eps_values):
        b = saddle_nodes(e)
        if b.hysteretic:
            out[:, i] = b.collapse.r, b.collapse.beta, b.detach.r, b.detach.beta
    return Locations(eps_values, *out)


def spring_fields(l, c, lmax) -> tuple[float, float] | None:
    """(h_collapse, h_detach) of one spring of a swimmer in units of Hmax, from the
    two-sphere picture (beta = h / sqrt(c), eps = lmax / l); None without hysteresis.
    The third bead shifts the true values somewhat (paper, Sec. II B)."""
    b = saddle_nodes(float(lmax) / float(l))
    if not b.hysteretic:
        return None
    return b.collapse.beta * np.sqrt(c), b.detach.beta * np.sqrt(c)


def report(eps: float, betas=(0.15, 0.25, 0.3), stiffness: float | None = None) -> dict:
    """JSON-ready summary for one eps: {"eps", "collapse": {"r", "beta"} or None, "detach",
    "hysteretic", "cusp", "equilibria": [{"beta", "points": [{"r", "stable", "energy"}]}]},
    plus "field" (h_collapse, h_detach = beta sqrt(c)) for a spring of stiffness c."""
    b = saddle_nodes(eps)
    out = {**b.to_dict(), "hysteretic": b.hysteretic, "cusp": {"eps": CUSP_EPS, "r": CUSP_R, "beta": CUSP_BETA},
           "equilibria": [{"beta": float(beta), "points": [{"r": e.r, "stable": e.stable, "energy": e.energy}
                                                           for e in equilibria(eps, beta)]} for beta in betas]}
    if stiffness is not None and b.hysteretic:
        s = float(np.sqrt(stiffness))
        out["field"] = {"c": float(stiffness), "h_collapse": b.collapse.beta * s, "h_detach": b.detach.beta * s}
    return out
