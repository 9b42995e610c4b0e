"""Learning the field gain from tracked displacements: a Bayesian grid posterior.

Unknown: the gain g of the coils (h played = g x h commanded), prior normal(1, sigma) with
sigma the [uncertainty] field amplitude error. Reference members (the first reference_members
design members of each family) are simulated without noise through every field actually
commanded, at each of G reference gains g_1..g_G = 1 + sigma (-3 .. 3); per family f and
observation interval k (from one observation to the next) they give the mean increment
mu_fk(g) of the centre and the covariance R_f(g) of the increments over the reference
members, interpolated linearly in g between the reference gains.

Data: per family, the n_f members tracked at every observation so far; y_f (k values) the
mean of their increments, S_f the sample covariance of the increments (the members' spread,
the thermal noise and the tracking error in it). Likelihood (families independent, a normal
in the k increments):

    log L(g) = sum_f [ -1/2 (y_f - mu_f(g))' E_f(g)^-1 (y_f - mu_f(g)) - 1/2 log det E_f(g) ]
    E_f(g) = S_f / n_f + R_f(g) / n_ref + C / n_f + diag(d_fk(g)^2 + (1e-3 y_fk)^2)

C is the tracking error's covariance of increments (2 sigma_track^2 on the diagonal,
-sigma_track^2 beside it: neighbouring increments share an observation), n_ref the reference
members (their mean's own sampling error), d_fk(g) the interpolation's error and 1e-3 |y_fk| a
model floor (the noise-free reference's mean standing for the noisy mean). A displacement need
not be smooth in g (a turning point crossing a member's collapse threshold makes a kink or a
step), so d_fk(g) is, on the interval between two reference gains, half the largest second
difference of mu_fk over the reference gains around it (for a smooth mu about 4 x the linear
interpolation's error mu'' dg^2 / 8; for a step J inside the interval about J, which the
interpolation may miss by J / 2). The posterior on a fine grid over [1 - 3 sigma, 1 + 3 sigma]
(the estimate cannot leave it): its mean is the estimate, its 2.5 % and 97.5 % quantiles the
95 % interval."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import simulate
from ..fields import Schedule
from ..population import Population

SPAN = 3.0  # the reference gains span the prior mean +- SPAN prior sd
FINE = 1201  # points of the posterior grid
MODEL_FLOOR = 1e-3  # relative model error of a predicted family mean


def reference_gains(sd: float, count: int) -> np.ndarray:
    return 1.0 + sd * np.linspace(-SPAN, SPAN, count)


@dataclass
class Estimate:
    value: float
    ci95: tuple[float, float]
    prior_sd: float
    observed: int  # members in the likelihood

    def to_json(self) -> dict:
        return {"value": self.value, "ci95": list(self.ci95), "prior": {"mean": 1.0, "sd": self.prior_sd},
                "members": self.observed}


class GainPosterior:
    """The reference members at every reference gain, carried through the rounds played."""

    def __init__(self, ref: Population, family: np.ndarray, k: int, sd: float, count: int, settings=None,
                 tracking_error: float = 0.0):
        """ref: the reference members, family: their family indices (k families), sd: the prior
        sd, count: the reference gains, tracking_error: the tracker's sd in units of a."""
        self.ref, self.family, self.k, self.sd = ref, np.asarray(family), k, float(sd)
        self.gains = reference_gains(sd, count)
        self.settings, self.track = settings, float(tracking_error)
        self.fine = np.linspace(self.gains[0], self.gains[-1], FINE)
        self.log_prior = -0.5 * ((self.fine - 1.0) / self.sd) ** 2
        self.reset()

    def reset(self) -> "GainPosterior":
        """Back to the prior, the reference members at rest (a new experiment)."""
        self.x = np.tile(self.ref.rest_positions(), (self.gains.size, 1))  # (G nref, 3)
        self.steps: list[np.ndarray] = []  # per observation interval: (G, nref) increments
        self.current = Estimate(1.0, _quantiles(self.fine, self.log_prior), self.sd, 0)
        return self

    def advance(self, played: list) -> None:
        """Play the fields commanded since the last observation (each (turning points, dbdt,
        clip): a round, or a safe ramp) on the reference members at every reference gain, one
        engine call per field; their sum is the next observation interval's increment."""
        step = np.zeros((self.gains.size, self.ref.size))
        for pts, dbdt, clip in played:
            fields = [Schedule(pts, dbdt, clip, periodic=False, gain=g) for g in self.gains]
            pop = Population.concat([self.ref] * self.gains.size)
            idx = np.repeat(np.arange(self.gains.size), self.ref.size).astype(np.int32)
            t1 = float(fields[0].duration)  # the gain scales h and dh/dt alike: every ramp lasts as commanded
            tr = simulate(pop, fields, 0.0, t1, samples=np.array([0.0, t1]), x0=self.x, field_index=idx,
                          settings=self.settings, progress=False, allow_unsafe=True)
            self.x = np.asarray(tr.final_x)
            step += (self.x.mean(axis=1) - tr.x[0].mean(axis=1)).reshape(step.shape)
        self.steps.append(step)

    def update(self, positions: np.ndarray, family: np.ndarray) -> Estimate:
        """The posterior given every tracked member's centre at every observation so far
        (positions (n, k + 1), NaN where a track was lost; family (n,))."""
        k = len(self.steps)
        logp = self.log_prior.copy()
        used = 0
        ref_all = np.stack(self.steps, axis=-1) if k else np.zeros((self.gains.size, self.ref.size, 0))  # (G, nref, k)
        cov_t = self.track ** 2 * (2 * np.eye(k) - np.eye(k, k=1) - np.eye(k, k=-1))
        for f in range(self.k):
            full = (family == f) & np.all(np.isfinite(positions), axis=1)
            n = int(full.sum())
            if not n or not k:
                continue
            used += n
            inc = np.diff(positions[full], axis=1)  # (n, k)
            y = inc.mean(axis=0)
            S = np.cov(inc.T, ddof=1).reshape(k, k) if n > 1 else np.zeros((k, k))
            ref = ref_all[:, self.family == f, :]  # (G, m, k)
            mean = ref.mean(axis=1)  # (G, k)
            dev = ref - mean[:, None, :]
            rcov = np.einsum("gmi,gmj->gij", dev, dev) / max(1, ref.shape[1] - 1)  # (G, k, k)
            mu = np.stack([np.interp(self.fine, self.gains, mean[:, j]) for j in range(k)], axis=1)  # (F, k)
            gap = np.stack([interpolation_error(self.gains, mean[:, j], self.fine) for j in range(k)], axis=1)
            w, lo = _weights(self.gains, self.fine)
            R = (1 - w)[:, None, None] * rcov[lo] + w[:, None, None] * rcov[lo + 1]  # (F, k, k)
            E = (S / n + cov_t / n)[None] + R / ref.shape[1]
            E = E + np.einsum("fi,ij->fij", gap ** 2 + (MODEL_FLOOR * y) ** 2 + 1e-12, np.eye(k))
            r = y[None, :] - mu
            sign, logdet = np.linalg.slogdet(E)
            logp += -0.5 * np.einsum("fi,fi->f", r, np.linalg.solve(E, r[..., None])[..., 0]) - 0.5 * logdet
        wts = np.exp(logp - logp.max())
        value = float(np.sum(wts * self.fine) / np.sum(wts))
        self.current = Estimate(value, _quantiles(self.fine, logp), self.sd, used)
        return self.current


def _weights(x: np.ndarray, at: np.ndarray):
    """Linear interpolation weights: (w, i) with value = (1 - w) v[i] + w v[i + 1]."""
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    return np.clip((at - x[i]) / (x[i + 1] - x[i]), 0.0, 1.0), i


def interpolation_error(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The bound d(g) of the module docstring at the points `at`: per interval of x, half the
    largest |second difference| of y at its two ends and their neighbours."""
    d2 = np.zeros(x.size)
    d2[1:-1] = np.abs(y[2:] - 2 * y[1:-1] + y[:-2])
    d2[0], d2[-1] = d2[1], d2[-2]
    pad = np.concatenate([[d2[0]], d2, [d2[-1]]])
    per = 0.5 * np.max([pad[:-3], pad[1:-2], pad[2:-1], pad[3:]], axis=0)  # interval i: x[i-1] .. x[i+2]
    i = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    return per[i]


def _quantiles(grid: np.ndarray, logp: np.ndarray) -> tuple[float, float]:
    w = np.exp(logp - logp.max())
    cdf = np.cumsum(w)
    cdf = (cdf - 0.5 * w) / cdf[-1]  # the mass of each point centred on it
    return float(np.interp(0.025, cdf, grid)), float(np.interp(0.975, cdf, grid))
