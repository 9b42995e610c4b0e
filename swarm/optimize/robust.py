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

FAILED_LEAK = 1.0  # a / tau: a failed run leaks like a fast swimmer


@dataclass(frozen=True)
class SpreadSpec:
    """[optimize.spread]: relative sd of l and c, members per family, quantile, band for
    the fractions, seed of the common random numbers, and the targets, in-sample count
    and fraction of the design scenario written for the best set."""

    l: float = 0.01
    c: float = 0.03
    members: int = 32
    quantile: float = 0.05
    band: float = 0.1
    seed: int = 0
    targets: tuple = ()
    count: int = 100
    fraction: float = 0.9

    def draws(self, k: int) -> np.ndarray:
        """The common standard normal draws z (K, M, 4) for l1, l2, c1, c2."""
        return np.random.default_rng([self.seed, 7]).standard_normal((k, self.members, 4))

    def design_targets(self, k: int) -> list[float]:
        return list(self.targets) if self.targets else [10.0 * (i + 1) for i in range(k)]


def member_params(p: dict, z: np.ndarray, spread: SpreadSpec) -> dict:
    """Member designs {name: (n, K, M)} from the candidates' designs {name: (n, K)};
    lmax_i keeps the candidate's l_i - lmax_i (the bead gap) for every member."""
    out = {}
    for col, (name, sd) in enumerate((("l1", spread.l), ("l2", spread.l), ("c1", spread.c), ("c2", spread.c))):
        out[name] = p[name][:, :, None] * (1.0 + sd * z[None, :, :, col])
    for s in ("1", "2"):
        gap = p["l" + s] - p["lmax" + s]
        out["lmax" + s] = out["l" + s] - gap[:, :, None]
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
