"""The robust selective co-design objective: K swimmer designs and K waveforms scored on
sampled manufactured members instead of the nominal designs.

Every family j is represented by M members, nominal design times (1 + s_l z) in l1, l2
and (1 + s_c z) in c1, c2, with the SAME standard normal draws z (K, M, 4) for every
candidate of the search (common random numbers: two candidates differ by their designs,
not by their luck). V[i, j, m] is the steady-state velocity of member m of family j under
waveform i. With q the quantile (e.g. 0.05):

    own_i    = q-quantile over m of V[i, i, m]                  (the slow members of family i)
    leak_i   = (1 - q)-quantile over m of max_{j != i} |V[i, j, m]|   (the fast leakers)
    score    = min_i (own_i - leak_i)

A failed run counts as a member that does not move (own) and leaks without bound (leak).
The per-family fraction reported beside it: the share of family j's members that swim
within +/- band of the family median under its own waveform while every other waveform i
moves them by less than band x the median speed of family i (they stay within their band
while family i is moved as far as family j)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scenario.schema import offset_seed
from ..model import LABORATORY, NOMINAL
from ..scenario.uncertainty import ABSOLUTE, Uncertainty, perturb

FAILED_LEAK = 1.0  # a / tau: a failed run leaks like a fast swimmer


FRESH_SEED = 10_007  # the re-check's members: seeds seed + FRESH_SEED + j, never the search's


@dataclass(frozen=True)
class SpreadSpec:
    """[optimize.spread]: relative sd of l and c, members per family, quantile, band for
    the fractions, seed of the common random numbers, fresh members of the re-check, and
    the targets, in-sample count and fraction of the design scenario written for the best
    set. `uncertainty`: the scenario's [uncertainty] when it has one (it replaces l and c)."""

    l: float = 0.01
    c: float = 0.03
    members: int = 32
    quantile: float = 0.05
    band: float = 0.1
    seed: int = 0
    targets: tuple = ()
    count: int = 100
    fraction: float = 0.9
    recheck: int = 256
    tolerance: float | None = None  # the written design's tolerance (None: band)
    given: Uncertainty | None = None
    kT: float = 0.0  # the [environment]'s thermal energy (energy unit): robust_share's members under its noise
    height: float = float("inf")  # the [environment]'s wall: every member's centre height above it (a)

    @property
    def uncertainty(self) -> Uncertainty:
        """What the members are drawn from: the scenario's [uncertainty], else l and c."""
        if self.given is not None:
            return self.given
        return Uncertainty(spread={"l1": self.l, "l2": self.l, "c1": self.c, "c2": self.c})

    def seed_of(self, j: int, fresh: bool = False) -> int:
        """The seed of family j's members (the written design's group j has seed + j)."""
        return offset_seed(self.seed, j + (FRESH_SEED if fresh else 0))

    def size(self, fresh: bool = False) -> int:
        return self.recheck if fresh else self.members

    def draws(self, k: int, fresh: bool = False) -> np.ndarray:
        """The common standard normal draws z (K, M, 4) for l1, l2, c1, c2 (robust_contrast);
        `fresh`: the re-check's (recheck members, another seed)."""
        seed = self.seed + (FRESH_SEED if fresh else 0)
        return np.random.default_rng([seed, 7]).standard_normal((k, self.size(fresh), 4))

    def contrast_factors(self, k: int, fresh: bool = False) -> dict:
        """robust_contrast's member factors {parameter: (K, M)}: 1 + sd z of `draws`."""
        z = self.draws(k, fresh)
        sds = (self.l, self.l, self.c, self.c)
        return {name: 1.0 + sd * z[:, :, col] for col, (name, sd) in enumerate(zip(("l1", "l2", "c1", "c2"), sds))}

    @property
    def design_tolerance(self) -> float:
        return self.band if self.tolerance is None else self.tolerance

    def design_targets(self, k: int) -> list[float]:
        return list(self.targets) if self.targets else [10.0 * (i + 1) for i in range(k)]

    def describe(self) -> str:
        """The spread in words, e.g. '3 % c, 1 % l spread' or the [uncertainty]'s spreads."""
        if self.given is None:
            return f"{100 * self.c:g} % c, {100 * self.l:g} % l spread" + self.laboratory_text()
        u = self.given
        parts = [f"{p} {v:g} a" if p in ABSOLUTE else f"{p} {100 * v:g} %" for p, v in u.spread.items() if v > 0]
        return (", ".join(parts) or "no spread") + f" ({u.kind}) from [uncertainty]" + self.laboratory_text()

    def laboratory_text(self) -> str:
        """The [environment] the members are scored in, e.g. '; 1.5 a above the floor, thermal noise'."""
        parts = ([f"{self.height:g} a above the floor"] if np.isfinite(self.height) else []) \
            + (["thermal noise"] if self.kT > 0 else [])
        return "; " + ", ".join(parts) if parts else ""


def member_params(p: dict, factors: dict, members: int | None = None) -> dict:
    """Member designs {name: (n, K, M)} from the candidates' designs {name: (n, K)} and the
    member factors {parameter: (K, M)} (Uncertainty.draw: 1 + s z, parameters of UNCERTAIN,
    absent: no spread; `members`: M, needed when no parameter has a spread): lmax_i = l_i - g_i
    with the candidate's bead gap g_i = l_i - lmax_i, times the gap factor where it has one;
    each laboratory parameter (m1, m2, m3, height) from the candidate's value where it has one,
    else its nominal one (swarm.model.NOMINAL), perturbed where it has a spread."""
    m = members if members is not None else next(iter(factors.values())).shape[-1]
    n, k = p["l1"].shape
    out = {}
    for name in LABORATORY:
        nominal = p[name][:, :, None] if name in p else np.full((n, k, 1), NOMINAL[name])
        out[name] = perturb(name, nominal, factors[name][None]) if name in factors else \
            np.broadcast_to(nominal, (n, k, m))
    for name in ("l1", "l2", "c1", "c2"):
        out[name] = p[name][:, :, None] * factors[name][None] if name in factors else \
            np.repeat(p[name][:, :, None], m, axis=2)
    for s in ("1", "2"):
        gap = (p["l" + s] - p["lmax" + s])[:, :, None]
        out["lmax" + s] = out["l" + s] - (gap * factors["g" + s][None] if "g" + s in factors else gap)
    return out


def robust_scores(V: np.ndarray, ok: np.ndarray, q: float) -> tuple[np.ndarray, np.ndarray]:
    """(score (n,), per-waveform robust contrast (n, K)) of velocities V (n, K, K, M) with
    run statuses ok (same shape), module docstring."""
    k = V.shape[1]
    idx = np.arange(k)
    own = np.where(ok[:, idx, idx], V[:, idx, idx], 0.0)  # (n, K, M)
    off = np.where(ok, np.abs(V), FAILED_LEAK)
    off[:, idx, idx] = -np.inf
    leak = off.max(axis=2)  # (n, K, M): the largest leak of member m under waveform i
    c = np.quantile(own, q, axis=-1) - np.quantile(leak, 1.0 - q, axis=-1)
    return c.min(axis=1), c


def family_fractions(V: np.ndarray, ok: np.ndarray, band: float) -> np.ndarray:
    """(n, K) share of each family's members that swim with their family and stay still
    under the other waveforms (module docstring)."""
    k = V.shape[1]
    idx = np.arange(k)
    Vm = np.where(ok, V, np.nan)
    med = np.nanmedian(Vm[:, idx, idx], axis=-1)  # (n, K) median own speed of each family
    own = Vm[:, idx, idx]  # (n, K, M)
    good = np.abs(own - med[..., None]) <= band * np.abs(med[..., None])
    for i in range(k):
        for j in range(k):
            if i != j:
                good[:, j] &= np.abs(Vm[:, i, j]) <= band * np.abs(med[:, i, None])
    return good.mean(axis=-1)
